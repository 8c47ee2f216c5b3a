#pragma once
// Fisheye lens models that represent rays beyond 90 degrees off-axis (a 200-degree lens
// sees up to 100 degrees). Not cv::fisheye: it computes theta = atan(r/z) from x/z, so it
// cannot handle z <= 0 (capture.md §1). Pixel centres are at +0.5 (conventions.h).
#include <Eigen/Core>
#include <memory>
#include <string>

namespace odgs {

class FisheyeLens {
 public:
  virtual ~FisheyeLens() = default;
  // Lens-frame direction (any length) -> continuous pixel. False when the ray lies beyond
  // the lens's field of view or the model cannot represent it.
  virtual bool project(const Eigen::Vector3d& direction, Eigen::Vector2d* pixel) const = 0;
  // Pixel -> unit lens-frame bearing. False outside the model's valid image region.
  virtual bool unproject(const Eigen::Vector2d& pixel, Eigen::Vector3d* bearing) const = 0;
  virtual std::unique_ptr<FisheyeLens> clone() const = 0;
  virtual std::string describe() const = 0;
  // Half field of view in radians (angle from the optical axis, +z).
  double max_theta() const { return max_theta_; }
  void set_max_theta(double t) { max_theta_ = t; }

 protected:
  double max_theta_ = 100.0 * 3.14159265358979323846 / 180.0;
};

// Kannala-Brandt: theta = atan2(r, z) (so theta may exceed pi/2),
// theta_d = theta (1 + k1 theta^2 + k2 theta^4 + k3 theta^6 + k4 theta^8),
// u = fx theta_d x / r + cx, v = fy theta_d y / r + cy. Unprojection solves theta_d(theta)
// by Newton's method; the polynomial must be increasing on [0, max_theta] (checked).
class KannalaBrandt final : public FisheyeLens {
 public:
  KannalaBrandt(double fx, double fy, double cx, double cy, const Eigen::Vector4d& k, double max_theta);
  bool project(const Eigen::Vector3d& direction, Eigen::Vector2d* pixel) const override;
  bool unproject(const Eigen::Vector2d& pixel, Eigen::Vector3d* bearing) const override;
  std::unique_ptr<FisheyeLens> clone() const override { return std::make_unique<KannalaBrandt>(*this); }
  std::string describe() const override;
  double distorted_theta(double theta) const;

 private:
  double fx_, fy_, cx_, cy_;
  Eigen::Vector4d k_;
};

// Double Sphere (Usenko, Demmel, Cremers 2018): closed-form projection and unprojection,
// parameters xi, alpha in [0, 1].
class DoubleSphere final : public FisheyeLens {
 public:
  DoubleSphere(double fx, double fy, double cx, double cy, double xi, double alpha, double max_theta);
  bool project(const Eigen::Vector3d& direction, Eigen::Vector2d* pixel) const override;
  bool unproject(const Eigen::Vector2d& pixel, Eigen::Vector3d* bearing) const override;
  std::unique_ptr<FisheyeLens> clone() const override { return std::make_unique<DoubleSphere>(*this); }
  std::string describe() const override;

 private:
  double fx_, fy_, cx_, cy_, xi_, alpha_;
};

}  // namespace odgs
