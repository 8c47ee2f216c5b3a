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

// Median range of the `k` points closest in angle to `bearing`, within `max_angle`;
// 0 when none is that close. Brute force: a keyframe sees a few hundred points.
double interpolated_range(const PointBearings& pb, const Eigen::Vector3d& bearing, double cos_max, int k,
                          std::vector<std::pair<double, double>>* scratch) {
  scratch->clear();
  for (std::size_t i = 0; i < pb.b.size(); ++i) {
    const double c = pb.b[i].dot(bearing);
    if (c >= cos_max) scratch->emplace_back(-c, pb.range[i]);
  }
  if (scratch->empty()) return 0.0;
  const std::size_t n = std::min<std::size_t>(static_cast<std::size_t>(k), scratch->size());
  std::partial_sort(scratch->begin(), scratch->begin() + n, scratch->end());
  std::vector<double> r(n);
  for (std::size_t i = 0; i < n; ++i) r[i] = (*scratch)[i].second;
  std::nth_element(r.begin(), r.begin() + n / 2, r.end());
  return r[n / 2];
}

// True when the points within the cone around `bearing` surround it: seen on the tangent
// plane at the bearing, no half-plane through the bearing holds them all (the largest angle
// between consecutive directions to them is below 180 deg). A range taken from points that
// surround a ray interpolates a surface between them (a textureless wall or floor patch between
// textured edges); from points all on one side it extrapolates past an edge, e.g. the sky above
// a wall top at the wall's range, a floater in front of the sky for every other view.
bool points_surround(const PointBearings& pb, const Eigen::Vector3d& bearing, double cos_max,
                     std::vector<double>* angles) {
  const Eigen::Vector3d e1 = bearing.unitOrthogonal(), e2 = bearing.cross(e1);
  angles->clear();
  for (std::size_t i = 0; i < pb.b.size(); ++i)
    if (pb.b[i].dot(bearing) >= cos_max) angles->push_back(std::atan2(pb.b[i].dot(e2), pb.b[i].dot(e1)));
  if (angles->size() < 3) return false;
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

}  // namespace

