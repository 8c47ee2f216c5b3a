#pragma once
// Photometric pose refinement of one camera against a fixed Gaussian map: Adam on the
// right perturbation xi = (rho, phi) of T_wc (T_wc' = T_wc * Exp(xi), camera frame), with
// the rasterizer's pose gradient (GaussianGradients::pose). Used for frames that are not
// training views (held-out frames, frames dropped by a live mapper) so that every pose of
// the trajectory sits on the map.
#include <array>
#include <vector>

#include "odgs/capture/camera_model.h"
#include "odgs/capture/pose.h"
#include "odgs/splat/gaussian_model.h"
#include "odgs/splat/loss.h"
#include "odgs/splat/rasterizer.h"

namespace odgs::splat {

// T * Exp(xi) as used by the rasterizer's pose gradient: rotation R Exp(phi), centre
// c + R rho (a first-order retraction of SE(3), exact for the gradient's perturbation).
Pose retract_pose(const Pose& T_wc, const std::array<double, 6>& xi);

struct PoseRefineOptions {
  int iterations = 25;
  float lr_rotation = 5e-4f;     // Adam rate, radians per iteration
  float lr_translation = 1e-3f;  // Adam rate, metres per iteration (times `length_scale` below)
  float length_scale = 1.0f;     // the scene's length unit (the mapper passes its extent)
  int downscale = 2;             // refine on an image reduced by this integer factor (ERP / pinhole)
  LossOptions loss;              // photometric loss (uniform pixels)
  void check() const;            // throws InputError naming the field
};

struct PoseRefineResult {
  int iterations = 0;
  double initial_loss = 0, final_loss = 0;  // at full resolution when the refinement ran reduced
  bool accepted = false;                    // final loss below the initial one at full resolution (else T_init returned)
  double rotation_change_deg = 0, translation_change = 0;
};

// Refines T_init so that the render of `model` matches `rgb` (float RGB of `camera`).
// `render` supplies near, background, dilation, threads. Returns T_init unchanged when the
// loss did not improve.
Pose refine_pose(Rasterizer& rasterizer, const GaussianModel& model, const RenderOptions& render,
                 const CameraModel& camera, const std::vector<float>& rgb, const Pose& T_init,
                 const PoseRefineOptions& options, PoseRefineResult* result = nullptr);

// Adam on a 6-vector (the mapper keeps one per training view).
struct PoseAdam {
  std::array<double, 6> m{}, v{};
  int t = 0;
  // Returns the step xi to retract with: -lr * m_hat / (sqrt(v_hat) + eps), rotation rate
  // for phi (last three), translation rate for rho (first three).
  std::array<double, 6> step(const std::array<double, 6>& dL_dxi, double lr_translation, double lr_rotation);
};

}  // namespace odgs::splat
