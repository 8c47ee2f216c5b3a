#pragma once
// Photometric training loss of 3DGS: (1 - lambda) * L1 + lambda * (1 - SSIM), SSIM with an
// 11x11 Gaussian window (sigma 1.5, zero padding as in 3DGS's conv2d), and its analytic
// gradient with respect to the rendered image. Optional per-pixel weights implement the
// cos(latitude) weighting and row masks (a robot's own body at the bottom of the ERP).
// Images are float RGB, H*W*3 row-major, nominally in [0, 1].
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

// SSIM map (H*W*3) and its weighted mean; the gradient of the mean SSIM with respect to
// `x` is written to dmean_dx (H*W*3) when non-null. Exposed for metrics and tests.
double ssim(const float* x, const float* y, int width, int height, const float* weights, float* dmean_dx);

}  // namespace odgs::splat