InsertStats IncrementalMapper::insert(const MapperFrame& f) {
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
  const PointBearings pb = bearings_of(f.points_w, f.T_wc);
  const double cos_max = std::cos(options_.point_depth_max_angle_deg * M_PI / 180.0);
  const double cos_coarse = options_.coarse_depth_max_angle_deg > options_.point_depth_max_angle_deg
                                ? std::cos(options_.coarse_depth_max_angle_deg * M_PI / 180.0)
                                : 1.0;
  const std::size_t budget = trainer_.options().densify.max_gaussians;
  std::size_t room = options_.max_insert_per_keyframe;
  if (budget > 0) room = std::min(room, budget > trainer_.model().size() ? budget - trainer_.model().size() : 0);

  GaussianModel add;
  add.max_sh_degree = trainer_.model().max_sh_degree;
  const Eigen::Matrix3d R_wc = f.T_wc.rotation();
  const int stride = options_.insert_stride_px;
  // Angular spacing of the samples: the ERP row spacing for ERP, the centre pixel for pinhole.
  const double pixel_angle = cam.type() == CameraType::kEquirectangular ? 2.0 * M_PI / W
                                                                      : std::abs(cam.unproject({W * 0.5 + 0.5, H * 0.5}).x() /
                                                                                 cam.unproject({W * 0.5 + 0.5, H * 0.5}).z());
  const double spacing = stride * pixel_angle;
  // Floor bound: camera height above the floor plane (map units) and the rays' downward
  // component threshold.
  const bool floor = options_.floor_bound && floor_w_.has_value();
  const Eigen::Vector3d floor_n = floor ? Eigen::Vector3d(floor_w_->head<3>()) : Eigen::Vector3d::UnitZ();
  const double cam_height = floor ? floor_n.dot(f.T_wc.t) + floor_w_->w() : 0.0;
  const double min_down = std::sin(options_.floor_min_depression_deg * M_PI / 180.0);
  const std::vector<Eigen::Vector3d> centres = floor ? trainer_.view_centres() : std::vector<Eigen::Vector3d>();
  std::vector<std::pair<double, double>> scratch;
  std::vector<double> angles;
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
      const float* target = &f.rgb[p * 3];
      const float alpha = empty ? 0.0f : out.alpha[p];
      float err = 1.0f;
      if (!empty) err = (std::abs(out.rgb[p * 3] - target[0]) + std::abs(out.rgb[p * 3 + 1] - target[1]) +
                         std::abs(out.rgb[p * 3 + 2] - target[2])) / 3.0f;
      if (alpha >= options_.insert_max_alpha && err <= options_.insert_min_error) continue;
      ++st.unexplained;
      const Eigen::Vector3d b = cam.unproject({i + 0.5, j + 0.5});
      double range = 0;
      bool from_map = false, coarse = false, extrapolated = false;
      if (!empty && alpha >= options_.confident_alpha) {
        range = out.depth[p] / alpha;
        from_map = true;
      } else {
        range = interpolated_range(pb, b, cos_max, options_.point_depth_neighbours, &scratch);
        if (!(range > 0) && cos_coarse < 1.0) {
          extrapolated = !points_surround(pb, b, cos_coarse, &angles);
          if (!extrapolated || options_.extrapolated_opacity > 0)
            range = interpolated_range(pb, b, cos_coarse, options_.point_depth_neighbours, &scratch);
          coarse = range > 0;
        }
      }
      bool on_floor = false;
      if (floor && cam_height > 0) {
        const double down = -floor_n.dot(R_wc * b);  // > 0: the ray heads down
        if (down > min_down &&
            splat::floor_within_reach(*floor_w_, centres, options_.floor_reach,
                                      f.T_wc.t + R_wc * (b * (cam_height / down)), &f.T_wc.t)) {
          const double t = cam_height / down;
          if (!(range > 0)) {
            range = t;
            on_floor = true;
          } else if (range > t) {
            range = t;
            ++st.floor_clamped;
          }
        }
      }
      if (!(range > trainer_.options().render.near) || !std::isfinite(range)) {
        ++st.no_depth;
        continue;
      }
      if (add.size() >= room) {
        ++st.budget_limited;
        continue;
      }
      const bool faint = coarse && extrapolated && !on_floor;  // a clamp onto the floor keeps the guess's alpha
      append_gaussian(&add, f.T_wc.t + R_wc * (b * range), options_.insert_size_factor * spacing * range * 0.5, target,
                      faint ? options_.extrapolated_opacity : options_.insert_opacity);
      ++(on_floor ? st.from_floor : from_map ? st.from_map_depth : coarse ? st.from_coarse_depth : st.from_point_depth);
      if (faint) ++st.coarse_extrapolated;
    }
  }
  // New triangulated points where the map is still transparent.
  for (std::size_t k = 0; k < f.points_w.size() && k < f.points_new.size(); ++k) {
    if (!f.points_new[k]) continue;
    const Eigen::Vector3d pc = R_wc.transpose() * (f.points_w[k] - f.T_wc.t);
    Eigen::Vector2d px;
    const double r = pc.norm();
    if (!(r > trainer_.options().render.near) || !cam.project(pc, &px) || !cam.in_image(px)) continue;
    const std::size_t p = static_cast<std::size_t>(px.y()) * W + static_cast<std::size_t>(px.x());
    if (!empty && out.alpha[p] >= options_.insert_max_alpha) continue;
    if (add.size() >= room) {
      ++st.budget_limited;
      continue;
    }
    const float* c = f.points_rgb.size() > k ? f.points_rgb[k].data() : &f.rgb[p * 3];
    append_gaussian(&add, f.points_w[k], options_.insert_size_factor * spacing * r * 0.5, c, options_.insert_opacity);
    ++st.from_new_points;
  }
  if (!add.empty()) trainer_.add_gaussians(add);
  return st;
}

}  // namespace odgs::splat
