#include "odgs/splat/range_samples.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

#include "odgs/capture/error.h"

namespace odgs::splat {

void RangeSampleOptions::check() const {
  if (!(surfel_scale >= 0) || !std::isfinite(surfel_scale))
    throw InputError("train.range_samples.surfel_scale must be finite and >= 0");
  if (!(max_surfel_deg > 0 && max_surfel_deg <= 45)) throw InputError("train.range_samples.max_surfel_deg must be in (0, 45]");
  if (!(occlusion_margin >= 0) || !std::isfinite(occlusion_margin))
    throw InputError("train.range_samples.occlusion_margin must be finite and >= 0");
  if (!(map_margin >= 0) || !std::isfinite(map_margin))
    throw InputError("train.range_samples.map_margin must be finite and >= 0");
  if (!(min_range >= 0) || !std::isfinite(min_range)) throw InputError("train.range_samples.min_range must be finite and >= 0");
  if (map_check_iteration < 0) throw InputError("train.range_samples.map_check_iteration must be >= 0");
}

namespace {

// Pixel of a camera-frame point, false when it is off the image or too near.
bool pixel_of(const CameraModel& camera, const Eigen::Vector3d& p, double min_range, int* x, int* y) {
  if (!p.allFinite() || !(p.norm() > min_range)) return false;
  Eigen::Vector2d px;
  if (!camera.project(p, &px) || !px.allFinite() || !camera.in_image(px)) return false;
  *x = std::min(static_cast<int>(std::floor(px.x())), camera.width() - 1);
  *y = std::min(static_cast<int>(std::floor(px.y())), camera.height() - 1);
  return true;
}

// The unit bearing of every pixel centre, row-major.
std::vector<Eigen::Vector3f> pixel_bearings(const CameraModel& camera) {
  const int W = camera.width(), H = camera.height();
  std::vector<Eigen::Vector3f> b(static_cast<std::size_t>(W) * H);
  for (int y = 0; y < H; ++y)
    for (int x = 0; x < W; ++x) b[std::size_t(y) * W + x] = camera.unproject({x + 0.5, y + 0.5}).normalized().cast<float>();
  return b;
}

// Angle between the bearings of two pixels (radians).
double pixel_angle(const std::vector<Eigen::Vector3f>& b, int a, int c) {
  return std::acos(std::clamp(static_cast<double>(b[a].dot(b[c])), -1.0, 1.0));
}

}  // namespace

std::vector<Eigen::Vector3f> visible_range_samples(const std::vector<Eigen::Vector3f>& world,
                                                   const std::vector<float>& spacing,
                                                   const std::vector<Eigen::Vector3f>& normal, const CameraModel& camera,
                                                   const Pose& T_wc, const RangeSampleOptions& options) {
  if (spacing.size() != world.size() || normal.size() != world.size())
    throw std::invalid_argument("visible_range_samples: one spacing and one normal per point");
  const int W = camera.width(), H = camera.height();
  const bool wraps = camera.type() == CameraType::kEquirectangular;  // the longitude seam is no border
  const std::vector<Eigen::Vector3f> bearing = pixel_bearings(camera);
  const Eigen::Matrix3d R_cw = T_wc.rotation().transpose();
  struct Seen {
    Eigen::Vector3f p;
    int x, y;
    float rho;
    float incidence;  // |cos| of the angle between the ray and the normal (1 = unknown)
  };
  std::vector<Seen> seen;
  for (std::size_t i = 0; i < world.size(); ++i) {
    const Eigen::Vector3d p = R_cw * (world[i].cast<double>() - T_wc.t);
    int x = 0, y = 0;
    if (!pixel_of(camera, p, options.min_range, &x, &y)) continue;
    const Eigen::Vector3d n_c = R_cw * normal[i].cast<double>();
    const double incidence = n_c.norm() > 0.5 ? std::abs(n_c.normalized().dot(p.normalized())) : 1.0;
    seen.push_back({p.cast<float>(), x, y, static_cast<float>(std::max(0.0f, spacing[i]) * options.surfel_scale),
                    static_cast<float>(incidence)});
  }
  // z-buffer of the discs' far edges (range + radius): a disc does not hide what lies within
  // its own depth, such as the rest of a floor seen at a grazing angle.
  std::vector<float> far_edge(static_cast<std::size_t>(W) * H, std::numeric_limits<float>::infinity());
  const double max_angle = options.max_surfel_deg * M_PI / 180.0;
  for (const Seen& s : seen) {
    const float r = s.p.norm();
    // Only the pixels whose centre the disc covers: a disc smaller than a pixel (a far floor
    // at a grazing angle, many points to a pixel at different ranges) hides nothing.
    const int centre = s.y * W + s.x;
    const double a = std::min(max_angle, std::atan2(static_cast<double>(s.rho) * s.incidence, static_cast<double>(r)));
    // Half-extent in pixels from the local pixel angles (ERP: wider toward the poles).
    const int xn = s.x + 1 < W ? s.x + 1 : (wraps ? 0 : s.x - 1), yn = s.y + 1 < H ? s.y + 1 : s.y - 1;
    const double ax = std::max(1e-6, pixel_angle(bearing, centre, s.y * W + xn));
    const double ay = std::max(1e-6, pixel_angle(bearing, centre, yn * W + s.x));
    const int hx = static_cast<int>(std::min<double>(W / 2, std::ceil(a / ax)));
    const int hy = static_cast<int>(std::min<double>(H / 2, std::ceil(a / ay)));
    if (hx == 0 && hy == 0) continue;
    const Eigen::Vector3f dir = s.p / r;
    const float cos_a = static_cast<float>(std::cos(a));
    for (int y = std::max(0, s.y - hy); y <= std::min(H - 1, s.y + hy); ++y)
      for (int dx = -hx; dx <= hx; ++dx) {
        int x = s.x + dx;
        if (wraps) x = ((x % W) + W) % W;
        else if (x < 0 || x >= W) continue;
        const std::size_t k = std::size_t(y) * W + x;
        if (bearing[k].dot(dir) >= cos_a) far_edge[k] = std::min(far_edge[k], r + s.rho);
      }
  }
  std::vector<Eigen::Vector3f> out;
  out.reserve(seen.size());
  for (const Seen& s : seen)
    if (s.p.norm() <= (1.0 + options.occlusion_margin) * far_edge[std::size_t(s.y) * W + s.x]) out.push_back(s.p);
  return out;
}

std::vector<Eigen::Vector3f> filter_by_rendered_range(const std::vector<Eigen::Vector3f>& samples,
                                                      const CameraModel& camera, const float* median_range,
                                                      const RangeSampleOptions& options) {
  std::vector<Eigen::Vector3f> out;
  out.reserve(samples.size());
  for (const Eigen::Vector3f& p : samples) {
    int x = 0, y = 0;
    if (!pixel_of(camera, p.cast<double>(), options.min_range, &x, &y)) continue;
    const float m = median_range[std::size_t(y) * camera.width() + x];
    if (!(m > 0) || p.norm() <= (1.0 + options.map_margin) * m) out.push_back(p);
  }
  return out;
}

}  // namespace odgs::splat
