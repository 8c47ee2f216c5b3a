// IncrementalMapper::insert: Gaussians only where the map does not explain a keyframe.
#include <algorithm>
#include <cmath>

#include "odgs/capture/conventions.h"
#include "odgs/splat/floor_bound.h"
#include "odgs/splat/mapper.h"

namespace odgs::splat {

namespace {

// The front end's points as seen from the keyframe: unit bearings and ranges.
struct PointBearings {
  std::vector<Eigen::Vector3d> b;
  std::vector<double> range;
};

PointBearings bearings_of(const std::vector<Eigen::Vector3d>& points_w, const Pose& T_wc) {
  PointBearings pb;
  const Eigen::Matrix3d R_cw = T_wc.rotation().transpose();
  for (const auto& X : points_w) {
    const Eigen::Vector3d p = R_cw * (X - T_wc.t);
    const double r = p.norm();
    if (!(r > 1e-6) || !std::isfinite(r)) continue;
    pb.b.push_back(p / r);
    pb.range.push_back(r);
  }
  return pb;
}

// A front-end point within the cone around a ray: -cos of its angle to the ray (nearest
// first), its range, its index in PointBearings.
struct ConePoint {
  double neg_cos, range;
  std::size_t index;
};

// The points within the cone cos(angle) >= cos_max around `bearing`. Brute force: a keyframe
// sees a few hundred points.
void gather_cone(const PointBearings& pb, const Eigen::Vector3d& bearing, double cos_max, std::vector<ConePoint>* cone) {
  cone->clear();
  for (std::size_t i = 0; i < pb.b.size(); ++i) {
    const double c = pb.b[i].dot(bearing);
    if (c >= cos_max) cone->push_back({-c, pb.range[i], i});
  }
}

// Median range of the `k` cone points closest in angle to the ray (ties: the nearer range
// first); 0 for an empty cone. Reorders `cone`.
double median_range_of_nearest(std::vector<ConePoint>* cone, int k, std::vector<double>* ranges) {
  if (cone->empty()) return 0.0;
  const std::size_t n = std::min<std::size_t>(static_cast<std::size_t>(k), cone->size());
  std::partial_sort(cone->begin(), cone->begin() + n, cone->end(), [](const ConePoint& a, const ConePoint& b) {
    return a.neg_cos < b.neg_cos || (a.neg_cos == b.neg_cos && a.range < b.range);
  });
  ranges->resize(n);
  for (std::size_t i = 0; i < n; ++i) (*ranges)[i] = (*cone)[i].range;
  std::nth_element(ranges->begin(), ranges->begin() + n / 2, ranges->end());
  return (*ranges)[n / 2];
}

// True when the cone's points surround the ray: seen on the tangent plane at `bearing`, no
// half-plane through the ray holds them all (the largest angle between consecutive directions
// to them is below 180 deg). A range taken from points that surround a ray interpolates a
// surface between them (a textureless wall or floor patch between textured edges); from points
// all on one side it extrapolates past an edge, e.g. the sky above a wall top at the wall's
// range, a floater in front of the sky for every other view.
bool cone_surrounds(const PointBearings& pb, const Eigen::Vector3d& bearing, const std::vector<ConePoint>& cone,
                    std::vector<double>* angles) {
  if (cone.size() < 3) return false;
  const Eigen::Vector3d e1 = bearing.unitOrthogonal(), e2 = bearing.cross(e1);
  angles->clear();
  for (const ConePoint& q : cone) angles->push_back(std::atan2(pb.b[q.index].dot(e2), pb.b[q.index].dot(e1)));
  std::sort(angles->begin(), angles->end());
  double gap = angles->front() + 2.0 * M_PI - angles->back();
  for (std::size_t i = 1; i < angles->size(); ++i) gap = std::max(gap, (*angles)[i] - (*angles)[i - 1]);
  return gap < M_PI;
}

void append_gaussian(GaussianModel* m, const Eigen::Vector3d& X, double sigma, const float* rgb, float opacity) {
  const std::size_t i = m->size();
  m->resize(i + 1);
  for (int k = 0; k < 3; ++k) {
    m->mean[i * 3 + k] = static_cast<float>(X[k]);
    m->log_scale[i * 3 + k] = static_cast<float>(std::log(std::max(sigma, 1e-6)));
  }
  m->quat[i * 4] = 1.0f;
  m->opacity[i] = inverse_sigmoid(opacity);
  m->set_rgb(i, std::clamp(rgb[0], 0.0f, 1.0f), std::clamp(rgb[1], 0.0f, 1.0f), std::clamp(rgb[2], 0.0f, 1.0f));
}

// Where an unexplained ray's Gaussian goes, and which rule said so.
struct RayDepth {
  enum class Source { kNone, kMap, kPoints, kCoarse, kFloor };
  double range = 0;
  Source source = Source::kNone;
  bool extrapolated = false;  // kCoarse from points all on one side of the ray
  bool floor_clamped = false;
};

// The depth rules of one keyframe: the map's own depth where it is confident, the front end's
// points near the ray, the coarse neighbourhood in textureless areas.
class RayDepthRules {
 public:
  RayDepthRules(const MapperOptions& o, const MapperFrame& f, const RenderOutput* map_render)
      : o_(o), pb_(bearings_of(f.points_w, f.T_wc)), map_(map_render),
        cos_fine_(std::cos(o.point_depth_max_angle_deg * M_PI / 180.0)),
        cos_coarse_(o.coarse_depth_max_angle_deg > o.point_depth_max_angle_deg
                        ? std::cos(o.coarse_depth_max_angle_deg * M_PI / 180.0)
                        : 1.0) {}

