#include "odgs/splat/densify.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <numeric>
#include <stdexcept>

#include "odgs/capture/error.h"

namespace odgs::splat {

namespace {

template <class T>
void keep_rows(std::vector<T>* v, const std::vector<std::uint8_t>& keep) {
  std::size_t out = 0;
  for (std::size_t i = 0; i < keep.size(); ++i)
    if (keep[i]) (*v)[out++] = (*v)[i];
  v->resize(out);
}

// Score per pixel of radius of a candidate added for its screen size: far above any gradient
// ratio g / tau, and larger radii first.
constexpr float kScreenLargeScore = 1e9f;

float max_scale_of(const GaussianModel& m, std::size_t i) {
  const float* s = &m.log_scale[i * 3];
  return std::exp(std::max(s[0], std::max(s[1], s[2])));
}

}  // namespace

void DensifyOptions::check() const {
  // Named as in the YAML (train.densify.*, config/default.yaml), which is where users set them.
  auto fail = [](const std::string& f, const std::string& why) { throw InputError("train.densify." + f + " " + why); };
  if (interval < 1) fail("interval", "must be >= 1");
  if (start_iteration < 0 || stop_iteration < start_iteration) fail("stop_iteration", "must be >= start_iteration >= 0");
  if (opacity_reset_interval < 0) fail("opacity_reset_interval", "must be >= 0");
  if (!(reset_opacity > 0 && reset_opacity < 1)) fail("reset_opacity", "must be in (0, 1)");
  if (!(grad_threshold_min > 0) || grad_threshold_max < grad_threshold_min)
    fail("grad_threshold_max", "must be >= grad_threshold_min > 0");
  if (!(grad_threshold_pinhole > 0)) fail("grad_threshold_pinhole", "must be > 0");
  if (!(percent_dense > 0)) fail("percent_dense", "must be > 0");
  if (split_count < 2) fail("split_count", "must be >= 2");
  if (!(min_opacity >= 0 && min_opacity < 1)) fail("prune_min_opacity", "must be in [0, 1)");
  if (max_screen_radius < 0) fail("prune_max_screen_radius", "must be >= 0");
  if (max_world_size < 0) fail("prune_max_world_size", "must be >= 0");
  if (!(size_bound >= 0) || !std::isfinite(size_bound)) fail("size_bound", "must be finite and >= 0");
  if (explained_l1 < 0) fail("explained_l1", "must be >= 0");
  if (!(growth_fraction >= 0 && growth_fraction <= 1)) fail("growth_fraction", "must be in [0, 1]");
  if (!(growth_stop_gain >= 0) || !std::isfinite(growth_stop_gain)) fail("growth_stop_gain", "must be finite and >= 0");
  if (growth_stop_rounds < 2) fail("growth_stop_rounds", "must be >= 2");
  if (!(screen_error_ratio >= 0) || !std::isfinite(screen_error_ratio))
    fail("screen_error_ratio", "must be finite and >= 0");
}

DensifyResult& DensifyResult::operator+=(const DensifyResult& o) {
  cloned += o.cloned, split += o.split, pruned += o.pruned, skipped_explained += o.skipped_explained;
  skipped_budget += o.skipped_budget, exchanged += o.exchanged, screen_large += o.screen_large;
  return *this;
}

float latitude_threshold(float latitude, const DensifyOptions& o) {
  return o.grad_threshold_min + (1.0f - std::cos(latitude)) * (o.grad_threshold_max - o.grad_threshold_min);
}

void DensifyStats::reset(std::size_t n) {
  grad_accum.assign(n, 0.0f);
  denom.assign(n, 0.0f);
  max_radius.assign(n, 0.0f);
  threshold.assign(n, 0.0f);
  error_accum.assign(n, 0.0f);
}

void DensifyStats::append_zero(std::size_t count) {
  const std::size_t n = size() + count;
  grad_accum.resize(n, 0.0f);
  denom.resize(n, 0.0f);
  max_radius.resize(n, 0.0f);
  threshold.resize(n, 0.0f);
  error_accum.resize(n, 0.0f);
}

void DensifyStats::keep_only(const std::vector<std::uint8_t>& keep) {
  if (keep.size() != size()) throw std::invalid_argument("DensifyStats::keep_only: mask size differs");
  keep_rows(&grad_accum, keep);
  keep_rows(&denom, keep);
  keep_rows(&max_radius, keep);
  keep_rows(&threshold, keep);
  keep_rows(&error_accum, keep);
}

void DensifyStats::accumulate(const RenderOutput& render, const GaussianGradients& grads, bool erp_camera,
                              float view_l1, const DensifyOptions& options,
                              const std::vector<std::uint8_t>* radius_counts) {
  const std::size_t n = size();
  if (render.visible.size() != n || render.radius_sphere_px.size() != n || grads.mean2d_px.size() != 2 * n ||
      (radius_counts && radius_counts->size() != n))
    throw std::invalid_argument("DensifyStats::accumulate: render/gradient sizes differ from the statistics");
  const float sx = 0.5f * render.width, sy = 0.5f * render.height;  // pixel -> NDC gradient units
  for (std::size_t i = 0; i < n; ++i) {
    if (!render.visible[i] || render.radius_px[i] <= 0.0f) continue;
    const float gx = grads.mean2d_px[2 * i] * sx, gy = grads.mean2d_px[2 * i + 1] * sy;
    grad_accum[i] += std::sqrt(gx * gx + gy * gy);
    denom[i] += 1.0f;
    if (!radius_counts || (*radius_counts)[i]) max_radius[i] = std::max(max_radius[i], render.radius_sphere_px[i]);
    threshold[i] = erp_camera ? latitude_threshold(render.latitude[i], options) : options.grad_threshold_pinhole;
    error_accum[i] += view_l1;
  }
}

std::vector<std::uint8_t> screen_radius_counts(const RenderOutput& render, const PixelErrorTable& errors,
                                               const GaussianModel& model, const CameraModel& camera,
                                               const Pose& T_wc, float ratio, float radius) {
  const std::size_t n = model.size();
  if (render.radius_sphere_px.size() != n || render.radius_px.size() != n || errors.width() != render.width ||
      errors.height() != render.height)
    throw std::invalid_argument("screen_radius_counts: render, error table and model differ in size");
  std::vector<std::uint8_t> counts(n, 1);
  const double limit = static_cast<double>(ratio) * errors.view_mean();
  const bool wrap_u = camera.type() == CameraType::kEquirectangular;
  const Eigen::Matrix3d R_cw = T_wc.rotation().transpose();
  for (std::size_t i = 0; i < n; ++i) {
    if (!(render.radius_sphere_px[i] > radius)) continue;
    const Eigen::Vector3d d = R_cw * (Eigen::Vector3d(model.mean[3 * i], model.mean[3 * i + 1], model.mean[3 * i + 2]) - T_wc.t);
    Eigen::Vector2d px;
    const bool on_image = camera.project(d, &px);
    counts[i] = on_image && errors.box_mean(px.x(), px.y(), render.radius_px[i], wrap_u) >= limit;
  }
  return counts;
}

std::size_t prune_larger_than(GaussianModel* model, AdamOptimizer* adam, DensifyStats* stats, float max_scale) {
  std::vector<std::uint8_t> keep(model->size(), 1);
  std::size_t n = 0;
  for (std::size_t i = 0; i < model->size(); ++i)
    if (max_scale_of(*model, i) > max_scale) keep[i] = 0, ++n;
  if (n > 0) remove_gaussians(model, adam, stats, keep);
  return n;
}

void remove_gaussians(GaussianModel* model, AdamOptimizer* adam, DensifyStats* stats,
                      const std::vector<std::uint8_t>& keep) {
  model->keep_only(keep);
  if (adam) adam->keep_only(keep);
  if (stats) stats->keep_only(keep);
}

void reset_opacity(GaussianModel* model, AdamOptimizer* adam, float value) {
  const float cap = inverse_sigmoid(value);
  for (auto& o : model->opacity) o = std::min(o, cap);
  if (adam) adam->reset_moments(Param::kOpacity);
}

namespace {

// The Gaussians densify_and_prune works on, and what it decides for them.
struct DensifyRound {
  std::vector<std::size_t> candidates;  // to clone or split
  std::vector<float> score;             // per Gaussian: the gradient over its threshold (0: none)
  std::vector<std::uint8_t> keep;       // 0: removed at the end of the round
};

// Candidates: mean NDC gradient at or above the Gaussian's threshold, unless the Gaussian
// already explains its pixels (explained_l1).
void select_gradient_candidates(const DensifyStats& stats, const DensifyOptions& options, DensifyRound* round,
                                DensifyResult* result) {
  const std::size_t n = stats.size();
  round->score.assign(n, 0.0f);
  for (std::size_t i = 0; i < n; ++i) {
    if (stats.denom[i] <= 0.0f) continue;
    const float g = stats.grad_accum[i] / stats.denom[i];
    if (!(g >= stats.threshold[i])) continue;
    if (options.explained_l1 > 0.0f && stats.error_accum[i] / stats.denom[i] < options.explained_l1) {
      ++result->skipped_explained;
      continue;
    }
    round->score[i] = g / stats.threshold[i];
    round->candidates.push_back(i);
  }
}

// Gaussians above the screen radius become split candidates ahead of every gradient
// candidate, the largest first. One of clone size (near a camera) would only be copied: left
// alone.
void add_screen_large_candidates(const GaussianModel& model, const DensifyStats& stats, const DensifyOptions& options,
                                 float dense_size, DensifyRound* round, DensifyResult* result) {
  for (std::size_t i = 0; i < model.size(); ++i) {
    if (round->score[i] > 0.0f || !(stats.max_radius[i] > options.max_screen_radius)) continue;
    if (max_scale_of(model, i) <= dense_size) continue;
    round->score[i] = kScreenLargeScore * stats.max_radius[i];
    round->candidates.push_back(i);
    ++result->screen_large;
  }
  std::sort(round->candidates.begin(), round->candidates.end());
}

// A split left out by the budget replaces the least opaque Gaussian that is no candidate,
// when that one is less opaque than the split parent.
void exchange_for_weakest(const GaussianModel& model, const std::vector<std::size_t>& dropped, float dense_size,
                          DensifyRound* round, DensifyResult* result) {
  const std::size_t n = model.size();
  std::vector<std::uint8_t> is_candidate(n, 0);
  for (const std::size_t i : round->candidates) is_candidate[i] = 1;
  for (const std::size_t i : dropped) is_candidate[i] = 1;
  std::vector<std::size_t> weakest;
  for (std::size_t i = 0; i < n; ++i)
    if (!is_candidate[i]) weakest.push_back(i);
  std::sort(weakest.begin(), weakest.end(), [&](std::size_t a, std::size_t b) {
    return model.opacity[a] < model.opacity[b] || (model.opacity[a] == model.opacity[b] && a < b);
  });
  std::size_t next = 0;
  for (const std::size_t i : dropped) {
    if (max_scale_of(model, i) <= dense_size) continue;  // clones stay within the budget
    if (next >= weakest.size() || !(model.opacity[weakest[next]] < model.opacity[i])) break;
    round->keep[weakest[next++]] = 0;
    round->candidates.push_back(i);
    ++result->exchanged;
  }
}

// Budget: each clone or split adds one Gaussian net; strongest scores first.
void apply_budget(const GaussianModel& model, const DensifyOptions& options, float dense_size, DensifyRound* round,
                  DensifyResult* result) {
  const std::size_t n = model.size();
  const std::size_t room = options.max_gaussians > n ? options.max_gaussians - n : 0;
  std::vector<std::size_t>& candidates = round->candidates;
  if (candidates.size() <= room) return;
  const std::vector<float>& score = round->score;
  std::stable_sort(candidates.begin(), candidates.end(), [&](std::size_t a, std::size_t b) { return score[a] > score[b]; });
  std::vector<std::size_t> dropped(candidates.begin() + static_cast<std::ptrdiff_t>(room), candidates.end());
  candidates.resize(room);
  if (options.split_by_exchange) exchange_for_weakest(model, dropped, dense_size, round, result);
  result->skipped_budget = dropped.size() - result->exchanged;
  std::sort(candidates.begin(), candidates.end());
}

// Clones (an exact copy: both follow their own gradients from now on) and split children
// (sampled from the parent's Gaussian, scale / (0.8 N); the parent is removed), returned as
// a model to append.
GaussianModel clone_and_split(const GaussianModel& model, const DensifyOptions& options, float dense_size,
                              std::mt19937_64* rng, DensifyRound* round, DensifyResult* result) {
  std::normal_distribution<float> normal(0.0f, 1.0f);
  GaussianModel added;
  added.max_sh_degree = model.max_sh_degree;
  added.active_sh_degree = model.active_sh_degree;
  const float shrink = std::log(0.8f * options.split_count);
  for (const std::size_t i : round->candidates) {
    if (max_scale_of(model, i) <= dense_size) {
      added.append_from(model, i);
      ++result->cloned;
      continue;
    }
    const float* q = &model.quat[i * 4];
    const Eigen::Matrix3f R = Eigen::Quaternionf(q[0], q[1], q[2], q[3]).normalized().toRotationMatrix();
    const float* ls = &model.log_scale[i * 3];
    const Eigen::Vector3f s(std::exp(ls[0]), std::exp(ls[1]), std::exp(ls[2]));
    for (int c = 0; c < options.split_count; ++c) {
      const Eigen::Vector3f sample(normal(*rng) * s.x(), normal(*rng) * s.y(), normal(*rng) * s.z());
      const Eigen::Vector3f p = R * sample;
      const std::size_t j = added.size();
      added.append_from(model, i);
      for (int a = 0; a < 3; ++a) {
        added.mean[j * 3 + a] += p[a];
        added.log_scale[j * 3 + a] = ls[a] - shrink;
      }
    }
    round->keep[i] = 0;
    ++result->split;
  }
  return added;
}

// Prune: low opacity; once `prune_big` also a huge screen (screen_prune) or world footprint.
void mark_pruned(const GaussianModel& model, const DensifyStats& stats, const DensifyOptions& options, float extent,
                 bool prune_big, bool screen_prune, DensifyRound* round, DensifyResult* result) {
  const float min_logit = options.min_opacity > 0 ? inverse_sigmoid(options.min_opacity) : -INFINITY;
  for (std::size_t i = 0; i < model.size(); ++i) {
    if (!round->keep[i]) continue;
    bool prune = model.opacity[i] < min_logit || !std::isfinite(model.opacity[i]);
    if (prune_big) {
      if (screen_prune && stats.max_radius[i] > options.max_screen_radius) prune = true;
      if (options.max_world_size > 0 && max_scale_of(model, i) > options.max_world_size * extent) prune = true;
    }
    if (prune) {
      round->keep[i] = 0;
      ++result->pruned;
    }
  }
}

}  // namespace

DensifyResult densify_and_prune(GaussianModel* model, AdamOptimizer* adam, DensifyStats* stats,
                                const DensifyOptions& options, float extent, bool prune_big, std::mt19937_64* rng) {
  const std::size_t n = model->size();
  if (stats->size() != n || !adam->consistent_with(*model))
    throw std::invalid_argument("densify_and_prune: model, moments and statistics differ in size");
  DensifyResult result;
  DensifyRound round;
  round.keep.assign(n, 1);
  select_gradient_candidates(*stats, options, &round, &result);
  const float dense_size = options.percent_dense * extent;
  // Gaussians above the screen radius: split or pruned (below); under a budget only when asked.
  const bool screen_rule =
      options.max_screen_radius > 0 && (options.max_gaussians == 0 || options.screen_rule_with_budget);
  const bool screen_split = screen_rule && options.screen_split;
  const bool screen_prune = screen_rule && !options.screen_split;
  if (prune_big && screen_split) add_screen_large_candidates(*model, *stats, options, dense_size, &round, &result);
  if (options.max_gaussians > 0) apply_budget(*model, options, dense_size, &round, &result);
  const GaussianModel added = clone_and_split(*model, options, dense_size, rng, &round, &result);
  // Append the new Gaussians (zero moments and statistics), drop the split parents.
  const std::size_t n_added = added.size();
  for (std::size_t j = 0; j < n_added; ++j) model->append_from(added, j);
  adam->append_zero(n_added);
  stats->append_zero(n_added);
  round.keep.resize(n + n_added, 1);
  mark_pruned(*model, *stats, options, extent, prune_big, screen_prune, &round, &result);
  remove_gaussians(model, adam, stats, round.keep);
  stats->reset(model->size());
  return result;
}

}  // namespace odgs::splat
