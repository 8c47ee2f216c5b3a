#pragma once
// Depth-distortion regulariser (2DGS / Mip-NeRF 360 style, squared form): a ray whose
// blend weights w_i spread over several depths r_i pays for it. For one pixel
//   sum_{i,j} w_i w_j (r_i - r_j)^2 = 2 (A M2 - M1^2),   A = sum w_i, M1 = sum w_i r_i,
//   M2 = sum w_i r_i^2,
// a function of three blended channels (alpha, depth, depth_sq of RenderOutput), so the
// rasterizer's backward needs only their image gradients. Made scale free by the squared
// mean range mu = M1 / A of the same ray (a map in other units pays the same):
//   l = (A M2 - M1^2) A^2 / M1^2 = A^2 sigma^2 / mu^2,
// sigma^2 = M2 / A - mu^2 the weighted range variance: 0 for a ray that meets one thin
// surface, about alpha_front alpha_back (delta / mu)^2 for two layers delta apart.
#include <cstddef>

namespace odgs::splat {

// Pixels whose alpha is below this are skipped (their mean range is not defined).
constexpr double kDistortionMinAlpha = 0.01;

// l and its partial derivatives for one pixel; returns 0 (and zero gradients) where
// A < kDistortionMinAlpha or M1 <= 0.
template <typename T>
T depth_distortion_pixel(T A, T M1, T M2, T* dl_dA, T* dl_dM1, T* dl_dM2) {
  if (!(A >= T(kDistortionMinAlpha)) || !(M1 > T(0))) {
    *dl_dA = *dl_dM1 = *dl_dM2 = T(0);
    return T(0);
  }
  // l = A^2 v, v = A M2 / M1^2 - 1 the relative variance sigma^2 / mu^2. (The A^2 is the
  // w_i w_j of the pairwise form; A^1 and A^0 were measured worse: README, "Depth distortion".)
  const T inv_m1 = T(1) / M1, r = M2 * inv_m1 * inv_m1, v = A * r - T(1), a2 = A * A;
  *dl_dA = T(2) * A * v + a2 * r;
  *dl_dM1 = T(-2) * a2 * A * r * inv_m1;
  *dl_dM2 = a2 * A * inv_m1 * inv_m1;
  return a2 * v;
}

struct DepthDistortionValue {
  double loss = 0.0;          // weight x mean of l over every pixel
  double mean_rel_var = 0.0;  // mean of sigma^2 / mu^2 over the pixels used (unweighted)
  std::size_t used = 0;       // pixels with alpha >= kDistortionMinAlpha
};

// The regulariser over an image (num_pixels each: alpha, depth = M1, depth_sq = M2):
// weight x mean over all pixels of l. Its gradients are ADDED to dL_dalpha, dL_ddepth and
// dL_ddepth_sq (the caller zeroes them); weight 0 computes the statistics only.
DepthDistortionValue depth_distortion_loss(const float* alpha, const float* depth, const float* depth_sq,
                                           std::size_t num_pixels, float weight, float* dL_dalpha, float* dL_ddepth,
                                           float* dL_ddepth_sq);

}  // namespace odgs::splat
