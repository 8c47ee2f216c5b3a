#pragma once
// Camera models behind one interface (stella_vslam style): project a camera-frame
// direction to a continuous pixel, unproject a pixel to a unit bearing. Pixel centres
// are at +0.5 (see conventions.h).
#include <Eigen/Core>
#include <Eigen/Geometry>
#include <array>
#include <memory>
#include <string>

namespace odgs {

enum class CameraType { kEquirectangular, kPinhole };

class CameraModel {
 public:
  virtual ~CameraModel() = default;
  virtual CameraType type() const = 0;
  virtual int width() const = 0;
  virtual int height() const = 0;
  // Direction (any non-zero length) -> pixel. False when the direction does not map
  // into the model's image plane (pinhole: z <= 0). The pixel may lie outside the image.
  virtual bool project(const Eigen::Vector3d& direction, Eigen::Vector2d* pixel) const = 0;
  // Pixel -> unit bearing.
  virtual Eigen::Vector3d unproject(const Eigen::Vector2d& pixel) const = 0;
  virtual std::unique_ptr<CameraModel> clone() const = 0;
  virtual std::string describe() const = 0;
  bool in_image(const Eigen::Vector2d& pixel) const {
    return pixel.x() >= 0 && pixel.y() >= 0 && pixel.x() < width() && pixel.y() < height();
  }
};

// Full-sphere equirectangular camera. Requires W == 2H (checked: throws InputError).
class Equirectangular final : public CameraModel {
 public:
  Equirectangular(int width, int height);
  CameraType type() const override { return CameraType::kEquirectangular; }
  int width() const override { return width_; }
  int height() const override { return height_; }
  bool project(const Eigen::Vector3d& direction, Eigen::Vector2d* pixel) const override;
  Eigen::Vector3d unproject(const Eigen::Vector2d& pixel) const override;
  std::unique_ptr<CameraModel> clone() const override;
  std::string describe() const override;
  // Pixels per radian (same on both axes because W = 2H).
  double pixels_per_radian() const { return width_ / (2.0 * 3.14159265358979323846); }

 private:
  int width_, height_;
};

// Pinhole camera: u = fx x/z + cx, v = fy y/z + cy (no distortion yet).
// The largest image side a file may declare (the CLI's --erp / --pinhole limit too): a larger
// value would wrap in the int a camera holds.
constexpr long long kMaxImageSide = 16384;

class Pinhole final : public CameraModel {
 public:
  Pinhole(double fx, double fy, double cx, double cy, int width, int height);
  CameraType type() const override { return CameraType::kPinhole; }
  int width() const override { return width_; }
  int height() const override { return height_; }
  bool project(const Eigen::Vector3d& direction, Eigen::Vector2d* pixel) const override;
  Eigen::Vector3d unproject(const Eigen::Vector2d& pixel) const override;
  std::unique_ptr<CameraModel> clone() const override;
  std::string describe() const override;
  double fx() const { return fx_; }
  double fy() const { return fy_; }
  double cx() const { return cx_; }
  double cy() const { return cy_; }
  // A square pinhole with the given horizontal field of view, centred principal point.
  static Pinhole from_fov(double hfov_rad, int width, int height);

 private:
  double fx_, fy_, cx_, cy_;
  int width_, height_;
};

// Cube map: six 90-degree pinhole faces sharing the ERP camera's centre.
enum class CubeFace { kFront = 0, kRight, kBack, kLeft, kUp, kDown };
constexpr int kNumCubeFaces = 6;
const char* to_string(CubeFace face);
// Rotation taking face-camera coordinates to the ERP camera frame (R_cam_face). Each
// face is an OpenCV camera; front/right/back/left keep y down (matching persp/ views),
// up looks along -y, down along +y.
Eigen::Matrix3d cube_face_rotation(CubeFace face);
// The pinhole model of one face with `size` x `size` pixels (f = size/2, c = size/2).
Pinhole cube_face_camera(int size);

std::unique_ptr<CameraModel> make_camera(CameraType type, int width, int height);

}  // namespace odgs
