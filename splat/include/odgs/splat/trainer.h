#pragma once
// The 3DGS / ODGS optimisation loop as a reusable object: it owns the Gaussian model, the
// Adam state and the densification statistics, and is stepped one iteration at a time,
// grown (add_gaussians, add_view), densified / pruned and evaluated. `odgs train` is a thin
// CLI over it; the incremental mapper drives the same object frame by frame.
//
// Schedules (densification window, opacity reset, SH degree increase, position learning
// rate decay) are written for `reference_iterations` (30k, as 3DGS) and scaled to the
// schedule length given by set_schedule_length() (a run of --iterations N, or the
// estimate of how many iterations a wall-clock budget allows).
#include <array>
#include <chrono>
#include <cstdint>
#include <functional>
#include <limits>
#include <map>
#include <memory>
#include <optional>
#include <random>
#include <string>
#include <vector>

#include "odgs/splat/dataset.h"
#include "odgs/splat/densify.h"
#include "odgs/splat/growth_stop.h"
#include "odgs/splat/gaussian_model.h"
#include "odgs/splat/init.h"
#include "odgs/splat/loss.h"
#include "odgs/splat/optimizer.h"
#include "odgs/splat/range_samples.h"
#include "odgs/splat/rasterizer.h"

namespace odgs::splat {

enum class EvalDilation {
  kPlain,        // render.dilation px^2 of the render camera, as in training
  kCentre,       // matched_dilation(): one scalar matched at the image centres
  kPerGaussian,  // pinhole renders of ERP-trained models: RenderOptions::ref_erp_width, the
                 // ERP filter at each Gaussian's direction and latitude; other pairs: kCentre
};
EvalDilation parse_eval_dilation(const std::string& name);  // plain | centre | per_gaussian

// Per-view exposure (exposure.h), for cameras whose auto exposure / white balance changes
// from frame to frame: at every iteration on a view its gain per channel is refitted in
// closed form to the map's render there (fit_exposure over the pixels with alpha >=
// min_alpha), alternating with the Gaussians' step. Gauge: a view's exposure is its fit
// relative to the geometric mean of every view's latest fit (Trainer::mean_exposure_fit), so
// the map's colours are the views' mean exposure.
// A refit moves the view's fit (log gains) this fraction of the way to the new one (the first
// fit goes all the way): a proximal step. Stale fits of the other views make up the gauge, so
// an exact refit lets the view being fitted absorb a change of the whole map's brightness (an
// opacity reset's recovery) that the map should take; with Adam's momentum on the colours the
// two then chase each other.
struct ExposureOptions {
  bool optimise = false;
  float min_alpha = 0.95f;
  float fit_step = 0.3f;
  // step() fits no gains before this iteration (of reference_iterations, scaled): the map
  // first takes the views' mean radiometry at identity gains.
  long long start_iteration = 0;
};

struct TrainerOptions {
  LearningRates lr;                  // initial rates; lr.mean is multiplied by the scene extent
  float mean_lr_final = 1.6e-6f;     // final position rate (times the extent), exponential decay
  float mean_lr_delay_mult = 0.01f;  // 3DGS position_lr_delay_mult (only with mean_lr_delay_steps > 0)
  int mean_lr_delay_steps = 0;
  int mean_lr_max_steps = 30000;     // decay length (scaled with the schedule)
  // Each Gaussian's position rate times max(1, its range from the fitted view / the extent)
  // (FitPlan::mean_lr_reference = extent): the incremental mapper's per-range rate for step().
  bool mean_lr_per_range = false;
  AdamOptions adam;
  LossOptions loss;
  DensifyOptions densify;
  int sh_degree = 3;                 // maximum SH degree
  int sh_increase_interval = 1000;   // raise the active degree every N iterations (scaled)
  RenderOptions render;
  // render_rgb()/evaluate(): the low-pass dilation of renders through cameras other than the
  // training views'. The model learned its Gaussians together with a 0.3 px^2 filter of the
  // training pixels; a camera that resolves finer angles (256x256 90-degree views of a model
  // trained on 512x256 ERP) shows them thinner than in training and aliases unless the filter
  // is matched to the training pixel size.
  EvalDilation eval_dilation = EvalDilation::kCentre;
  // render_rgb()/evaluate() of a pinhole view of an ERP-trained model: 0 = the pinhole
  // projection of every Gaussian (3DGS's local affine Jacobian); s > 0 = through the model's
  // own projection: an ERP image with s x the view's pixels per radian at its centre (even
  // width 2 pi s max(fx, fy)) rendered at the view's pose (filter matched to the training
  // frames), then resampled bilinearly into the view. The Gaussians were fitted under the
  // spherical projection; large ones near the camera (what a budget makes) project
  // differently through a pinhole's Jacobian (README "Perspective views through the ERP projection").
  float pinhole_via_erp = 0.0f;
  std::uint64_t seed = 0;
  float extent_floor = 1.0f;         // scene extent = max(camera extent, this) in metres
  long long reference_iterations = 30000;  // run length the iteration numbers above are written for
  int min_densify_interval = 50;     // the scaled densification interval never drops below this
  int min_opacity_reset_interval = 500;  // nor the opacity reset interval below this (opacity needs time to recover)
  // Compactness: prune Gaussians whose total blending weight over the training views
  // (estimated from `weight_prune_views` random views) is below min_blend_weight pixels.
  // Gaussians that none of the swept views sees are kept.
  int weight_prune_interval = 3000;  // iterations between sweeps (scaled, >= 10 x weight_prune_views); 0 = off
  int weight_prune_views = 16;
  float min_blend_weight = 0.5f;
  // Floor bound (floor_bound.h), only once a floor plane is set (set_floor_plane; `odgs
  // train` fits one to the initial cloud under the training cameras): after every
  // densification round the Gaussians under the floor by more than floor_tolerance x the
  // nearest view's height are moved onto it, within floor_reach view heights of a view.
  double floor_tolerance = 0.25;
  double floor_reach = 1.0;
  // Range samples from a point cloud (range_samples.h; `odgs train` attaches them with
  // loss.depth_weight > 0) and when they are checked against the map.
  RangeSampleOptions range_samples;
  ExposureOptions exposure;  // step()'s per-view exposure (fit_view: FitPlan::fit_exposure)
  void check() const;  // throws InputError naming the field
};

// Seconds spent in each part of step() since construction (for the per-iteration breakdown).
struct TrainerTimings {
  double render = 0, loss = 0, backward = 0, optimizer = 0, densify = 0;
  double total() const { return render + loss + backward + optimizer + densify; }
};

struct StepResult {
  long long iteration = 0;
  double loss = 0.0;
  double psnr = 0.0;  // of the training view just fitted
  std::size_t num_gaussians = 0;
  int view = -1;
  bool densified = false;
  DensifyResult densify;
  std::size_t weight_pruned = 0;
  std::size_t size_pruned = 0;  // DensifyOptions::size_bound
  std::size_t floor_moved = 0;  // moved onto the floor plane after this step's densification
  // dL/dxi of the view's pose for T_wc' = T_wc * Exp(xi), xi = (rho, phi) in the camera
  // frame (Rasterizer GaussianGradients::pose); the incremental mapper refines poses with it.
  std::array<double, 6> dL_dpose{};
  // Sparse depth term (views with depth_points and loss.depth_weight > 0): its share of
  // `loss`, the mean relative range error at the samples used, and how many were used.
  double depth_loss = 0.0, depth_rel_error = 0.0;
  double opacity_loss = 0.0;  // the opacity sparsity term's share of `loss` (loss.opacity_weight)
  // Depth distortion (loss.distortion_weight > 0): its share of `loss` and the mean relative
  // range variance of the view's rays.
  double distortion_loss = 0.0, distortion_rel_var = 0.0;
  std::size_t depth_samples = 0;
  std::size_t depth_hidden = 0;  // samples skipped behind the rendered surface (loss.depth_hidden_margin)
  // FitPlan::fit_exposure: whether the fit succeeded this step (the view's exposure_fit is
  // then this fit, its exposure the fit relative to the gauge), and the fit itself.
  bool exposure_fitted = false;
  Exposure exposure_fit;
};

// What one fit_view() call does besides render / loss / backward / Adam.
struct FitPlan {
  float mean_lr = 0.0f;        // absolute position learning rate (already times the extent)
  bool accumulate_stats = true;  // densification statistics
  // > 0: each Gaussian's position rate times max(1, its range from the view's centre / this
  // length). Adam steps have a fixed length, so with one rate a Gaussian 5 lengths away moves
  // 5x slower on screen and in relative range than one at 1 (360-degree logs see walls far
  // beyond the camera spread). Nearer ones keep the rate as it is. 0 = one rate for all.
  float mean_lr_reference = 0.0f;
  // Before the loss, refit the view's exposure to its image against this render where alpha
  // >= exposure_min_alpha (fit_exposure; kept when it fails), relative to the gauge as it was
  // before this fit (mean_exposure_fit); after the step every view is regauged.
  bool fit_exposure = false;
  float exposure_min_alpha = 0.95f;
  float exposure_fit_step = ExposureOptions{}.fit_step;
};

struct ViewMetrics {
  std::string name;
  double psnr = 0.0, ssim = 0.0;
  double ws_psnr = std::numeric_limits<double>::quiet_NaN();  // ERP views only
  double loss = 0.0;  // the training loss (1 - l) L1 + l (1 - SSIM), unweighted: OpenSplat's validation loss
};

struct EvalResult {
  std::vector<ViewMetrics> views;
  double psnr = std::numeric_limits<double>::quiet_NaN();
  double ssim = std::numeric_limits<double>::quiet_NaN();
  double ws_psnr = std::numeric_limits<double>::quiet_NaN();
  double loss = std::numeric_limits<double>::quiet_NaN();  // mean of ViewMetrics::loss
  bool empty() const { return views.empty(); }
};

// Receives each rendered evaluation image (float RGB, the view's size).
using EvalSink = std::function<void(const View& view, const std::vector<float>& rgb)>;

// An event of Trainer::step's schedule that recurs every `period` iterations (densification,
// opacity reset, SH degree, sweeps): it fires when `period` iterations have passed since it
// last fired. With a constant period that is iteration % period == 0. A budget run
// re-estimates its schedule length, and so every period, as it goes: a modulo of a changing
// period fired opacity resets 340 iterations apart in a 10-minute run (and a shrinking period
// fires at once when counted in multiples); this never fires sooner than the period after the
// last time and never catches up on missed ones.
class PeriodicEvent {
 public:
  bool due(long long iteration, long long period) {
    if (last_ < 0) last_ = ((iteration - 1) / period) * period;  // first call: as if called at every iteration before
    if (iteration - last_ < period) return false;
    last_ = iteration;
    return true;
  }