  RayDepth depth(const Eigen::Vector3d& bearing, std::size_t pixel, float alpha) {
    RayDepth d;
    if (map_ && alpha >= o_.confident_alpha) {
      d.range = map_->depth[pixel] / alpha;
      d.source = RayDepth::Source::kMap;
      return d;
    }
    gather_cone(pb_, bearing, cos_fine_, &cone_);
    d.range = median_range_of_nearest(&cone_, o_.point_depth_neighbours, &ranges_);
    if (d.range > 0) {
      d.source = RayDepth::Source::kPoints;
    } else if (cos_coarse_ < 1.0) {
      gather_cone(pb_, bearing, cos_coarse_, &cone_);
      d.extrapolated = !cone_surrounds(pb_, bearing, cone_, &angles_);
      if (!d.extrapolated || o_.extrapolated_opacity > 0)
        d.range = median_range_of_nearest(&cone_, o_.point_depth_neighbours, &ranges_);
      if (d.range > 0) d.source = RayDepth::Source::kCoarse;
    }
    return d;
  }

 private:
  const MapperOptions& o_;
  const PointBearings pb_;
  const RenderOutput* map_;
  const double cos_fine_, cos_coarse_;
  std::vector<ConePoint> cone_;                    // scratch, reused across rays
  std::vector<double> ranges_, angles_;
};

// The floor bound of insertion (MapperOptions::floor_bound): nothing beyond where a downward
// ray meets the floor within reach, and that range for rays with no other depth.
class FloorBound {
 public:
  FloorBound(const MapperOptions& o, const std::optional<FloorPlane>& floor_w, const Pose& T_wc, const Trainer& trainer)
      : o_(o), floor_(o.floor_bound && floor_w ? &*floor_w : nullptr), T_wc_(T_wc), R_wc_(T_wc.rotation()),
        min_down_(std::sin(o.floor_min_depression_deg * M_PI / 180.0)) {
    if (!floor_) return;
    height_ = floor_->head<3>().dot(T_wc.t) + floor_->w();
    centres_ = trainer.view_centres();
  }

