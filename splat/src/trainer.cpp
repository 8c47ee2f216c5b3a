#include "odgs/splat/trainer.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <numeric>
#include <sstream>
#include <stdexcept>

#include "odgs/capture/conventions.h"
#include "odgs/capture/error.h"
#include "odgs/capture/resample.h"
#include "odgs/splat/depth_distortion.h"
#include "odgs/splat/erp_view.h"
#include "odgs/splat/floor_bound.h"
#include "odgs/splat/init.h"
#include "odgs/splat/metrics.h"
#include "odgs/splat/ply.h"

namespace odgs::splat {

namespace {

using Clock = std::chrono::steady_clock;

double seconds_since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

// Adam takes the rasterizer's thread count (its steps give the same bits for any).
AdamOptions adam_options(const TrainerOptions& o) {
  AdamOptions a = o.adam;
  a.threads = o.render.threads;
  return a;
}

}  // namespace

void TrainerOptions::check() const {
  try {
    render.check();
  } catch (const std::invalid_argument& e) {
    throw InputError(std::string("train.render: ") + e.what());
  }
  lr.check();
  adam.check();
  loss.check();
  range_samples.check();
  if (!(exposure.min_alpha > 0 && exposure.min_alpha <= 1)) throw InputError("train.exposure.min_alpha must be in (0, 1]");
  if (!(exposure.fit_step > 0 && exposure.fit_step <= 1)) throw InputError("train.exposure.fit_step must be in (0, 1]");
  if (exposure.start_iteration < 0) throw InputError("train.exposure.start_iteration must be >= 0");
  densify.check();
  if (!(mean_lr_final >= 0) || !std::isfinite(mean_lr_final)) throw InputError("train.lr.mean_final must be >= 0");
  if (mean_lr_max_steps < 1) throw InputError("train.lr.mean_max_steps must be >= 1");
  if (sh_degree < 0 || sh_degree > kMaxShDegree) throw InputError("train.sh_degree must be in 0..3");
  if (sh_increase_interval < 1) throw InputError("train.sh_increase_interval must be >= 1");
  if (!(extent_floor > 0)) throw InputError("train.extent_floor must be > 0");
  if (reference_iterations < 1) throw InputError("train.reference_iterations must be >= 1");
  if (!(pinhole_via_erp >= 0 && pinhole_via_erp <= kMaxViaErpScale))
    throw InputError("train.render.pinhole_via_erp must be in [0, 8] (0 = off)");
  if (min_densify_interval < 1) throw InputError("train.densify.min_interval must be >= 1");
  if (min_opacity_reset_interval < 1) throw InputError("train.densify.min_opacity_reset_interval must be >= 1");
  if (weight_prune_interval < 0 || weight_prune_views < 1 || min_blend_weight < 0)
    throw InputError("train.densify.weight_prune_interval >= 0, weight_prune_views >= 1 and min_blend_weight >= 0 required");
  if (!(floor_tolerance >= 0 && floor_tolerance < 1)) throw InputError("train.floor.tolerance must be in [0, 1)");
  if (!(floor_reach >= 0) || !std::isfinite(floor_reach)) throw InputError("train.floor.reach must be finite and >= 0");
}

Trainer::Trainer(const TrainerOptions& options, std::unique_ptr<Rasterizer> rasterizer)
    : options_(options),
      raster_(std::move(rasterizer)),
      adam_(adam_options(options)),
      rng_(options.seed),
      growth_stop_(options.densify.growth_stop_gain, std::max(2, options.densify.growth_stop_rounds)) {
  options_.check();
  if (!raster_) throw std::invalid_argument("Trainer: null rasterizer");
  schedule_length_ = options_.reference_iterations;
  model_.max_sh_degree = options_.sh_degree;
}

const std::vector<float>* Trainer::weights_for(const View& view) {
  if (options_.loss.uniform()) return nullptr;
  const std::string key = std::to_string(static_cast<int>(view.camera->type())) + ":" + view.camera->describe() + ":" +
                          std::to_string(view.face);
  auto it = weight_cache_.find(key);
  if (it == weight_cache_.end())
    it = weight_cache_.emplace(key, loss_pixel_weights(*view.camera, view.R_frame_cam, options_.loss)).first;
  return &it->second;
}

void Trainer::add_view(View view) {
  if (!view.camera) throw std::invalid_argument("Trainer::add_view: view without camera");
  if (view.rgb.size() != static_cast<std::size_t>(view.width()) * view.height() * 3)
    throw std::invalid_argument("Trainer::add_view: image size differs from the camera of view " + view.name);
  view_weights_.push_back(weights_for(view));
  up_sum_ -= view.T_wc.rotation().col(1);
  views_.push_back(std::move(view));
  // The map's renders match their filter to these pixels (the first view's, as evaluation does).
  model_.fitted_pixels_per_radian = pixels_per_radian(*views_.front().camera);
}

void Trainer::set_extent(float extent) { extent_override_ = extent; }

float Trainer::extent() const {
  if (extent_override_ > 0) return extent_override_;
  return std::max(camera_extent(views_), options_.extent_floor);
}

void Trainer::set_model(GaussianModel model) {
  if (!model.consistent()) throw std::invalid_argument("Trainer::set_model: inconsistent model");
  model_ = std::move(model);
  if (!views_.empty()) model_.fitted_pixels_per_radian = pixels_per_radian(*views_.front().camera);
  model_.max_sh_degree = options_.sh_degree;
  model_.active_sh_degree = std::min(model_.active_sh_degree, model_.max_sh_degree);
  adam_.reset(model_.size());
  stats_.reset(model_.size());
}

void Trainer::restore_optimiser(long long adam_steps, const std::array<std::vector<float>, kNumParams>& adam_m,
                                const std::array<std::vector<float>, kNumParams>& adam_v, const DensifyStats& stats,
                                const std::string& rng_state) {
  AdamOptimizer adam(adam_options(options_));
  adam.reset(model_.size());
  for (int p = 0; p < kNumParams; ++p) {
    adam.exp_avg(static_cast<Param>(p)) = adam_m[p];
    adam.exp_avg_sq(static_cast<Param>(p)) = adam_v[p];
  }
  adam.set_steps(adam_steps);
  if (!adam.consistent_with(model_) || stats.size() != model_.size() || stats.grad_accum.size() != model_.size() ||
      stats.max_radius.size() != model_.size() || stats.threshold.size() != model_.size() ||
      stats.error_accum.size() != model_.size())
    throw std::invalid_argument("Trainer::restore_optimiser: state sizes do not match the model");
  std::mt19937_64 rng;
  std::istringstream in(rng_state);
  in >> rng;
  if (in.fail()) throw std::invalid_argument("Trainer::restore_optimiser: unreadable rng state");
  adam_ = std::move(adam);
  stats_ = stats;
  rng_ = rng;
}

std::string Trainer::rng_state() const {
  std::ostringstream out;
  out << rng_;
  return out.str();
}

void Trainer::add_gaussians(const GaussianModel& more) {
  if (!more.consistent()) throw std::invalid_argument("Trainer::add_gaussians: inconsistent model");
  for (std::size_t i = 0; i < more.size(); ++i) model_.append_from(more, i);
  adam_.append_zero(more.size());
  stats_.append_zero(more.size());
}

void Trainer::set_schedule_length(long long iterations) { schedule_length_ = std::max<long long>(1, iterations); }

long long Trainer::scaled(long long reference_value) const {
  const double f = static_cast<double>(schedule_length_) / static_cast<double>(options_.reference_iterations);
  return std::max<long long>(1, std::llround(reference_value * f));
}

int Trainer::next_view() {
  if (order_.empty()) {
    order_.resize(views_.size());
    std::iota(order_.begin(), order_.end(), 0);
    std::shuffle(order_.begin(), order_.end(), rng_);
  }
  const int v = order_.back();
  order_.pop_back();
  return v;
}

StepResult Trainer::step() {
  if (views_.empty()) throw std::logic_error("Trainer::step: no training views");
  if (model_.empty()) throw std::logic_error("Trainer::step: the model has no Gaussians");
  ++iteration_;  // the schedules below are evaluated at the iteration about to run
  const DensifyOptions& d = options_.densify;
  const float ext = extent();
  // Schedules.
  LearningRates lr = options_.lr;
  lr.mean = exponential_lr(iteration_, options_.lr.mean * ext, options_.mean_lr_final * ext,
                           scaled(options_.mean_lr_max_steps), options_.mean_lr_delay_mult,
                           options_.mean_lr_delay_steps);
  if (sh_event_.due(iteration_, scaled(options_.sh_increase_interval)) && model_.active_sh_degree < model_.max_sh_degree)
    ++model_.active_sh_degree;

  const int vi = next_view();
  const long long stop = scaled(d.stop_iteration);
  --iteration_;  // fit_view counts the iteration
  FitPlan plan{lr.mean, iteration_ + 1 < stop};
  if (options_.mean_lr_per_range) plan.mean_lr_reference = ext;
  plan.fit_exposure = options_.exposure.optimise && iteration_ + 1 >= scaled(options_.exposure.start_iteration);
  plan.exposure_min_alpha = options_.exposure.min_alpha;
  plan.exposure_fit_step = options_.exposure.fit_step;
  StepResult r = fit_view(vi, plan);
  round_loss_sum_ += r.loss - r.depth_loss - r.opacity_loss - r.distortion_loss;  // photometric
  ++round_loss_n_;

  auto t0 = Clock::now();
  // The events are evaluated at every iteration (PeriodicEvent tracks the multiples), used
  // only inside their windows.
  const bool densify_tick =
      densify_event_.due(iteration_, std::max<long long>(options_.min_densify_interval, scaled(d.interval)));
  const bool reset_tick =
      d.opacity_reset_interval > 0 &&
      reset_event_.due(iteration_,
                       std::max<long long>(options_.min_opacity_reset_interval, scaled(d.opacity_reset_interval)));
  if (iteration_ < stop) {
    if (iteration_ > scaled(d.start_iteration) && densify_tick) {
      if (round_loss_n_ > 0) growth_stop_.observe(iteration_, round_loss_sum_ / round_loss_n_, model_.size());
      round_loss_sum_ = 0.0, round_loss_n_ = 0;
      r.densify = densify_and_prune(iteration_ > scaled(d.big_prune_after));
      r.densified = true;
      r.floor_moved = move_gaussians_above_floor();
    }
    if (reset_tick) {
      reset_opacity(&model_, &adam_, d.reset_opacity);
      growth_stop_.restart();
    }
  }
  if (d.size_bound > 0 && densify_tick) {
    r.size_pruned = prune_larger_than(&model_, &adam_, &stats_, d.size_bound * ext);
    size_bound_removed_ += r.size_pruned;
  }
  // A sweep renders weight_prune_views views: keep it under ~10% of the training work.
  if (options_.weight_prune_interval > 0 &&
      weight_prune_event_.due(iteration_, std::max<long long>(10LL * options_.weight_prune_views,
                                                              scaled(options_.weight_prune_interval))))
    r.weight_pruned = prune_by_blend_weight();
  if (options_.range_samples.map_check_iteration > 0 && iteration_ == scaled(options_.range_samples.map_check_iteration))
    check_range_samples_against_map();
  timings_.densify += seconds_since(t0);
  r.view = vi;
  r.num_gaussians = model_.size();
  return r;
}

void Trainer::range_lr_scale(const Eigen::Vector3d& centre, float reference, std::vector<float>* scale) const {
  const std::size_t n = model_.size();
  scale->resize(n);
  const float cx = static_cast<float>(centre.x()), cy = static_cast<float>(centre.y()), cz = static_cast<float>(centre.z());
  const float inv = 1.0f / reference;
  for (std::size_t i = 0; i < n; ++i) {
    const float* m = &model_.mean[3 * i];
    const float dx = m[0] - cx, dy = m[1] - cy, dz = m[2] - cz;
    (*scale)[i] = std::max(1.0f, std::sqrt(dx * dx + dy * dy + dz * dz) * inv);
  }
}

// The range terms of a step (depth distortion, sparse range samples) on this step's render:
// their losses into *r, their image gradients into the trainer's buffers, named in *ig.
void Trainer::add_range_terms(const View& view, bool depth_term, bool distortion_term, bool layer_depth, StepResult* r,
                              ImageGradients* ig) {
  const std::size_t np = static_cast<std::size_t>(view.width()) * view.height();
  dL_ddepth_.assign(np, 0.0f);
  dL_dalpha_.assign(np, 0.0f);
  if (distortion_term || layer_depth) dL_ddepth_sq_.assign(np, 0.0f);
  if (distortion_term) {
    const DepthDistortionValue dd =
        depth_distortion_loss(render_.alpha.data(), render_.depth.data(), render_.depth_sq.data(), np,
                              options_.loss.distortion_weight, dL_dalpha_.data(), dL_ddepth_.data(), dL_ddepth_sq_.data());
    r->loss += dd.loss;
    r->distortion_loss = dd.loss;
    r->distortion_rel_var = dd.mean_rel_var;
    ig->dL_ddepth = dL_ddepth_.data();
    ig->dL_dalpha = dL_dalpha_.data();
    ig->dL_ddepth_sq = dL_ddepth_sq_.data();
  }
  if (depth_term) {
    const std::vector<DepthSample> samples = depth_samples(*view.camera, view.depth_points, options_.render.near);
    const DepthLossValue dv =
        layer_depth ? sparse_layer_depth_loss(samples, render_.depth.data(), render_.depth_sq.data(), render_.alpha.data(),
                                              np, options_.loss, dL_ddepth_.data(), dL_ddepth_sq_.data(),
                                              dL_dalpha_.data())
                    : sparse_depth_loss(samples, render_.depth.data(), render_.alpha.data(), np, options_.loss,
                                        dL_ddepth_.data(), dL_dalpha_.data());
    r->loss += dv.loss;
    r->depth_loss = dv.loss;
    r->depth_rel_error = dv.mean_rel_error;
    r->depth_samples = dv.used;
    r->depth_hidden = dv.hidden;
    depth_samples_used_ += dv.used;
    depth_samples_hidden_ += dv.hidden;
    if (dv.used > 0) {
      ig->dL_ddepth = dL_ddepth_.data();
      ig->dL_dalpha = dL_dalpha_.data();
      if (layer_depth) ig->dL_ddepth_sq = dL_ddepth_sq_.data();
    }
  }
}

StepResult Trainer::fit_view(int vi, const FitPlan& plan) {
  if (vi < 0 || static_cast<std::size_t>(vi) >= views_.size()) throw std::out_of_range("Trainer::fit_view: bad view index");
  if (model_.empty()) throw std::logic_error("Trainer::fit_view: the model has no Gaussians");
  ++iteration_;
  StepResult r;
  r.iteration = iteration_;
  LearningRates lr = options_.lr;
  lr.mean = plan.mean_lr;
  const View& view = views_[vi];
  const int W = view.width(), H = view.height();
  auto t0 = Clock::now();
  const bool depth_term = options_.loss.depth_weight > 0.0f && !view.depth_points.empty();
  const bool distortion_term = options_.loss.distortion_weight > 0.0f;
  const bool layer_depth = depth_term && options_.loss.depth_per_layer;
  RenderOptions ro = options_.render;
  ro.render_depth = depth_term || distortion_term;
  ro.render_depth_sq = distortion_term || layer_depth;
  raster_->forward(model_, *view.camera, view.T_wc, ro, &render_);
  timings_.render += seconds_since(t0);

  t0 = Clock::now();
  if (plan.fit_exposure) refit_view_exposure(vi, plan.exposure_min_alpha, plan.exposure_fit_step, &r);
  const float* predicted = nullptr;
  const LossValue lv = photometric_terms(vi, &r, &predicted);
  ImageGradients ig;
  ig.dL_drgb = dL_drgb_.data();
  if (depth_term || distortion_term) add_range_terms(view, depth_term, distortion_term, layer_depth, &r, &ig);
  timings_.loss += seconds_since(t0);

  t0 = Clock::now();
  const bool photometric_stats =
      plan.accumulate_stats && !options_.loss.depth_densifies && !distortion_term && ig.dL_ddepth != nullptr;
  if (photometric_stats) {
    ImageGradients photometric;
    photometric.dL_drgb = ig.dL_drgb;
    raster_->backward(model_, photometric, &grads_photometric_);
  }
  raster_->backward(model_, ig, &grads_);
  r.dL_dpose = grads_.pose;
  r.opacity_loss = opacity_sparsity_loss(model_.opacity, render_.visible, static_cast<std::size_t>(W) * H,
                                         options_.loss, &grads_.opacity);
  r.loss += r.opacity_loss;
  timings_.backward += seconds_since(t0);

  t0 = Clock::now();
  if (plan.accumulate_stats)
    accumulate_densify_stats(view, predicted, photometric_stats ? grads_photometric_ : grads_, static_cast<float>(lv.l1));
  const bool per_range = plan.mean_lr_reference > 0.0f;
  if (per_range) range_lr_scale(view.T_wc.t, plan.mean_lr_reference, &mean_lr_scale_);
  adam_.step(&model_, grads_, lr, per_range ? &mean_lr_scale_ : nullptr);
  timings_.optimizer += seconds_since(t0);
  if (r.exposure_fitted) update_exposure_gauge();
  r.view = vi;
  r.num_gaussians = model_.size();
  return r;
}

// The photometric loss of this step's render through the view's exposure: loss and PSNR into
// *r, dL/d(render rgb) into dL_drgb_, *predicted = the image compared (exposed render).
LossValue Trainer::photometric_terms(int vi, StepResult* r, const float** predicted) {
  const View& view = views_[vi];
  const int W = view.width(), H = view.height();
  const std::size_t pixels = static_cast<std::size_t>(W) * H;
  const bool exposed = !view.exposure.identity();
  if (exposed) {
    exposed_rgb_.resize(pixels * 3);
    apply_exposure(view.exposure, render_.rgb.data(), pixels, exposed_rgb_.data());
  }
  *predicted = exposed ? exposed_rgb_.data() : render_.rgb.data();
  dL_drgb_.resize(pixels * 3);
  const std::vector<float>* w = view_weights_[vi];
  const LossValue lv = photometric_loss(*predicted, view.rgb.data(), W, H, w ? w->data() : nullptr, options_.loss,
                                        dL_drgb_.data());
  r->loss = lv.loss;
  r->psnr = psnr(*predicted, view.rgb.data(), W, H);
  if (exposed) exposure_backward(view.exposure, pixels, dL_drgb_.data());
  return lv;
}

// Densification statistics of this step, with the screen-size rule's error gate
// (DensifyOptions::screen_error_ratio) over the compared image.
void Trainer::accumulate_densify_stats(const View& view, const float* predicted, const GaussianGradients& grads, float l1) {
  const std::vector<std::uint8_t>* radius_counts = nullptr;
  if (options_.densify.screen_error_ratio > 0.0f && options_.densify.max_screen_radius > 0.0f) {
    error_table_.build(predicted, view.rgb.data(), view.width(), view.height());
    radius_counts_ = screen_radius_counts(render_, error_table_, model_, *view.camera, view.T_wc,
                                          options_.densify.screen_error_ratio, screen_radius_for_budget());
    radius_counts = &radius_counts_;
    for (std::size_t i = 0; i < radius_counts_.size(); ++i) screen_gate_refused_ += render_.visible[i] && !radius_counts_[i];
  }
  stats_.accumulate(render_, grads, view.is_erp(), l1, options_.densify, radius_counts);
}

void Trainer::remove_view(int vi) {
  if (vi < 0 || static_cast<std::size_t>(vi) >= views_.size()) throw std::out_of_range("Trainer::remove_view: bad view index");
  up_sum_ += views_[vi].T_wc.rotation().col(1);
  const bool fitted = views_[vi].exposure_fit.has_value();
  views_.erase(views_.begin() + vi);
  view_weights_.erase(view_weights_.begin() + vi);
  order_.clear();  // indices moved: the next step reshuffles
  if (fitted) update_exposure_gauge();
}

void Trainer::set_view_pose(int vi, const Pose& T_wc) {
  if (vi < 0 || static_cast<std::size_t>(vi) >= views_.size()) throw std::out_of_range("Trainer::set_view_pose: bad view index");
  if (!T_wc.is_finite()) throw std::invalid_argument("Trainer::set_view_pose: non-finite pose for view " + views_[vi].name);
  up_sum_ += views_[vi].T_wc.rotation().col(1) - T_wc.rotation().col(1);
  views_[vi].T_wc = T_wc;
}

void Trainer::set_view_depth_points(int vi, std::vector<Eigen::Vector3f> points_c) {
  if (vi < 0 || static_cast<std::size_t>(vi) >= views_.size())
    throw std::out_of_range("Trainer::set_view_depth_points: bad view index");
  views_[vi].depth_points = std::move(points_c);
}

std::size_t Trainer::attach_range_samples(const std::vector<Eigen::Vector3f>& cloud_world, int knn) {
  const std::vector<float> spacing = neighbour_spacing(cloud_world, knn);
  const std::vector<Eigen::Vector3f> normal = neighbour_normals(cloud_world, 8);
  std::size_t n = 0;
  for (View& v : views_) {
    v.depth_points = visible_range_samples(cloud_world, spacing, normal, *v.camera, v.T_wc, options_.range_samples);
    n += v.depth_points.size();
  }
  return n;
}

std::size_t Trainer::check_range_samples_against_map() {
  RenderOptions ro = options_.render;
  ro.render_median_depth = true;
  std::size_t dropped = 0;
  RenderOutput out;
  for (View& v : views_) {
    if (v.depth_points.empty()) continue;
    raster_->forward(model_, *v.camera, v.T_wc, ro, &out);
    const std::size_t before = v.depth_points.size();
    v.depth_points = filter_by_rendered_range(v.depth_points, *v.camera, out.median_depth.data(), options_.range_samples);
    dropped += before - v.depth_points.size();
  }
  range_samples_dropped_ += dropped;
  return dropped;
}

std::vector<Eigen::Vector3d> Trainer::view_centres() const {
  std::vector<Eigen::Vector3d> centres;
  centres.reserve(views_.size());
  for (const View& v : views_) centres.push_back(v.T_wc.t);
  return centres;
}

void Trainer::set_floor_plane(const std::optional<Eigen::Vector4d>& floor) {
  if (floor && !valid_floor_plane(*floor))
    throw std::invalid_argument("Trainer::set_floor_plane: the plane needs a finite unit normal");
  floor_ = floor;
}

std::size_t Trainer::move_gaussians_above_floor() {
  if (!floor_ || views_.empty()) return 0;
  const std::size_t moved = splat::move_gaussians_above_floor(&model_, *floor_, view_centres(), options_.floor_tolerance,
                                                              options_.floor_reach);
  floor_moved_ += moved;
  return moved;
}

void Trainer::apply_scale(double s) {
  if (!(s > 0) || !std::isfinite(s)) throw std::invalid_argument("Trainer::apply_scale: scale must be finite and > 0");
  if (floor_) floor_->w() *= s;  // n . (s x) + s d = 0
  const float fs = static_cast<float>(s), log_s = static_cast<float>(std::log(s));
  for (float& m : model_.mean) m *= fs;
  for (float& l : model_.log_scale) l += log_s;
  for (View& v : views_) {
    v.T_wc.t *= s;
    for (Eigen::Vector3f& p : v.depth_points) p *= fs;
  }
  if (extent_override_ > 0) extent_override_ *= fs;
}

std::size_t Trainer::remove_nonfinite() {
  const std::size_t n = model_.size();
  std::vector<std::uint8_t> keep(n, 1);
  std::size_t bad = 0;
  for (int p = 0; p < kNumParams; ++p) {
    const auto& buf = model_.buffer(static_cast<Param>(p));
    const std::size_t w = kParamWidth[p];
    for (std::size_t j = 0; j < buf.size(); ++j)
      if (!std::isfinite(buf[j]) && keep[j / w]) keep[j / w] = 0, ++bad;
  }
  if (bad == 0) return 0;
  model_.keep_only(keep);
  adam_.keep_only(keep);
  stats_.keep_only(keep);
  nonfinite_removed_ += bad;
  return bad;
}

std::size_t Trainer::budget_now() const {
  const DensifyOptions& d = options_.densify;
  if (growth_stop_.stopped()) {
    const std::size_t at_stop = std::max<std::size_t>(1, growth_stop_.count_at_stop());
    return d.max_gaussians == 0 ? at_stop : std::min(d.max_gaussians, at_stop);
  }
  if (d.max_gaussians == 0 || d.growth_fraction <= 0.0f) return d.max_gaussians;
  const std::size_t base = growth_base_ ? std::min(*growth_base_, d.max_gaussians) : std::min(model_.size(), d.max_gaussians);
  const long long start = scaled(d.start_iteration), stop = scaled(d.stop_iteration);
  const double ramp = std::max(1.0, static_cast<double>(d.growth_fraction) * static_cast<double>(stop - start));
  const double progress = std::clamp(static_cast<double>(iteration_ - start) / ramp, 0.0, 1.0);
  return base + static_cast<std::size_t>(std::floor(progress * static_cast<double>(d.max_gaussians - base)));
}

float Trainer::screen_radius_for_budget() const {
  const DensifyOptions& d = options_.densify;
  if (d.max_gaussians == 0 || !d.screen_radius_from_budget) return d.max_screen_radius;
  double pixels = 0.0;
  for (const View& v : views_) pixels = std::max(pixels, static_cast<double>(v.width()) * v.height());
  const double f = std::max(1.0, std::sqrt(pixels / static_cast<double>(d.max_gaussians)));
  return static_cast<float>(d.max_screen_radius * f);
}

DensifyResult Trainer::densify_and_prune(bool prune_big) {
  remove_nonfinite();
  if (!growth_base_) growth_base_ = model_.size();  // where the growth schedule starts
  DensifyOptions d = options_.densify;
  d.max_gaussians = budget_now();
  // A cap that only the automatic stop set is the scene's own count, not a budget that forces
  // larger Gaussians: the screen-size rule stays as without a cap.
  if (options_.densify.max_gaussians == 0) d.screen_rule_with_budget = true;
  d.max_screen_radius = screen_radius_for_budget();
  const DensifyResult r = splat::densify_and_prune(&model_, &adam_, &stats_, d, extent(), prune_big, &rng_);
  densify_totals_ += r;
  return r;
}

std::size_t Trainer::prune_by_blend_weight() {
  if (views_.empty() || model_.empty()) return 0;
  const std::size_t n = model_.size();
  std::vector<double> weight(n, 0.0);
  std::vector<std::uint8_t> seen(n, 0);  // visible in at least one swept view
  std::vector<int> pick(views_.size());
  std::iota(pick.begin(), pick.end(), 0);
  std::shuffle(pick.begin(), pick.end(), rng_);
  pick.resize(std::min<std::size_t>(pick.size(), options_.weight_prune_views));
  RenderOptions ro = options_.render;
  ro.render_depth = false;
  RenderOutput out;
  GaussianGradients g;
  std::vector<float> ones;
  for (const int vi : pick) {
    const View& v = views_[vi];
    raster_->forward(model_, *v.camera, v.T_wc, ro, &out);
    ones.assign(static_cast<std::size_t>(v.width()) * v.height() * 3, 1.0f);
    ImageGradients ig;
    ig.dL_drgb = ones.data();
    raster_->backward(model_, ig, &g);
    // d(sum of pixels)/d(f_dc) = C0 * sum_p w_i(p) for every channel whose colour is not
    // clamped at 0, so the max over channels is the Gaussian's total blending weight.
    for (std::size_t i = 0; i < n; ++i) {
      const float* s = &g.sh[i * kShFloats];
      weight[i] += std::max(s[0], std::max(s[1], s[2])) / kShC0;
      if (out.visible[i] && out.radius_px[i] > 0.0f) seen[i] = 1;
    }
  }
  const double scale = static_cast<double>(views_.size()) / static_cast<double>(pick.size());
  std::vector<std::uint8_t> keep(n, 1);
  std::size_t pruned = 0;
  for (std::size_t i = 0; i < n; ++i) {
    // A Gaussian whose colour is clamped to black in every channel has no DC gradient;
    // keep it rather than guess.
    const float* sh = &model_.sh[i * kShFloats];
    const bool black = std::max(sh_dc_to_rgb(sh[0]), std::max(sh_dc_to_rgb(sh[1]), sh_dc_to_rgb(sh[2]))) <= 0.0f;
    // Only Gaussians some swept view saw are judged: a sample of views that misses a
    // region (say every "up" cube face) is no evidence against the Gaussians there.
    if (seen[i] && !black && weight[i] * scale < options_.min_blend_weight) {
      keep[i] = 0;
      ++pruned;
    }
  }
  if (pruned > 0 && pruned < n) remove_gaussians(&model_, &adam_, &stats_, keep);
  return pruned < n ? pruned : 0;
}

EvalDilation parse_eval_dilation(const std::string& name) {
  if (name == "plain") return EvalDilation::kPlain;
  if (name == "centre") return EvalDilation::kCentre;
  if (name == "per_gaussian") return EvalDilation::kPerGaussian;
  throw InputError("train.render.eval_dilation '" + name + "' is not one of: plain, centre, per_gaussian");
}

std::vector<float> Trainer::render_rgb(const CameraModel& camera, const Pose& T_wc) {
  RenderOptions ro = options_.render;
  ro.render_depth = false;
  const EvalDilation mode = options_.eval_dilation;
  if (mode != EvalDilation::kPlain && !views_.empty()) {
    const CameraModel& trained = *views_.front().camera;
    if (mode == EvalDilation::kPerGaussian && trained.type() == CameraType::kEquirectangular &&
        camera.type() != CameraType::kEquirectangular) {
      ro.ref_erp_width = trained.width();
      ro.ref_dilation = options_.render.dilation;
      // The ERP frames' mean up (-y of the camera); z when they cancel out.
      const Eigen::Vector3d up = up_sum_.norm() < 1e-9 ? Eigen::Vector3d::UnitZ() : up_sum_.normalized();
      ro.ref_up_world = {up.x(), up.y(), up.z()};
    } else {
      ro.dilation = matched_dilation(trained, camera, options_.render.dilation);
    }
  }
  if (options_.pinhole_via_erp > 0.0f && camera.type() == CameraType::kPinhole && !views_.empty() &&
      views_.front().camera->type() == CameraType::kEquirectangular)
    return render_pinhole_via_erp(static_cast<const Pinhole&>(camera), T_wc, ro);
  RenderOutput out;
  raster_->forward(model_, camera, T_wc, ro, &out);
  return std::move(out.rgb);
}

std::vector<float> Trainer::render_pinhole_via_erp(const Pinhole& camera, const Pose& T_wc, const RenderOptions& options) {
  RenderOptions ro = options;
  ro.ref_erp_width = 0;
  ro.dilation = options_.render.dilation;  // matched to the ERP against the model's fitted pixels (add_view)
  RenderOutput out;
  splat::render_pinhole_via_erp(*raster_, model_, camera, T_wc, options_.pinhole_via_erp, ro, &out);
  return std::move(out.rgb);
}

std::vector<float> Trainer::render_view(const View& view, CameraMode mode, int face_size) {
  if (!(mode == CameraMode::kCubemap && view.is_erp())) return render_rgb(*view.camera, view.T_wc);
  const Pinhole face_cam = cube_face_camera(face_size);
  std::array<cv::Mat, kNumCubeFaces> faces;
  for (int f = 0; f < kNumCubeFaces; ++f) {
    const Pose T = view.T_wc * Pose(Eigen::Quaterniond(cube_face_rotation(static_cast<CubeFace>(f))), Eigen::Vector3d::Zero());
    const std::vector<float> rgb = render_rgb(face_cam, T);
    faces[f] = rgb_to_mat32(rgb.data(), face_size, face_size);
  }
  const cv::Mat erp = cubemap_to_erp(faces, view.width());
  const float* p = erp.ptr<float>(0);
  return std::vector<float>(p, p + static_cast<std::size_t>(erp.rows) * erp.cols * 3);
}

EvalResult Trainer::evaluate(const std::vector<View>& views, CameraMode mode, int face_size, const EvalSink& sink) {
  EvalResult r;
  if (views.empty()) return r;
  double sp = 0, ss = 0, sw = 0, sl = 0;
  int nw = 0;
  LossOptions plain;  // uniform pixels: comparable across cameras and with other trainers
  plain.ssim_lambda = options_.loss.ssim_lambda;
  const ResidentModelScope resident(*raster_, model_);  // the model does not change while it is evaluated
  for (const View& v : views) {
    std::vector<float> rgb = render_view(v, mode, face_size);
    if (!v.exposure.identity()) apply_exposure(v.exposure, rgb.data(), rgb.size() / 3, rgb.data());
    ViewMetrics m;
    m.name = v.name;
    m.psnr = psnr(rgb.data(), v.rgb.data(), v.width(), v.height());
    m.ssim = ssim_metric(rgb.data(), v.rgb.data(), v.width(), v.height());
    if (v.is_erp()) {
      m.ws_psnr = ws_psnr(rgb.data(), v.rgb.data(), v.width(), v.height());
      sw += m.ws_psnr;
      ++nw;
    }
    m.loss = photometric_loss(rgb.data(), v.rgb.data(), v.width(), v.height(), nullptr, plain, nullptr).loss;
    sp += m.psnr;
    ss += m.ssim;
    sl += m.loss;
    r.views.push_back(m);
    if (sink) sink(v, rgb);
  }
  r.psnr = sp / views.size();
  r.ssim = ss / views.size();
  r.loss = sl / views.size();
  if (nw > 0) r.ws_psnr = sw / nw;
  return r;
}

void Trainer::save(const std::string& path) {
  remove_nonfinite();
  save_gaussian_ply(path, model_);
}

}  // namespace odgs::splat