 private:
  long long last_ = -1;  // iteration it last fired at (0: never)
};

class Trainer {
 public:
  Trainer(const TrainerOptions& options, std::unique_ptr<Rasterizer> rasterizer);

  // Training views. The extent (for learning rates and densification) follows the views
  // unless set_extent() fixed it.
  void add_view(View view);
  const std::vector<View>& views() const { return views_; }
  std::vector<Eigen::Vector3d> view_centres() const;  // the views' camera centres, in view order
  void set_extent(float extent);
  float extent() const;

  // Replaces the model (optimiser moments and statistics restart at zero).
  void set_model(GaussianModel model);
  // Appends Gaussians with zero moments and statistics (incremental mapping).
  void add_gaussians(const GaussianModel& more);
  const GaussianModel& model() const { return model_; }
  const AdamOptimizer& optimizer() const { return adam_; }
  const DensifyStats& stats() const { return stats_; }
  // The optimiser state of a checkpoint, after set_model() of its model: Adam's moments and
  // step count, the densification statistics, the shuffle/split rng (std::mt19937_64 as
  // operator<< writes it). Throws std::invalid_argument when a size does not match the model.
  void restore_optimiser(long long adam_steps, const std::array<std::vector<float>, kNumParams>& adam_m,
                         const std::array<std::vector<float>, kNumParams>& adam_v, const DensifyStats& stats,
                         const std::string& rng_state);
  std::string rng_state() const;