  void bound(const Eigen::Vector3d& bearing, RayDepth* d) const {
    if (!floor_ || !(height_ > 0)) return;
    const double down = -floor_->head<3>().dot(R_wc_ * bearing);  // > 0: the ray heads down
    if (!(down > min_down_)) return;
    const double t = height_ / down;
    if (!splat::floor_within_reach(*floor_, centres_, o_.floor_reach, T_wc_.t + R_wc_ * (bearing * t), &T_wc_.t)) return;
    if (!(d->range > 0)) {
      d->range = t;
      d->source = RayDepth::Source::kFloor;
    } else if (d->range > t) {
      d->range = t;
      d->floor_clamped = true;
    }
  }

 private:
  const MapperOptions& o_;
  const FloorPlane* floor_;
  Pose T_wc_;
  Eigen::Matrix3d R_wc_;
  std::vector<Eigen::Vector3d> centres_;
  double min_down_, height_ = 0;
};

void count(const RayDepth& d, InsertStats* st) {
  switch (d.source) {
    case RayDepth::Source::kMap: ++st->from_map_depth; break;
    case RayDepth::Source::kPoints: ++st->from_point_depth; break;
    case RayDepth::Source::kCoarse: ++st->from_coarse_depth, st->coarse_extrapolated += d.extrapolated; break;
    case RayDepth::Source::kFloor: ++st->from_floor; break;
    case RayDepth::Source::kNone: break;
  }
  st->floor_clamped += d.floor_clamped;
}

// Angular spacing of one pixel: the ERP row spacing, or the angle between the two pixel
// centres nearest a pinhole's image centre.
double pixel_angle(const CameraModel& cam) {
  if (cam.type() == CameraType::kEquirectangular) return 2.0 * M_PI / cam.width();
  const double u = std::floor(cam.width() * 0.5) - 0.5, v = cam.height() * 0.5;
  const Eigen::Vector3d a = cam.unproject({u, v}), b = cam.unproject({u + 1.0, v});
  return std::atan2(a.cross(b).norm(), a.dot(b));
}

}  // namespace

InsertStats IncrementalMapper::insert(const MapperFrame& f, ViewExposure* exposure) {
  InsertStats st;
  const CameraModel& cam = *f.camera;
  const int W = cam.width(), H = cam.height();
  RenderOutput out;
  const bool empty = trainer_.model().empty();
  if (!empty) {
    RenderOptions ro = trainer_.options().render;
    ro.render_depth = true;
    trainer_.rasterizer().forward(trainer_.model(), cam, f.T_wc, ro, &out);
  }
  // With per-view exposures, what the map does not explain and the colours it is given are
  // judged in the map's radiometry: the keyframe's image with its exposure removed.
  const std::size_t pixels = static_cast<std::size_t>(W) * H;
  Exposure e;
  std::vector<float> unexposed;
  const float* image = f.rgb.data();
  if (options_.optimise_exposure) {
    if (!empty)
      if (const auto fitted = fit_exposure(out.rgb.data(), out.alpha.data(), f.rgb.data(), pixels,
                                           options_.confident_alpha, exposure_min_pixels(pixels))) {
        exposure->fit = *fitted;
        exposure->exposure = fitted->relative_to(trainer_.mean_exposure_fit());  // the gauge before this view joins it
      }
    e = exposure->exposure;
    if (!e.identity()) {
      unexposed.resize(pixels * 3);
      remove_exposure(e, f.rgb.data(), pixels, unexposed.data());
      image = unexposed.data();
    }
  }
  const std::size_t budget = trainer_.options().densify.max_gaussians;
  std::size_t room = options_.max_insert_per_keyframe;
  if (budget > 0) room = std::min(room, budget > trainer_.model().size() ? budget - trainer_.model().size() : 0);

  GaussianModel add;
  add.max_sh_degree = trainer_.model().max_sh_degree;
  const double angle = pixel_angle(cam);
  const int stride = std::max(1, static_cast<int>(std::lround(options_.insert_spacing_deg * M_PI / 180.0 / angle)));
  const double spacing = stride * angle;
  RayDepthRules depth_rules(options_, f, empty ? nullptr : &out);
  const FloorBound floor_bound(options_, floor_w_, f.T_wc, trainer_);
  for (int j = stride / 2; j < H; j += stride) {
    // Uniform on the sphere: an ERP row at latitude lat holds cos(lat) x W px of circumference.
    int cols = W / stride;
    if (cam.type() == CameraType::kEquirectangular) {
      const double lat = M_PI * (0.5 - (j + 0.5) / H);
      cols = std::max(1, static_cast<int>(std::lround(W * std::cos(lat) / stride)));
    }
    for (int c = 0; c < cols; ++c) {
      const int i = std::min(W - 1, static_cast<int>((c + 0.5) * W / cols));
      ++st.candidates;
      const std::size_t p = static_cast<std::size_t>(j) * W + i;
      const float* target = &image[p * 3];
      const float alpha = empty ? 0.0f : out.alpha[p];
      float err = 1.0f;
      if (!empty) err = (std::abs(out.rgb[p * 3] - target[0]) + std::abs(out.rgb[p * 3 + 1] - target[1]) +
                         std::abs(out.rgb[p * 3 + 2] - target[2])) / 3.0f;
      if (alpha >= options_.insert_max_alpha && err <= options_.insert_min_error) continue;
      ++st.unexplained;
      const Eigen::Vector3d b = cam.unproject({i + 0.5, j + 0.5});
      RayDepth d = depth_rules.depth(b, p, alpha);
      floor_bound.bound(b, &d);
      if (!(d.range > trainer_.options().render.near) || !std::isfinite(d.range)) {
        ++st.no_depth;
        continue;
      }
      if (add.size() >= room) {
        ++st.budget_limited;
        continue;
      }
      // A guess past the points' edge stays faint, also when the floor clamps it.
      const bool faint = d.source == RayDepth::Source::kCoarse && d.extrapolated;
      append_gaussian(&add, f.T_wc.t + f.T_wc.rotation() * (b * d.range),
                      options_.insert_size_factor * spacing * d.range * 0.5, target,
                      faint ? options_.extrapolated_opacity : options_.insert_opacity);
      count(d, &st);
    }
  }
  seed_from_new_points(f, image, e, empty ? nullptr : &out, spacing, room, &add, &st);
  if (!add.empty()) trainer_.add_gaussians(add);
  return st;
}

// New triangulated points where the map is still transparent.
void IncrementalMapper::seed_from_new_points(const MapperFrame& f, const float* image, const Exposure& exposure,
                                             const RenderOutput* map_render, double spacing, std::size_t room,
                                             GaussianModel* add, InsertStats* st) const {
  const CameraModel& cam = *f.camera;
  const Eigen::Matrix3d R_wc = f.T_wc.rotation();
  for (std::size_t k = 0; k < f.points_w.size() && k < f.points_new.size(); ++k) {
    if (!f.points_new[k]) continue;
    const Eigen::Vector3d pc = R_wc.transpose() * (f.points_w[k] - f.T_wc.t);
    Eigen::Vector2d px;
    const double r = pc.norm();
    if (!(r > trainer_.options().render.near) || !cam.project(pc, &px) || !cam.in_image(px)) continue;
    const std::size_t p = static_cast<std::size_t>(px.y()) * cam.width() + static_cast<std::size_t>(px.x());
    if (map_render && map_render->alpha[p] >= options_.insert_max_alpha) continue;
    if (add->size() >= room) {
      ++st->budget_limited;
      continue;
    }
    // The point's colour (from the keyframe's image, like `image`) in the map's radiometry.
    float c[3];
    if (f.points_rgb.size() > k) remove_exposure(exposure, f.points_rgb[k].data(), 1, c);
    else std::copy(&image[p * 3], &image[p * 3] + 3, c);
    append_gaussian(add, f.points_w[k], options_.insert_size_factor * spacing * r * 0.5, c, options_.insert_opacity);
    ++st->from_new_points;
  }
}

}  // namespace odgs::splat
