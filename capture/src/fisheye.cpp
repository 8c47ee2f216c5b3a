#include "odgs/capture/fisheye.h"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "odgs/capture/error.h"

namespace odgs {

namespace {
constexpr double kPiD = 3.14159265358979323846;

void check_common(const char* model, double fx, double fy, double max_theta) {
  if (!(fx > 0) || !(fy > 0)) throw InputError(model, 0, "focal lengths must be > 0");
  if (!(max_theta > 0) || max_theta > kPiD) throw InputError(model, 0, "field of view must be in (0, 360] degrees");
}
}  // namespace

KannalaBrandt::KannalaBrandt(double fx, double fy, double cx, double cy, const Eigen::Vector4d& k, double max_theta)
    : fx_(fx), fy_(fy), cx_(cx), cy_(cy), k_(k) {
  check_common("kannala_brandt", fx, fy, max_theta);
  max_theta_ = max_theta;
  // Unprojection needs theta_d(theta) increasing on the whole field of view.
  double prev = -1.0;
  for (int i = 0; i <= 1000; ++i) {
    const double t = max_theta * i / 1000.0;
    const double d = distorted_theta(t);
    if (!(d > prev)) throw InputError("kannala_brandt", 0, "distortion polynomial is not increasing up to the field of view");
    prev = d;
  }
}

double KannalaBrandt::distorted_theta(double t) const {
  const double t2 = t * t;
  return t * (1.0 + t2 * (k_[0] + t2 * (k_[1] + t2 * (k_[2] + t2 * k_[3]))));
}

bool KannalaBrandt::project(const Eigen::Vector3d& d, Eigen::Vector2d* pixel) const {
  const double r = std::hypot(d.x(), d.y());
  const double theta = std::atan2(r, d.z());  // atan2, not atan(r/z): valid beyond 90 degrees
  if (theta > max_theta_ || (r == 0.0 && d.z() <= 0.0)) return false;
  if (r < 1e-12) {
    *pixel = Eigen::Vector2d(cx_, cy_);
    return true;
  }
  const double s = distorted_theta(theta) / r;
  *pixel = Eigen::Vector2d(fx_ * s * d.x() + cx_, fy_ * s * d.y() + cy_);
  return true;
}

bool KannalaBrandt::unproject(const Eigen::Vector2d& pixel, Eigen::Vector3d* bearing) const {
  const double mx = (pixel.x() - cx_) / fx_, my = (pixel.y() - cy_) / fy_;
  const double td = std::hypot(mx, my);
  if (td < 1e-12) {
    *bearing = Eigen::Vector3d(0, 0, 1);
    return true;
  }
  if (td > distorted_theta(max_theta_)) return false;
  double t = td;
  for (int it = 0; it < 20; ++it) {
    const double t2 = t * t;
    const double f = distorted_theta(t) - td;
    const double df = 1.0 + t2 * (3 * k_[0] + t2 * (5 * k_[1] + t2 * (7 * k_[2] + t2 * 9 * k_[3])));
    const double step = f / df;
    t -= step;
    if (std::fabs(step) < 1e-14) break;
  }
  if (!(t >= 0) || t > max_theta_ + 1e-9) return false;
  const double s = std::sin(t) / td;
  *bearing = Eigen::Vector3d(s * mx, s * my, std::cos(t));
  return true;
}

std::string KannalaBrandt::describe() const {
  char buf[192];
  std::snprintf(buf, sizeof buf, "kannala_brandt fx=%.3f fy=%.3f cx=%.3f cy=%.3f k=[%g %g %g %g] fov=%.1f deg", fx_, fy_,
                cx_, cy_, k_[0], k_[1], k_[2], k_[3], 2 * max_theta_ * 180 / kPiD);
  return buf;
}

DoubleSphere::DoubleSphere(double fx, double fy, double cx, double cy, double xi, double alpha, double max_theta)
    : fx_(fx), fy_(fy), cx_(cx), cy_(cy), xi_(xi), alpha_(alpha) {
  check_common("double_sphere", fx, fy, max_theta);
  if (!(alpha >= 0 && alpha <= 1)) throw InputError("double_sphere", 0, "alpha must be in [0, 1]");
  if (!(xi > -1 && xi < 1)) throw InputError("double_sphere", 0, "xi must be in (-1, 1)");
  max_theta_ = max_theta;
}

bool DoubleSphere::project(const Eigen::Vector3d& d, Eigen::Vector2d* pixel) const {
  const double x = d.x(), y = d.y(), z = d.z();
  const double d1 = d.norm();
  if (d1 == 0.0) return false;
  if (std::acos(std::clamp(z / d1, -1.0, 1.0)) > max_theta_) return false;
  const double w1 = alpha_ <= 0.5 ? alpha_ / (1 - alpha_) : (1 - alpha_) / alpha_;
  const double w2 = (w1 + xi_) / std::sqrt(2 * w1 * xi_ + xi_ * xi_ + 1);
  if (z <= -w2 * d1) return false;
  const double zs = xi_ * d1 + z;
  const double d2 = std::sqrt(x * x + y * y + zs * zs);
  const double denom = alpha_ * d2 + (1 - alpha_) * zs;
  if (!(denom > 0)) return false;
  *pixel = Eigen::Vector2d(fx_ * x / denom + cx_, fy_ * y / denom + cy_);
  return true;
}

bool DoubleSphere::unproject(const Eigen::Vector2d& pixel, Eigen::Vector3d* bearing) const {
  const double mx = (pixel.x() - cx_) / fx_, my = (pixel.y() - cy_) / fy_;
  const double r2 = mx * mx + my * my;
  if (alpha_ > 0.5 && r2 > 1.0 / (2 * alpha_ - 1)) return false;
  const double mz = (1 - alpha_ * alpha_ * r2) / (alpha_ * std::sqrt(1 - (2 * alpha_ - 1) * r2) + 1 - alpha_);
  const double k = (mz * xi_ + std::sqrt(mz * mz + (1 - xi_ * xi_) * r2)) / (mz * mz + r2);
  Eigen::Vector3d b(k * mx, k * my, k * mz - xi_);
  b.normalize();
  if (!b.allFinite() || std::acos(std::clamp(b.z(), -1.0, 1.0)) > max_theta_ + 1e-9) return false;
  *bearing = b;
  return true;
}

std::string DoubleSphere::describe() const {
  char buf[192];
  std::snprintf(buf, sizeof buf, "double_sphere fx=%.3f fy=%.3f cx=%.3f cy=%.3f xi=%g alpha=%g fov=%.1f deg", fx_, fy_,
                cx_, cy_, xi_, alpha_, 2 * max_theta_ * 180 / kPiD);
  return buf;
}

}  // namespace odgs
