#include "odgs/splat/depth_distortion.h"

#include <cmath>

namespace odgs::splat {

DepthDistortionValue depth_distortion_loss(const float* alpha, const float* depth, const float* depth_sq,
                                           std::size_t num_pixels, float weight, float* dL_dalpha, float* dL_ddepth,
                                           float* dL_ddepth_sq) {
  DepthDistortionValue v;
  if (num_pixels == 0) return v;
  // Per-pixel terms in double: A M2 / M1^2 - 1 is a difference of nearly equal numbers on a
  // single surface (float would leave it at the 1e-7 rounding level of M2).
  const double k = double(weight) / double(num_pixels);
  double sum = 0.0, sum_rel = 0.0;
  for (std::size_t i = 0; i < num_pixels; ++i) {
    double gA, g1, g2;
    const double A = alpha[i], M1 = depth[i], M2 = depth_sq[i];
    const double l = depth_distortion_pixel(A, M1, M2, &gA, &g1, &g2);
    if (!(A >= kDistortionMinAlpha) || !(M1 > 0.0)) continue;
    ++v.used;
    sum += l;
    sum_rel += A * M2 / (M1 * M1) - 1.0;
    if (weight > 0.0f) {
      dL_dalpha[i] += static_cast<float>(k * gA);
      dL_ddepth[i] += static_cast<float>(k * g1);
      dL_ddepth_sq[i] += static_cast<float>(k * g2);
    }
  }
  v.loss = k * sum;
  v.mean_rel_var = v.used ? sum_rel / double(v.used) : 0.0;
  return v;
}

}  // namespace odgs::splat