  void set_schedule_length(long long iterations);
  long long schedule_length() const { return schedule_length_; }
  // An iteration number of the options scaled to the schedule length.
  long long scaled(long long reference_value) const;
  // The Gaussian budget at the current iteration (densify.max_gaussians with its growth
  // schedule, densify.growth_fraction); 0 = unlimited.
  std::size_t budget_now() const;

  // One iteration on the next view of a shuffled order. Throws std::logic_error without
  // views or Gaussians.
  StepResult step();
  long long iteration() const { return iteration_; }
  // One iteration on view `view_index` with an explicit plan and no scheduled densification,
  // opacity reset or SH increase (the caller owns the schedule: incremental mapping).
  StepResult fit_view(int view_index, const FitPlan& plan);
  // Removes a training view (bounded memory of a long-running mapper).
  void remove_view(int view_index);
  // Moves a training view (pose updates of the front end, photometric refinement).
  void set_view_pose(int view_index, const Pose& T_wc);
  // Sets a training view's exposure (View::exposure; throws std::invalid_argument when not finite).
  void set_view_exposure(int view_index, const Exposure& exposure);
  // Per-view exposure (ExposureOptions). The gauge: the geometric mean of the training views'
  // latest fits (View::exposure_fit; identity before any).
  Exposure mean_exposure_fit() const;
  // Every fitted view's exposure = its fit relative to the gauge (after a fit changed or a
  // fitted view came or went; fit_view and remove_view do it themselves).
  void update_exposure_gauge();
  // Records a view's fit (View::exposure_fit) and regauges. Throws like set_view_exposure.
  void set_view_exposure_fit(int view_index, const Exposure& fit);
  // The exposure of an image against the map rendered at T_wc (fit_exposure over alpha >=
  // min_alpha, exposure_min_pixels), relative to the gauge as the training views' are;
  // std::nullopt when it cannot be told (empty map, too few opaque pixels).
  std::optional<Exposure> fit_exposure_at(const CameraModel& camera, const std::vector<float>& rgb, const Pose& T_wc,
                                          float min_alpha);
  // Exposures of evaluation views, whose gains the training never saw (ExposureOptions):
  // each ERP view of `frames` (held-out frames) gets its fit against the map at its pose
  // (identity when it cannot be told); each view of `persp` the exposure of the frame it was
  // taken with (View::frame: a training view, fitted now if it never was, or one of `frames`;
  // identity if neither).
  void fit_evaluation_exposures(std::vector<View>* frames, std::vector<View>* persp);
  // Replaces a training view's range samples (View::depth_points, camera frame).
  void set_view_depth_points(int view_index, std::vector<Eigen::Vector3f> points_c);
  // Gives every training view the points of a world-frame cloud it sees as range samples
  // (visible_range_samples with options().range_samples; spacing from the cloud's `knn`
  // nearest neighbours, as init_from_points uses); returns how many in all.
  std::size_t attach_range_samples(const std::vector<Eigen::Vector3f>& cloud_world, int knn);
  // Drops every view's range samples that lie behind the map's rendered median range
  // (filter_by_rendered_range with options().range_samples); returns how many. step() runs
  // it at range_samples.map_check_iteration; total so far: range_samples_dropped().
  std::size_t check_range_samples_against_map();
  std::size_t range_samples_dropped() const { return range_samples_dropped_; }
  // Over all steps so far: depth samples the range term used, and those it skipped as hidden
  // behind the rendered surface (loss.depth_hidden_margin).
  std::size_t depth_samples_used() const { return depth_samples_used_; }
  std::size_t depth_samples_hidden() const { return depth_samples_hidden_; }
  // Scales the whole scene about the world origin: Gaussian means and sizes, view
  // positions and the fixed extent (metric scale found after mapping started).
  void apply_scale(double s);
  // The rasterizer the trainer renders with (for insertion renders and pose refinement on
  // the same thread; not thread-safe).
  Rasterizer& rasterizer() { return *raster_; }
  GaussianModel& mutable_model() { return model_; }
  // The floor plane the floor bound keeps Gaussians above (TrainerOptions::floor_tolerance);
  // std::nullopt = none (the default). Throws std::invalid_argument for a plane without a
  // finite unit normal. Scaled by apply_scale().
  void set_floor_plane(const std::optional<Eigen::Vector4d>& floor);
  const std::optional<Eigen::Vector4d>& floor_plane() const { return floor_; }
  // Moves the Gaussians under the floor onto it now; returns how many (total: floor_moved()).
  std::size_t move_gaussians_above_floor();
  std::size_t floor_moved() const { return floor_moved_; }

