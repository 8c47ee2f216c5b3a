// IncrementalMapper: views, replay schedule, pose corrections (insertion: mapper_insert.cpp).
#include "odgs/splat/mapper.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>
#include <stdexcept>

#include "odgs/capture/error.h"
#include "odgs/splat/floor_bound.h"

namespace odgs::splat {

void MapperOptions::check() const {
  if (!(insert_spacing_deg > 0 && insert_spacing_deg <= 45)) throw InputError("mapper.insert_spacing_deg must be in (0, 45]");
  if (!(insert_max_alpha >= 0 && insert_max_alpha <= 1)) throw InputError("mapper.insert_max_alpha must be in [0, 1]");
  if (!(insert_min_error > 0)) throw InputError("mapper.insert_min_error must be > 0");
  if (!(insert_opacity > 0 && insert_opacity < 1)) throw InputError("mapper.insert_opacity must be in (0, 1)");
  if (!(insert_size_factor > 0)) throw InputError("mapper.insert_size_factor must be > 0");
  if (!(confident_alpha > 0 && confident_alpha <= 1)) throw InputError("mapper.confident_alpha must be in (0, 1]");
  if (!(point_depth_max_angle_deg > 0 && point_depth_max_angle_deg < 90))
    throw InputError("mapper.point_depth_max_angle_deg must be in (0, 90)");
  if (!(coarse_depth_max_angle_deg >= 0 && coarse_depth_max_angle_deg < 90))
    throw InputError("mapper.coarse_depth_max_angle_deg must be in [0, 90)");
  if (!(extrapolated_opacity >= 0 && extrapolated_opacity < 1))
    throw InputError("mapper.extrapolated_opacity must be in [0, 1)");
  if (point_depth_neighbours < 1) throw InputError("mapper.point_depth_neighbours must be >= 1");
  if (recent_views < 1) throw InputError("mapper.recent_views must be >= 1");
  if (!(recent_share >= 0 && recent_share <= 1)) throw InputError("mapper.recent_share must be in [0, 1]");
  if (!(staleness_iterations > 0)) throw InputError("mapper.staleness_iterations must be > 0");
  if (!(mean_lr_factor > 0) || !std::isfinite(mean_lr_factor)) throw InputError("mapper.mean_lr_factor must be finite and > 0");
  if (densify_interval < 1 || densify_start < 0) throw InputError("mapper.densify_interval >= 1 and densify_start >= 0 required");
  if (sh_increase_interval < 1) throw InputError("mapper.sh_increase_interval must be >= 1");
  if (!(pose_lr_rotation >= 0) || !(pose_lr_translation >= 0)) throw InputError("mapper.pose_lr_* must be >= 0");
  if (!(floor_min_depression_deg >= 0 && floor_min_depression_deg < 90))
    throw InputError("mapper.floor_min_depression_deg must be in [0, 90)");
  if (!(floor_tolerance >= 0 && floor_tolerance < 1)) throw InputError("mapper.floor_tolerance must be in [0, 1)");
  if (!(floor_reach >= 0) || !std::isfinite(floor_reach)) throw InputError("mapper.floor_reach must be finite and >= 0");
  if (pose_warmup_iterations < 0) throw InputError("mapper.pose_warmup_iterations must be >= 0");
}

namespace {
TrainerOptions mapping_trainer_options(TrainerOptions o, const MapperOptions& mapper) {
  if (mapper.max_gaussians > 0) o.densify.max_gaussians = mapper.max_gaussians;
  o.exposure.optimise = mapper.optimise_exposure;  // the mapper fits views itself (fit_view); one switch
  o.exposure.min_alpha = mapper.confident_alpha;
  // The map grows with the keyframes (insertion where it does not explain them), not on the
  // offline trainer's schedule, whose window the mapper's open-ended iteration count does not
  // have: its budget holds from the start.
  o.densify.growth_fraction = 0.0f;
  return o;
}
}  // namespace

IncrementalMapper::IncrementalMapper(const MapperOptions& options, const TrainerOptions& trainer_options,
                                     std::unique_ptr<Rasterizer> rasterizer)
    : options_(options), trainer_(mapping_trainer_options(trainer_options, options), std::move(rasterizer)),
      rng_(options.seed) {
  options_.check();
}

InsertStats IncrementalMapper::add_frame(MapperFrame frame) {
  if (!frame.camera) throw std::invalid_argument("IncrementalMapper::add_frame: frame without camera");
  if (!frame.T_wc.is_finite()) throw InputError("mapper: non-finite pose for frame " + frame.name);
  InsertStats ins;
  if (frame.floor_w) {
    const Eigen::Vector4d& f = *frame.floor_w;
    if (valid_floor_plane(f)) floor_w_ = f;
  }
  if (frame.keyframe && !trainer_.model().empty()) move_gaussians_above_floor();
  MapperViewState s;
  ViewExposure exposure;
  if (options_.optimise_exposure && !state_.empty()) exposure.exposure = trainer_.views().back().exposure;  // until fitted
  if (frame.keyframe || trainer_.model().empty()) {
    ins = insert(frame, &exposure);
    total_ += ins;
  }
  s.frame_index = frame.frame_index;
  s.timestamp = frame.timestamp;
  s.T_frontend = frame.T_wc;
  s.keyframe = frame.keyframe;
  // The front end's points this keyframe sees, as range samples in its camera frame (they
  // stay with the camera when its pose is corrected).
  std::vector<Eigen::Vector3f> depth_points;
  const Pose T_cw = frame.T_wc.inverse();
  for (const Eigen::Vector3d& X : frame.points_w)
    if (X.allFinite()) depth_points.push_back((T_cw * X).cast<float>());
  append_view(frame.name, frame.camera, std::move(frame.rgb), std::move(depth_points), s, exposure);
  if (exposure.fit) trainer_.update_exposure_gauge();
  if (options_.max_views > 0 && state_.size() > options_.max_views) {
    // The oldest non-keyframe view (never view 0: the gauge, nor the one just added).
    for (std::size_t i = 1; i + 1 < state_.size(); ++i)
      if (!state_[i].keyframe) {
        trainer_.remove_view(static_cast<int>(i));
        update_scene_depth();
        state_.erase(state_.begin() + static_cast<std::ptrdiff_t>(i));
        ++views_removed_;
        break;
      }
  }
  return ins;
}

InsertStats& InsertStats::operator+=(const InsertStats& o) {
  candidates += o.candidates, unexplained += o.unexplained;
  from_map_depth += o.from_map_depth, from_point_depth += o.from_point_depth, from_coarse_depth += o.from_coarse_depth;
  coarse_extrapolated += o.coarse_extrapolated;
  no_depth += o.no_depth, from_new_points += o.from_new_points, budget_limited += o.budget_limited;
  from_floor += o.from_floor, floor_clamped += o.floor_clamped;
  return *this;
}

void IncrementalMapper::append_view(const std::string& name, std::shared_ptr<const CameraModel> camera,
                                    std::vector<float> rgb, std::vector<Eigen::Vector3f> depth_points,
                                    const MapperViewState& s, const ViewExposure& exposure) {
  View v;
  v.depth_points = std::move(depth_points);
  v.name = name;
  v.camera = std::move(camera);
  v.T_wc = s.T_frontend * s.T_correction;
  v.rgb = std::move(rgb);
  v.frame = static_cast<int>(s.frame_index);
  v.exposure = exposure.exposure;
  v.exposure_fit = exposure.fit;
  trainer_.add_view(std::move(v));
  state_.push_back(s);
  update_scene_depth();
}

void IncrementalMapper::update_frontend_pose(std::int64_t frame_index, const Pose& T_wc) {
  if (!T_wc.is_finite()) return;  // never let a NaN pose from upstream into the map
  // Views are appended in stream order: binary search on the frame index.
  const auto it = std::lower_bound(state_.begin(), state_.end(), frame_index,
                                   [](const MapperViewState& s, std::int64_t f) { return s.frame_index < f; });
  if (it == state_.end() || it->frame_index != frame_index) return;
  it->T_frontend = T_wc;
  trainer_.set_view_pose(static_cast<int>(it - state_.begin()), T_wc * it->T_correction);
}

float IncrementalMapper::mean_lr_length() const {
  return options_.mean_lr_per_range && scene_depth_ > 0 ? scene_depth_ : trainer_.extent();
}

float IncrementalMapper::mapping_mean_lr() const {
  return trainer_.options().lr.mean * mean_lr_length() * options_.mean_lr_factor;
}

int IncrementalMapper::pick_view() {
  const int n = static_cast<int>(state_.size());
  const int recent = std::min(n, options_.recent_views);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  if (n == recent || u(rng_) < options_.recent_share) {
    // The least-fitted of the newest views (the newest on ties): every new view is fitted.
    int best = n - 1;
    for (int i = n - 1; i >= n - recent; --i)
      if (state_[i].iterations < state_[best].iterations) best = i;
    return best;
  }
  // Replay of the older views, by loss and by how long since they were fitted.
  std::vector<double> w(static_cast<std::size_t>(n - recent));
  double sum = 0;
  for (int i = 0; i < n - recent; ++i) {
    const MapperViewState& s = state_[i];
    const double age = s.last_fitted < 0 ? options_.staleness_iterations : double(iterations_ - s.last_fitted);
    w[i] = std::max(1e-6, s.last_loss) * (1.0 + age / options_.staleness_iterations);
    sum += w[i];
  }
  double r = u(rng_) * sum;
  for (int i = 0; i < n - recent; ++i) {
    r -= w[i];
    if (r <= 0) return i;
  }
  return n - recent - 1;
}

void IncrementalMapper::fit(int vi, float mean_lr, bool accumulate) {
  FitPlan plan{mean_lr, accumulate};
  if (options_.mean_lr_per_range) plan.mean_lr_reference = mean_lr_length();
  const ExposureOptions& exposure = trainer_.options().exposure;  // mapping_trainer_options
  plan.fit_exposure = exposure.optimise;
  plan.exposure_min_alpha = exposure.min_alpha;
  plan.exposure_fit_step = exposure.fit_step;  // train.exposure.fit_step
  const StepResult r = trainer_.fit_view(vi, plan);
  MapperViewState& s = state_[vi];
  s.last_loss = r.loss;
  s.last_fitted = iterations_;
  ++s.iterations;
  ++iterations_;
  // View 0 fixes the gauge (the front end's world frame).
  if (options_.optimise_poses && vi != 0 && iterations_ > options_.pose_warmup_iterations) update_pose(vi, r.dL_dpose);
}

void IncrementalMapper::update_pose(int vi, const std::array<double, 6>& dL_dxi) {
  MapperViewState& s = state_[vi];
  PoseAdam adam;
  adam.m = s.adam_m, adam.v = s.adam_v, adam.t = s.adam_t;
  const std::array<double, 6> xi =
      adam.step(dL_dxi, options_.pose_lr_translation * trainer_.extent(), options_.pose_lr_rotation);
  s.adam_m = adam.m, s.adam_v = adam.v, s.adam_t = adam.t;
  s.T_correction = retract_pose(s.T_correction, xi);
  trainer_.set_view_pose(vi, s.T_frontend * s.T_correction);
}

void IncrementalMapper::raise_sh_degree_on_schedule() {
  GaussianModel& m = trainer_.mutable_model();
  if (iterations_ % options_.sh_increase_interval == 0 && m.active_sh_degree < m.max_sh_degree) ++m.active_sh_degree;
}

bool IncrementalMapper::floor_within_reach(const Eigen::Vector3d& y, const Eigen::Vector3d* extra_centre) const {
  if (options_.floor_reach <= 0 || !floor_w_) return true;
  return splat::floor_within_reach(*floor_w_, trainer_.view_centres(), options_.floor_reach, y, extra_centre);
}

std::size_t IncrementalMapper::move_gaussians_above_floor() {
  if (!options_.floor_bound || !floor_w_ || trainer_.views().empty()) return 0;
  const std::size_t moved = splat::move_gaussians_above_floor(&trainer_.mutable_model(), *floor_w_, trainer_.view_centres(),
                                                              options_.floor_tolerance, options_.floor_reach);
  floor_moved_ += moved;
  return moved;
}

void IncrementalMapper::housekeeping() {
  raise_sh_degree_on_schedule();
  if (iterations_ > options_.densify_start && iterations_ % options_.densify_interval == 0) {
    trainer_.densify_and_prune(iterations_ > 3LL * options_.densify_start);
    move_gaussians_above_floor();
  }
  const int wp = trainer_.options().weight_prune_interval;
  if (wp > 0 && iterations_ % std::max(wp, 10 * trainer_.options().weight_prune_views) == 0) trainer_.prune_by_blend_weight();
}

void IncrementalMapper::optimise(int iterations) {
  if (state_.empty() || trainer_.model().empty()) return;
  for (int k = 0; k < iterations && !trainer_.model().empty(); ++k) {
    fit(pick_view(), mapping_mean_lr(), true);
    housekeeping();
  }
}

void IncrementalMapper::refine(int iterations, int done_before, int total) {
  if (state_.empty() || trainer_.model().empty()) return;
  const float lr0 = mapping_mean_lr(), lr1 = trainer_.options().mean_lr_final * mean_lr_length();
  const double saved_share = options_.recent_share;
  options_.recent_share = 0.0;  // no newest views any more: replay by loss and staleness
  for (int k = 0; k < iterations && !trainer_.model().empty(); ++k) {
    const double t = total > 0 ? std::min(1.0, double(done_before + k) / total) : 1.0;
    const float lr = static_cast<float>(std::exp((1 - t) * std::log(lr0) + t * std::log(std::max(lr1, 1e-12f))));
    // Densification only in the first half: the rest settles what was added.
    const bool densify = t < 0.5;
    fit(pick_view(), lr, densify);
    if (densify) housekeeping();
    else raise_sh_degree_on_schedule();
  }
  options_.recent_share = saved_share;
}

Pose IncrementalMapper::refine_pose(const CameraModel& camera, const std::vector<float>& rgb, const Pose& T_init,
                                    const PoseRefineOptions& options, PoseRefineResult* result, Exposure* exposure) {
  PoseRefineOptions o = options;
  o.length_scale = trainer_.extent();
  if (!options_.optimise_exposure || !exposure)
    return splat::refine_pose(trainer_.rasterizer(), trainer_.model(), trainer_.options().render, camera, rgb, T_init,
                              o, result);
  const Exposure before = fit_exposure_at(camera, rgb, T_init);
  std::vector<float> unexposed(rgb.size());
  remove_exposure(before, rgb.data(), rgb.size() / 3, unexposed.data());
  const Pose refined = splat::refine_pose(trainer_.rasterizer(), trainer_.model(), trainer_.options().render, camera,
                                          unexposed, T_init, o, result);
  *exposure = fit_exposure_at(camera, rgb, refined);
  return refined;
}

Exposure IncrementalMapper::fit_exposure_at(const CameraModel& camera, const std::vector<float>& rgb, const Pose& T_wc) {
  return trainer_.fit_exposure_at(camera, rgb, T_wc, options_.confident_alpha).value_or(Exposure{});
}

void IncrementalMapper::restore(const MapCheckpoint& c) {
  trainer_.set_model(c.model);
  for (const CheckpointView& cv : c.views) {
    MapperViewState s;
    s.frame_index = cv.frame_index;
    s.timestamp = cv.timestamp;
    s.T_frontend = cv.T_wc_frontend;
    s.T_correction = cv.T_correction;
    s.keyframe = cv.keyframe;
    if (cv.state) {
      s.adam_m = cv.state->pose_adam_m, s.adam_v = cv.state->pose_adam_v, s.adam_t = cv.state->pose_adam_t;
      s.last_loss = cv.state->last_loss, s.last_fitted = cv.state->last_fitted, s.iterations = cv.state->iterations;
    }
    ViewExposure exposure;
    if (cv.exposure) {
      exposure.exposure = cv.exposure->exposure;
      if (cv.exposure->initialised) exposure.fit = cv.exposure->fit;
    }
    append_view(cv.name, std::make_shared<Equirectangular>(cv.width, cv.height), bgr8_to_rgb(cv.image_bgr),
                cv.depth_points, s, exposure);
  }
  iterations_ = c.mapper_iterations;
  if (c.training) {
    const TrainingState& t = *c.training;
    trainer_.restore_optimiser(t.adam_steps, t.adam_m, t.adam_v, t.densify, t.trainer_rng);
    std::istringstream in(t.mapper_rng);
    in >> rng_;
    if (in.fail()) throw std::invalid_argument("IncrementalMapper::restore: unreadable rng state");
  }
}

MapCheckpoint IncrementalMapper::checkpoint() const {
  MapCheckpoint c;
  c.model = trainer_.model();
  const auto& views = trainer_.views();
  for (std::size_t i = 0; i < state_.size(); ++i) {
    const MapperViewState& s = state_[i];
    CheckpointView cv;
    cv.name = views[i].name;
    cv.frame_index = s.frame_index;
    cv.timestamp = s.timestamp;
    cv.width = views[i].width();
    cv.height = views[i].height();
    cv.T_wc_frontend = s.T_frontend;
    cv.T_correction = s.T_correction;
    cv.keyframe = s.keyframe;
    cv.image_bgr = rgb_to_bgr8(views[i].rgb.data(), views[i].width(), views[i].height());
    cv.depth_points = views[i].depth_points;
    cv.state = CheckpointViewState{s.adam_m, s.adam_v, s.adam_t, s.last_loss, s.last_fitted, s.iterations};
    if (options_.optimise_exposure)
      cv.exposure = CheckpointExposure{views[i].exposure, views[i].exposure_fit.value_or(Exposure{}),
                                       views[i].exposure_fit.has_value()};
    c.views.push_back(std::move(cv));
  }
  c.mapper_iterations = iterations_;
  TrainingState t;
  const AdamOptimizer& adam = trainer_.optimizer();
  t.adam_steps = adam.steps();
  for (int p = 0; p < kNumParams; ++p) {
    t.adam_m[p] = adam.exp_avg(static_cast<Param>(p));
    t.adam_v[p] = adam.exp_avg_sq(static_cast<Param>(p));
  }
  t.densify = trainer_.stats();
  t.trainer_rng = trainer_.rng_state();
  std::ostringstream rng;
  rng << rng_;
  t.mapper_rng = rng.str();
  c.training = std::move(t);
  return c;
}

void IncrementalMapper::apply_scale(double s) {
  trainer_.apply_scale(s);
  update_scene_depth();
  if (floor_w_) floor_w_->w() *= s;
  for (MapperViewState& v : state_) {
    v.T_frontend.t *= s;
    v.T_correction.t *= s;
  }
}

}  // namespace odgs::splat
