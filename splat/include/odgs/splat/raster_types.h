#pragma once
// The rasterizer contract's plain types: options, statistics, a non-owning view of the
// Gaussians and the raw outputs / gradients of an engine. No Eigen and no capture types, so
// the CUDA backend's translation units (nvcc) include it as they are (issue 15).
#include <array>
#include <cstddef>
#include <cstdint>
#include <vector>

namespace odgs::splat {

// Which blend kernel the float CPU rasterizer uses. kAuto = the best the CPU supports
// (AVX-512, else AVX2, else scalar). The SIMD kernels use a polynomial exp and differ
// from the scalar kernel by ~1e-6 relative; each kernel alone is deterministic and
// bit-identical for any thread count. (Added by the rasterizer helper; additive.)
enum class BlendKernel { kAuto = 0, kScalar, kAvx2, kAvx512 };

struct RenderOptions {
  float near = 0.2f;                        // cull Gaussians with radial distance r <= near (pinhole: z <= near)
  std::array<float, 3> background{0, 0, 0};  // RGB in [0, 1]
  int threads = 0;                          // CPU backend: 0 = hardware concurrency; results identical for any value
  bool render_depth = true;                 // false: depth output left empty (and no depth gradient)
  // Also output median depth (RenderOutput::median_depth). Forward only: it has no gradient.
  bool render_median_depth = false;
  // Also output the second depth moment sum_i w_i r_i^2 (RenderOutput::depth_sq; needs
  // render_depth): with alpha and depth it gives the blend-weighted depth variance along
  // each ray, the depth-distortion regulariser's input (depth_distortion.h).
  bool render_depth_sq = false;
  // --- added by the rasterizer helper (additive) ---
  // Per-Gaussian tile cap as a fraction of the tile grid: a footprint covering more tiles
  // is shrunk about its mean until it fits (counted in RenderStats::tile_capped).
  float max_tile_fraction = 0.5f;
  BlendKernel kernel = BlendKernel::kAuto;  // CPU backend only (the CUDA backend has one kernel)
  // CUDA backend: backward sums every Gaussian's per-pixel gradients in a fixed order
  // (per-tile tree reductions, then the Gaussian's tiles in order), so the same input gives
  // the same gradients bit for bit every run; false: atomicAdd, faster, last bits vary from
  // run to run. The CPU backend is deterministic either way and ignores it.
  bool deterministic_backward = false;
  // Low-pass dilation added to every projected covariance, in pixels^2 (3DGS: 0.3). It is
  // part of what a model learns: rendering at a finer angular resolution than the training
  // images (e.g. 256x256 90-degree views of a model trained on 512x256 ERP) should scale it
  // by (training pixel size / render pixel size)^2, see matched_dilation().
  float dilation = 0.3f;
  // Reference dilation for pinhole renders of a model trained on ERP frames (evaluation and
  // perspective views): when ref_erp_width > 0 every Gaussian gets the low-pass filter that
  // ref_dilation px^2 was in a ref_erp_width-wide ERP training frame at its direction
  // (latitude about ref_up_world), mapped into this camera and floored at `dilation`. This is
  // matched_dilation() per Gaussian: exact away from the view centre and at any latitude.
  // Forward only: backward() refuses a render made with it. Ignored for ERP cameras.
  int ref_erp_width = 0;
  float ref_dilation = 0.3f;
  std::array<double, 3> ref_up_world{0, 0, 1};
  // Pinhole views, and ERP renders with a window: Gaussians whose footprint surely misses the
  // image (the window) are dropped before their covariance is projected (a conservative
  // bound; the image is the same either way). False only for tests and A/B benchmarks.
  bool pinhole_early_cull = true;
  // Pixels [x0, x1) x [y0, y1) to render, {x0, y0, x1, y1}; all zero: the whole image. Tiles
  // wholly outside it get no Gaussians (background, alpha 0 there); the tiles inside render
  // exactly as in the whole image (the same Gaussians in the same order). A view through an
  // ERP render (erp_view.h) renders only the part of the sphere the view sees. The window
  // must lie in the image (the rasterizer checks it against the camera).
  std::array<int, 4> window{0, 0, 0, 0};
  bool has_window() const { return window[0] != 0 || window[1] != 0 || window[2] != 0 || window[3] != 0; }
  // The cos(latitude) clamp is the constant raster::kMinCosLat (projection.h).
  void check() const;  // throws std::invalid_argument naming the field
};

struct RenderStats {
  std::size_t visible = 0;            // Gaussians that touched at least one tile
  std::size_t culled_near = 0;        // r <= near
  std::size_t culled_nonfinite = 0;   // a NaN/Inf parameter
  std::size_t culled_degenerate = 0;  // det <= 0 and similar
  std::size_t pole_clamped = 0;       // cos(lat) clamped near the poles
  std::size_t tile_capped = 0;        // tile count hit the per-Gaussian cap
  std::uint64_t pairs_evaluated = 0;  // Gaussian-pixel evaluations in the blend
};

constexpr int kTileSize = 16;

// Non-owning view of raw Gaussian parameters (same layout as GaussianModel).
template <typename T>
struct GaussianSet {
  std::size_t n = 0;
  const T* mean = nullptr;       // 3n
  const T* log_scale = nullptr;  // 3n
  const T* quat = nullptr;       // 4n, w x y z
  const T* opacity = nullptr;    // n, logit
  const T* sh = nullptr;         // 48n
  int sh_degree = 0;
};
template <typename T>
struct RasterOutputT {
  int width = 0, height = 0;
  std::vector<T> rgb, alpha, depth;
  std::vector<T> median_depth;  // empty unless RenderOptions::render_median_depth
  std::vector<T> depth_sq;      // empty unless RenderOptions::render_depth_sq
  std::vector<std::int32_t> n_contrib;
  std::vector<float> radius_px, radius_sphere_px, latitude;
  std::vector<std::uint8_t> visible;
  RenderStats stats;
};

template <typename T>
struct RasterGradsT {
  std::vector<T> mean, log_scale, quat, opacity, sh, mean2d_px;
  // dL/dxi of the camera pose (GaussianGradients::pose): rho (translation) then phi
  // (rotation), both in the camera frame, T_wc' = T_wc Exp(xi). Double accumulation.
  std::array<double, 6> pose{};
};

}  // namespace odgs::splat