  // Removes first every Gaussian with a non-finite parameter (remove_nonfinite).
  DensifyResult densify_and_prune(bool prune_big);
  // Radius of the densification's screen-size rule: max_screen_radius, times max(1, sqrt(P / N))
  // under a budget N with DensifyOptions::screen_radius_from_budget (P: pixels of the largest view).
  float screen_radius_for_budget() const;
  // Finiteness guard: removes the Gaussians with a NaN / Inf parameter (an overflow in a
  // gradient poisons Adam's moments and then the parameter; the rasterizer culls such a
  // Gaussian, so it would sit in the map unseen until saved). Run at every densification
  // round and before save(); returns how many were removed now (total: nonfinite_removed()).
  std::size_t remove_nonfinite();
  std::size_t nonfinite_removed() const { return nonfinite_removed_; }
  // The automatic end of growth (DensifyOptions::growth_stop_gain): when and at what count.
  const GrowthStop& growth_stop() const { return growth_stop_; }
  // Gaussians removed by DensifyOptions::size_bound so far.
  std::size_t size_bound_removed() const { return size_bound_removed_; }
  // What the densification rounds of this process did, summed (clones, splits, prunes, ...),
  // and how many times a view did not count a Gaussian above the screen radius as large
  // (DensifyOptions::screen_error_ratio: over pixels its view explains).
  const DensifyResult& densify_totals() const { return densify_totals_; }
  std::size_t screen_gate_refused() const { return screen_gate_refused_; }
  // Blending-weight sweep (see TrainerOptions); returns the number pruned.
  std::size_t prune_by_blend_weight();

