#pragma once
// Photometric training loss of 3DGS: (1 - lambda) * L1 + lambda * (1 - SSIM), SSIM with an
// 11x11 Gaussian window (sigma 1.5, zero padding as in 3DGS's conv2d), and its analytic
// gradient with respect to the rendered image. Optional per-pixel weights implement the
// cos(latitude) weighting and row masks (a robot's own body at the bottom of the ERP).
// Images are float RGB, H*W*3 row-major, nominally in [0, 1].
#include <cstdint>
#include <memory>
#include <vector>

#include "odgs/capture/camera_model.h"
#include "odgs/capture/pose.h"

namespace odgs::splat {

struct LossOptions {
  float ssim_lambda = 0.2f;          // weight of the D-SSIM term
  bool cos_latitude_weighting = false;  // weight every pixel by cos(latitude of its ray)
  float mask_top_fraction = 0.0f;    // ignore rays above this fraction of the sphere (ERP rows from the top)
  float mask_bottom_fraction = 0.0f;  // ignore rays below (e.g. 0.063 for 360Roam's rig)
  // Sparse range supervision, on views that carry range samples (View::depth_points: the
  // mapping node's keyframes carry the front end's triangulated points they observe):
  // depth_weight x mean |D/A - r| / r over the samples whose pixel has alpha >= depth_min_alpha
  // (D the rendered expected range, A the alpha, r the sample's range). 0 = off.
  float depth_weight = 0.0f;
  float depth_min_alpha = 0.5f;
  // false: the term above, on the ray's expected range (a near and a far layer whose mean is
  // right pay nothing); true: the blend-weighted RMS relative error of the ray's layers,
  // sqrt(sum_i w_i ((r_i - r) / r)^2 + eps^2) - eps (sparse_layer_depth_loss), so every layer
  // the ray blends is pulled to the sample, as the median range a navigation stack reads needs.
  bool depth_per_layer = false;
  // false: the densification statistics see only the photometric gradients (a second
  // backward pass on views whose depth term is active, with depth distortion off), so the
  // range term moves Gaussians without also making more of them.
  bool depth_densifies = true;
  // A sample whose range exceeds (1 + depth_hidden_margin) x the ray's rendered expected range
  // lies behind what the map shows in that view (a point of the next room seen through a wall
  // from another view, which a sparse cloud's visibility test cannot rule out): it is skipped
  // at that iteration (DepthLossValue::hidden). A sample in front of the rendered surface is
  // always used: a point on the ray says the ray is free up to it. 0 = use every sample.
  float depth_hidden_margin = 0.0f;
  // Opacity sparsity (CaRtGS-style L1 on opacity): opacity_weight x sum over the Gaussians the
  // view sees of their opacity sigmoid(o), divided by the view's pixel count, so a Gaussian
  // pays opacity_weight / (W H) per unit opacity, the photometric loss's price of that many
  // pixels of unit error: one that explains little drifts to transparency and is pruned
  // (densify.min_opacity). 0 = off.
  float opacity_weight = 0.0f;
  // Depth distortion (depth_distortion.h): + distortion_weight x mean over the pixels of
  // alpha^2 x the relative range variance of the ray's blend weights, which pulls the layers
  // a ray blends onto one surface. 0 = off.
  float distortion_weight = 0.0f;
  void check() const;                // throws InputError naming the field
  bool uniform() const { return !cos_latitude_weighting && mask_top_fraction <= 0 && mask_bottom_fraction <= 0; }
};

struct LossValue {
  double loss = 0.0;  // the weighted total
  double l1 = 0.0;    // weighted mean absolute error
  double ssim = 0.0;  // weighted mean SSIM
};

// Per-pixel loss weights (H*W) for a camera whose axes are R_erp_cam in the frame of the
// ERP camera the latitude is measured in (identity for ERP training; a cube face's rotation
// for the cubemap baseline). Empty when options.uniform().
std::vector<float> loss_pixel_weights(const CameraModel& camera, const Eigen::Matrix3d& R_erp_cam,
                                      const LossOptions& options);

// Loss of `render` against `target`. `weights` is H*W (or null for uniform). When
// `dL_drender` is non-null it receives H*W*3 gradients (overwritten).
LossValue photometric_loss(const float* render, const float* target, int width, int height, const float* weights,
                           const LossOptions& options, float* dL_drender);

// One range sample at a pixel (index y * W + x) of a view.
struct DepthSample {
  std::int32_t pixel = 0;
  float range = 0.0f;
};

// Range samples of camera-frame points through a camera: the pixel each projects into and
// its range; points that do not project, are not finite or lie closer than min_range are
// left out.
std::vector<DepthSample> depth_samples(const CameraModel& camera, const std::vector<Eigen::Vector3f>& points_c,
                                       float min_range);

struct DepthLossValue {
  double loss = 0.0;             // depth_weight x mean relative error over the samples used
  double mean_rel_error = 0.0;   // unweighted
  std::size_t used = 0;          // samples whose pixel reached depth_min_alpha
  std::size_t hidden = 0;        // samples skipped behind the rendered surface (depth_hidden_margin)
};

// The per-layer form (LossOptions::depth_per_layer): for one sample of range r at a pixel
// with blended alpha A, range D = sum_i w_i r_i and second moment M2 = sum_i w_i r_i^2,
//   q = sum_i w_i ((r_i - r) / r)^2 = (M2 - 2 r D + r^2 A) / r^2,   l = sqrt(q + eps^2) - eps,
// eps = kLayerDepthEps (about |r_i - r| / r for one opaque layer, smooth below 1 %); the loss
// is depth_weight x the mean of l over the samples whose pixel reaches depth_min_alpha, its
// gradients ADDED to dL_ddepth, dL_ddepth_sq and dL_dalpha (H*W each, zeroed by the caller).
constexpr float kLayerDepthEps = 0.01f;
DepthLossValue sparse_layer_depth_loss(const std::vector<DepthSample>& samples, const float* depth,
                                       const float* depth_sq, const float* alpha, std::size_t num_pixels,
                                       const LossOptions& options, float* dL_ddepth, float* dL_ddepth_sq,
                                       float* dL_dalpha);

// Sparse relative range loss (LossOptions::depth_weight) of a render's expected-range image
// `depth` (sum_i w_i r_i, not divided by alpha) and `alpha`, both H*W. Its gradients are
// ADDED to dL_ddepth and dL_dalpha (H*W each, the caller zeroes them): for e = D/A - r,
// dL/dD = k sign(e) / (r A), dL/dA = -k sign(e) D / (r A^2), k = depth_weight / used.
DepthLossValue sparse_depth_loss(const std::vector<DepthSample>& samples, const float* depth, const float* alpha,
                                 std::size_t num_pixels, const LossOptions& options, float* dL_ddepth, float* dL_dalpha);

// The opacity term (LossOptions::opacity_weight) over the Gaussians with visible[i] != 0:
// returns its value and ADDS its gradient with respect to the opacity logits to
// dL_dopacity (size N): opacity_weight sigmoid(o)(1 - sigmoid(o)) / num_pixels.
double opacity_sparsity_loss(const std::vector<float>& opacity_logits, const std::vector<std::uint8_t>& visible,
                             std::size_t num_pixels, const LossOptions& options, std::vector<float>* dL_dopacity);

// SSIM map (H*W*3) and its weighted mean; the gradient of the mean SSIM with respect to
// `x` is written to dmean_dx (H*W*3) when non-null. Exposed for metrics and tests.
double ssim(const float* x, const float* y, int width, int height, const float* weights, float* dmean_dx);

}  // namespace odgs::splat
