#include "odgs/capture/camera_model.h"

#include <cmath>
#include <sstream>

#include "odgs/capture/conventions.h"
#include "odgs/capture/error.h"

namespace odgs {

Equirectangular::Equirectangular(int width, int height) : width_(width), height_(height) {
  if (width <= 0 || height <= 0 || width != 2 * height) {
    throw InputError("equirectangular camera needs W = 2H > 0, got " + std::to_string(width) +
                     "x" + std::to_string(height));
  }
}

bool Equirectangular::project(const Eigen::Vector3d& d, Eigen::Vector2d* pixel) const {
  if (!(d.squaredNorm() > 0.0) || !d.allFinite()) return false;
  double lon, lat;
  bearing_to_lonlat(d.x(), d.y(), d.z(), &lon, &lat);
  lonlat_to_erp_pixel(lon, lat, width_, height_, &pixel->x(), &pixel->y());
  return true;
}

Eigen::Vector3d Equirectangular::unproject(const Eigen::Vector2d& p) const {
  double lon, lat;
  erp_pixel_to_lonlat(p.x(), p.y(), width_, height_, &lon, &lat);
  Eigen::Vector3d b;
  lonlat_to_bearing(lon, lat, &b.x(), &b.y(), &b.z());
  return b;
}

std::unique_ptr<CameraModel> Equirectangular::clone() const {
  return std::make_unique<Equirectangular>(*this);
}

std::string Equirectangular::describe() const {
  return "equirectangular " + std::to_string(width_) + "x" + std::to_string(height_);
}

Pinhole::Pinhole(double fx, double fy, double cx, double cy, int width, int height)
    : fx_(fx), fy_(fy), cx_(cx), cy_(cy), width_(width), height_(height) {
  if (!(fx > 0) || !(fy > 0) || !std::isfinite(fx) || !std::isfinite(fy) || !std::isfinite(cx) ||
      !std::isfinite(cy) || width <= 0 || height <= 0) {
    std::ostringstream s;
    s << "pinhole camera needs fx, fy > 0 and a positive size, got fx=" << fx << " fy=" << fy
      << " cx=" << cx << " cy=" << cy << " size=" << width << "x" << height;
    throw InputError(s.str());
  }
}

bool Pinhole::project(const Eigen::Vector3d& d, Eigen::Vector2d* pixel) const {
  if (!(d.z() > 0.0) || !d.allFinite()) return false;
  pixel->x() = fx_ * d.x() / d.z() + cx_;
  pixel->y() = fy_ * d.y() / d.z() + cy_;
  return true;
}

Eigen::Vector3d Pinhole::unproject(const Eigen::Vector2d& p) const {
  return Eigen::Vector3d((p.x() - cx_) / fx_, (p.y() - cy_) / fy_, 1.0).normalized();
}

std::unique_ptr<CameraModel> Pinhole::clone() const { return std::make_unique<Pinhole>(*this); }

std::string Pinhole::describe() const {
  std::ostringstream s;
  s << "pinhole " << width_ << "x" << height_ << " fx=" << fx_ << " fy=" << fy_ << " cx=" << cx_
    << " cy=" << cy_;
  return s.str();
}

Pinhole Pinhole::from_fov(double hfov_rad, int width, int height) {
  const double f = 0.5 * width / std::tan(0.5 * hfov_rad);
  return Pinhole(f, f, 0.5 * width, 0.5 * height, width, height);
}

const char* to_string(CubeFace face) {
  switch (face) {
    case CubeFace::kFront: return "front";
    case CubeFace::kRight: return "right";
    case CubeFace::kBack: return "back";
    case CubeFace::kLeft: return "left";
    case CubeFace::kUp: return "up";
    case CubeFace::kDown: return "down";
  }
  return "?";
}

Eigen::Matrix3d cube_face_rotation(CubeFace face) {
  // Columns are the face camera's x, y, z axes expressed in the ERP camera frame.
  Eigen::Matrix3d R;
  switch (face) {
    case CubeFace::kFront: R << 1, 0, 0, 0, 1, 0, 0, 0, 1; break;      // z -> +z
    case CubeFace::kRight: R << 0, 0, 1, 0, 1, 0, -1, 0, 0; break;     // z -> +x
    case CubeFace::kBack: R << -1, 0, 0, 0, 1, 0, 0, 0, -1; break;     // z -> -z
    case CubeFace::kLeft: R << 0, 0, -1, 0, 1, 0, 1, 0, 0; break;      // z -> -x
    case CubeFace::kUp: R << 1, 0, 0, 0, 0, -1, 0, 1, 0; break;        // z -> -y, y -> +z
    case CubeFace::kDown: R << 1, 0, 0, 0, 0, 1, 0, -1, 0; break;      // z -> +y, y -> -z
  }
  return R;
}

Pinhole cube_face_camera(int size) { return Pinhole(0.5 * size, 0.5 * size, 0.5 * size, 0.5 * size, size, size); }

std::unique_ptr<CameraModel> make_camera(CameraType type, int width, int height) {
  if (type == CameraType::kEquirectangular) return std::make_unique<Equirectangular>(width, height);
  return std::make_unique<Pinhole>(Pinhole::from_fov(kPi<double> / 2, width, height));
}

}  // namespace odgs