  // Renders the model (RGB) through a camera; a view of an ERP frame in cubemap mode is
  // rendered as six faces of `face_size` stitched back to ERP.
  std::vector<float> render_rgb(const CameraModel& camera, const Pose& T_wc);
  std::vector<float> render_view(const View& view, CameraMode mode, int face_size);
  // A pinhole view through an ERP render of the model (TrainerOptions::pinhole_via_erp).
  std::vector<float> render_pinhole_via_erp(const Pinhole& camera, const Pose& T_wc, const RenderOptions& options);
  EvalResult evaluate(const std::vector<View>& views, CameraMode mode, int face_size, const EvalSink& sink = {});

  // Writes the model (after remove_nonfinite(): a saved map is always finite).
  void save(const std::string& path);
  const TrainerTimings& timings() const { return timings_; }
  const TrainerOptions& options() const { return options_; }

 private:
  const std::vector<float>* weights_for(const View& view);
  int next_view();
  // FitPlan::mean_lr_reference: max(1, |mean - centre| / reference) per Gaussian.
  void range_lr_scale(const Eigen::Vector3d& centre, float reference, std::vector<float>* scale) const;
  void add_range_terms(const View& view, bool depth_term, bool distortion_term, bool layer_depth, StepResult* r,
                       ImageGradients* ig);
  // Parts of fit_view (trainer.cpp, trainer_exposure.cpp).
  void refit_view_exposure(int view_index, float min_alpha, float step, StepResult* r);
  LossValue photometric_terms(int view_index, StepResult* r, const float** predicted);
  void accumulate_densify_stats(const View& view, const float* predicted, const GaussianGradients& grads, float l1);

  TrainerOptions options_;
  std::unique_ptr<Rasterizer> raster_;
  std::vector<View> views_;
  Eigen::Vector3d up_sum_ = Eigen::Vector3d::Zero();  // sum of the views' up axes (-y), for ref_up_world
  std::vector<const std::vector<float>*> view_weights_;
  std::map<std::string, std::vector<float>> weight_cache_;
  GaussianModel model_;
  AdamOptimizer adam_;
  std::optional<Eigen::Vector4d> floor_;
  std::size_t floor_moved_ = 0;
  DensifyStats stats_;
  GaussianGradients grads_;
  GaussianGradients grads_photometric_;  // densification statistics without the depth term (loss.depth_densifies false)
  PixelErrorTable error_table_;               // the screen-size rule's error gate (densify.screen_error_ratio)
  std::vector<std::uint8_t> radius_counts_;
  RenderOutput render_;
  std::vector<float> exposed_rgb_;  // the render through the view's exposure (scratch)
  std::vector<float> dL_drgb_, dL_ddepth_, dL_dalpha_, dL_ddepth_sq_;
  std::vector<float> mean_lr_scale_;  // per-Gaussian position-rate factor (scratch)
  std::vector<int> order_;
  std::mt19937_64 rng_;
  long long iteration_ = 0;
  long long schedule_length_ = 30000;
  float extent_override_ = -1.0f;
  std::size_t nonfinite_removed_ = 0;
  std::size_t size_bound_removed_ = 0;
  DensifyResult densify_totals_;
  std::size_t screen_gate_refused_ = 0;
  std::size_t range_samples_dropped_ = 0;
  std::size_t depth_samples_used_ = 0, depth_samples_hidden_ = 0;
  std::optional<std::size_t> growth_base_;  // model size at the first densification round (budget_now)
  GrowthStop growth_stop_;                   // DensifyOptions::growth_stop_gain
  double round_loss_sum_ = 0.0;              // photometric loss since the last densification round
  long long round_loss_n_ = 0;
  PeriodicEvent sh_event_, densify_event_, reset_event_, weight_prune_event_;
  TrainerTimings timings_;
};

}  // namespace odgs::splat
