#pragma once
// Adaptive density control of 3DGS with ODGS's latitude-aware gradient threshold
//   tau(phi) = tau_min + (1 - cos phi) (tau_max - tau_min),
// plus compactness controls: a Gaussian budget, and no densification where the training
// error of the views that see a Gaussian is already explained. Every operation keeps the
// model, the Adam moments and the statistics aligned (same size, same order).
#include <cstddef>
#include <cstdint>
#include <random>
#include <vector>

#include "odgs/capture/camera_model.h"
#include "odgs/capture/pose.h"
#include "odgs/splat/gaussian_model.h"
#include "odgs/splat/optimizer.h"
#include "odgs/splat/pixel_error_table.h"
#include "odgs/splat/rasterizer.h"

namespace odgs::splat {

struct DensifyOptions {
  int start_iteration = 500;          // first densification
  int stop_iteration = 15000;         // no densification after this
  int interval = 100;                 // iterations between densifications
  int opacity_reset_interval = 3000;  // opacity reset to min(alpha, reset_opacity); 0 = never
  float reset_opacity = 0.01f;
  float grad_threshold_min = 1e-4f;   // tau_min: at the equator of an ERP view
  float grad_threshold_max = 2e-4f;   // tau_max: at the poles
  float grad_threshold_pinhole = 2e-4f;  // 3DGS's constant threshold for pinhole / cube-face views
  float percent_dense = 0.01f;        // clone when max scale <= percent_dense * extent, else split
  int split_count = 2;                // children per split Gaussian
  float min_opacity = 0.005f;         // prune below this alpha
  int big_prune_after = 3000;         // screen/world size pruning starts after this iteration
  float max_screen_radius = 20.0f;    // screen-size rule above this max radius on the view sphere (px, RenderOutput::radius_sphere_px); 0 = off
  // What happens to the Gaussians above max_screen_radius (after big_prune_after): split
  // (ahead of the gradient candidates, larger first; at the budget with split_by_exchange they
  // take the room of less opaque Gaussians) or, with screen_split off, pruned as in 3DGS, which
  // lets densification regrow the surface. Split is the default: without a budget, 10-minute
  // runs, oa-ego-A 36.13 -> 38.89 dB held-out and a floor error below -30 deg of 17.8 -> 1.0 %
  // (README "Why budgeted maps lose perspective views").
  bool screen_split = true;
  // Under a Gaussian budget (max_gaussians > 0) that screen-size rule is skipped unless this is
  // set. A budgeted round spends the room a prune frees on the strongest gradients anywhere and
  // a budget forces the Gaussians to be larger, so the prune removes exactly what the budget
  // needs (oa-roam-A 20k, 8000 iterations: 30.01 dB held-out and a 20 % depth median with it,
  // 31.64 dB and 4.6 % without; README "Screen-size prune"); the split under a budget wins at
  // 75k on oa-ego-A (+1.5 dB at 10 minutes) and loses at 20k and on oa-roam-A (-0.1 to -1.0 dB).
  bool screen_rule_with_budget = false;
  // With screen_rule_with_budget, the screen radius grows with what the budget affords: a budget
  // of N Gaussians for views of P pixels gives each one sqrt(P / N) times the footprint of a
  // pixel-dense model (N = P), the density 3DGS's 20-pixel rule was made for, so the threshold is
  // max_screen_radius * max(1, sqrt(P / N)) (Trainer, from the largest training view and the
  // final budget): it splits Gaussians that are large for the budget, not those the budget needs large.
  bool screen_radius_from_budget = false;
  // Error gate of that screen-size rule: a view counts a Gaussian's radius above the rule's
  // only where the mean photometric error in the box of its footprint (centre +- its screen
  // radius) is at least screen_error_ratio x the view's mean error (screen_radius_counts). A
  // Gaussian large on screen over pixels the map already explains (a plain sky, a flat wall)
  // is then neither split nor pruned for its size. 0 = off (every view counts, as in 3DGS).
  float screen_error_ratio = 0.0f;
  float max_world_size = 0.0f;        // prune when max scale > max_world_size * extent; 0 = off (3DGS: 0.1)
  // Size bound for the whole run (Trainer::step, every `interval` iterations, also after
  // stop_iteration): a Gaussian whose max scale exceeds size_bound * extent is removed. Nothing
  // else stops a log-scale from growing by its learning rate every iteration (e^70 over 14k
  // iterations after the densification window), and such giants turned into a background
  // that only the training poses agree with. 0 = off.
  float size_bound = 10.0f;
  std::size_t max_gaussians = 0;      // budget (0 = unlimited); highest gradients densify first
  // Growth schedule of the budget (Trainer): the cap rises linearly from the count at the first
  // densification round to max_gaussians over this fraction of the densification window
  // [start_iteration, stop_iteration], so the budget is spent over the run instead of on the
  // first rounds' gradients. 0 = the whole budget from the first round. 0.5 (default) measured
  // +0.4..+1.6 dB held-out PSNR over 0 at 20k-100k budgets in 8000-iteration runs and, since the
  // screen-size prune is skipped under a budget, +0.25 / +0.39 dB in 10-minute 20k runs on
  // oa-ego-A / oa-roam-A (README, trainer section). The mapping node sets it to 0 (its map grows
  // by keyframes).
  float growth_fraction = 0.5f;
  // At the budget, a split candidate left out replaces the least opaque non-candidate Gaussian
  // when that one is less opaque than the split parent (a split is net +1). 10-minute runs:
  // +0.45 / +0.57 dB held-out at 20k on oa-ego-A / oa-roam-A, +0.9 dB at 75k on oa-ego-A.
  bool split_by_exchange = true;
  float explained_l1 = 0.0f;          // do not densify a Gaussian whose views' mean L1 is below this (0 = off)
  // Automatic end of growth (Trainer, GrowthStop): once a doubling of the count bought less
  // than growth_stop_gain of training loss over the last growth_stop_rounds densification rounds,
  // the count at that round becomes the cap for the rest of the run (pruning and re-filling
  // go on, the screen-size prune included). 0 = off.
  float growth_stop_gain = 0.0f;
  int growth_stop_rounds = 5;
  void check() const;                 // throws InputError naming the field
};

// Running statistics between densifications (3DGS xyz_gradient_accum, denom, max_radii2D).
struct DensifyStats {
  std::vector<float> grad_accum;  // sum of |dL/dmean2d| in NDC units (pixel gradient * (W/2, H/2))
  std::vector<float> denom;       // number of views in which the Gaussian was visible
  std::vector<float> max_radius;  // max radius on the view sphere (px, radius_sphere_px) over those views
  std::vector<float> threshold;   // gradient threshold of the last view that saw it (tau(phi))
  std::vector<float> error_accum; // sum of the L1 error of the views that saw it

  std::size_t size() const { return denom.size(); }
  void reset(std::size_t n);
  void append_zero(std::size_t count);
  void keep_only(const std::vector<std::uint8_t>& keep);
  // Adds one training view's statistics: visibility, radius and latitude from `render`,
  // mean2d gradients from `grads`, and the view's L1 error. `radius_counts` (size N, or null
  // for all): 0 where this view does not count the Gaussian's radius (screen_radius_counts).
  void accumulate(const RenderOutput& render, const GaussianGradients& grads, bool erp_camera, float view_l1,
                  const DensifyOptions& options, const std::vector<std::uint8_t>* radius_counts = nullptr);
};

struct DensifyResult {
  std::size_t cloned = 0, split = 0, pruned = 0, skipped_explained = 0, skipped_budget = 0;
  std::size_t exchanged = 0;  // splits admitted at the budget for the removal of a less opaque Gaussian
  std::size_t screen_large = 0;  // split candidates added for their screen size (screen_split)
  DensifyResult& operator+=(const DensifyResult& o);
};

// The screen-size rule's error gate for one view (DensifyOptions::screen_error_ratio): per
// Gaussian, 1 when the view counts its screen radius. Those at or below `radius`
// (radius_sphere_px) always count; a larger one counts only where errors.box_mean around its
// projected mean, half-size its screen radius in the view's pixels (radius_px), is at least
// ratio x errors.view_mean(). `errors` is the view's table (same size as `render`), `T_wc`
// its pose, `camera` its model (the box wraps across the ERP seam).
std::vector<std::uint8_t> screen_radius_counts(const RenderOutput& render, const PixelErrorTable& errors,
                                               const GaussianModel& model, const CameraModel& camera,
                                               const Pose& T_wc, float ratio, float radius);

// Latitude-aware threshold (latitude in radians).
float latitude_threshold(float latitude, const DensifyOptions& options);

// Clone / split from the accumulated statistics, then prune (opacity; screen and world
// size once `prune_big`). `extent` is the scene extent in metres. Resets the statistics.
DensifyResult densify_and_prune(GaussianModel* model, AdamOptimizer* adam, DensifyStats* stats,
                                const DensifyOptions& options, float extent, bool prune_big, std::mt19937_64* rng);

// Removes the Gaussians whose max scale exceeds max_scale (moments and statistics with them);
// returns how many.
std::size_t prune_larger_than(GaussianModel* model, AdamOptimizer* adam, DensifyStats* stats, float max_scale);

// Removes the Gaussians whose keep[i] == 0 from model, moments and statistics.
void remove_gaussians(GaussianModel* model, AdamOptimizer* adam, DensifyStats* stats,
                      const std::vector<std::uint8_t>& keep);

// 3DGS opacity reset: alpha = min(alpha, reset_opacity), opacity moments zeroed.
void reset_opacity(GaussianModel* model, AdamOptimizer* adam, float reset_opacity);

}  // namespace odgs::splat
