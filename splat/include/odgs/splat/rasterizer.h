#pragma once
// Rasterizer contract shared by every backend (CPU now, CUDA later): forward renders a
// GaussianModel through a camera model at a pose; backward turns image gradients into
// parameter gradients using state kept from the last forward.
#include <array>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "odgs/capture/camera_model.h"
#include "odgs/capture/pose.h"
#include "odgs/splat/gaussian_model.h"

namespace odgs::splat {

// Which blend kernel the float CPU rasterizer uses. kAuto = the best the CPU supports
// (AVX-512, else AVX2, else scalar). The SIMD kernels use a polynomial exp and differ
// from the scalar kernel by ~1e-6 relative; each kernel alone is deterministic and
// bit-identical for any thread count. (Added by the rasterizer helper; additive.)
enum class BlendKernel { kAuto = 0, kScalar, kAvx2, kAvx512 };

struct RenderOptions {
  float near = 0.2f;                        // cull Gaussians with radial distance r <= near (pinhole: z <= near)
  std::array<float, 3> background{0, 0, 0};  // RGB in [0, 1]
  int threads = 0;                          // 0 = hardware concurrency; results identical for any value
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
  BlendKernel kernel = BlendKernel::kAuto;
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
  // Pinhole views: Gaussians whose footprint surely misses the image are dropped before their
  // covariance is projected (a conservative bound; the image is the same either way). False
  // only for tests and A/B benchmarks.
  bool pinhole_early_cull = true;
  // The cos(latitude) clamp is the constant raster::kMinCosLat (projection.h).
  void check() const;  // throws std::invalid_argument naming the field
};

// Dilation (pixels^2 of `render`) that matches a 0.3 px^2 dilation at the angular pixel
// size of a `trained` camera, compared at the image centre (ERP: W/2pi px per radian,
// pinhole: f px per radian); never below `base` (rendering coarser keeps the usual filter).
float matched_dilation(const CameraModel& trained, const CameraModel& render, float base = 0.3f);

struct RenderStats {
  std::size_t visible = 0;            // Gaussians that touched at least one tile
  std::size_t culled_near = 0;        // r <= near
  std::size_t culled_nonfinite = 0;   // a NaN/Inf parameter
  std::size_t culled_degenerate = 0;  // det <= 0 and similar
  std::size_t pole_clamped = 0;       // cos(lat) clamped near the poles
  std::size_t tile_capped = 0;        // tile count hit the per-Gaussian cap
  std::uint64_t pairs_evaluated = 0;  // Gaussian-pixel evaluations in the blend
};

struct RenderOutput {
  int width = 0, height = 0;
  std::vector<float> rgb;        // H*W*3, row-major, RGB in [0, 1] (background included)
  std::vector<float> alpha;      // H*W accumulated opacity
  std::vector<float> depth;      // H*W expected radial depth, sum_i w_i r_i (not divided by alpha)
  // H*W median radial depth (RenderOptions::render_median_depth, else empty): the depth of the
  // Gaussian whose blend takes the pixel's transmittance below 0.5, i.e. the first surface
  // that makes the ray more opaque than not; 0 where alpha never exceeds 0.5. Unlike the
  // expected depth it never mixes a semi-transparent front layer with the surface behind.
  std::vector<float> median_depth;
  std::vector<float> depth_sq;  // H*W sum_i w_i r_i^2 (RenderOptions::render_depth_sq, else empty)
  std::vector<std::int32_t> n_contrib;  // H*W number of Gaussians blended
  // Per Gaussian (size N): screen radius in pixels (0 = not visible), latitude of the
  // mean in this camera (radians, 0 for pinhole), visibility flag.
  std::vector<float> radius_px;
  // The same footprint on the view sphere: for ERP the radius with the sec(latitude) stretch
  // of u divided out (pixels at the equator's scale, i.e. an angle), equal to radius_px for
  // pinhole. Screen-size pruning compares this one: in ERP pixels a small Gaussian near a
  // pole looks sec(lat) times wider than it is (5.8x at -80 deg, the floor below the camera).
  std::vector<float> radius_sphere_px;
  std::vector<float> latitude;
  std::vector<std::uint8_t> visible;
  RenderStats stats;
};

// dL/d(image). Null pointers mean "no loss on that output".
struct ImageGradients {
  const float* dL_drgb = nullptr;    // H*W*3
  const float* dL_dalpha = nullptr;  // H*W
  const float* dL_ddepth = nullptr;  // H*W
  const float* dL_ddepth_sq = nullptr;  // H*W (forward with render_depth_sq)
};

// Same layout as GaussianModel, plus the screen-space mean gradient for densification and
// the photometric gradient of the camera pose.
struct GaussianGradients {
  std::vector<float> mean, log_scale, quat, opacity, sh;
  std::vector<float> mean2d_px;  // 2N: dL/d(u, v) in pixel units
  // dL/dxi for the right perturbation of the camera-to-world pose of the last forward,
  // T_wc' = T_wc Exp(xi), xi = (rho, phi): rho the translation, phi the rotation vector, both
  // in the camera frame (R_wc' = R_wc Exp(phi), c' = c + R_wc rho). Deterministic
  // (fixed-order double sums) for any thread count. docs/rasterizer.md "Pose gradient".
  std::array<double, 6> pose{};
  void resize_zero(std::size_t n);
  std::vector<float>& buffer(Param p);
};

class Rasterizer {
 public:
  virtual ~Rasterizer() = default;
  virtual std::string name() const = 0;
  virtual void forward(const GaussianModel& model, const CameraModel& camera, const Pose& T_wc,
                       const RenderOptions& options, RenderOutput* out) = 0;
  // Gradients of the loss for the model/camera/pose of the last forward call. Overwrites `grads`.
  virtual void backward(const GaussianModel& model, const ImageGradients& dL_dimage, GaussianGradients* grads) = 0;
};

// CPU rasterizer (splat/src/raster/): exact ODGS ERP + pinhole EWA, forward and backward,
// seam wrap, multithreaded and bit-identical for any thread count (docs/rasterizer.md).
std::unique_ptr<Rasterizer> make_cpu_rasterizer();

// Backend by name: "cpu", or "auto" = the best backend built (today the CPU one; a CUDA
// backend will come first once it is built). Any other name throws odgs::InputError
// listing the valid names.
std::unique_ptr<Rasterizer> make_rasterizer(const std::string& name);
// Names of the backends built into this binary, best first (without "auto").
std::vector<std::string> rasterizer_backends();

// Normalised (expected) radial depth depth / alpha per pixel; 0 where alpha < min_alpha.
// (Added by the rasterizer helper; additive.)
std::vector<float> normalised_depth(const RenderOutput& out, float min_alpha = 1e-3f);

// Which per-pixel depth a navigation output reports.
enum class DepthStatistic {
  kExpected,  // depth / alpha: the blend-weighted mean depth
  kMedian,    // median_depth: where transmittance crosses 0.5
};
const char* to_string(DepthStatistic s);  // "expected", "median"
// What navigation outputs (odgs render / serve, the node's report "depth", odgs eval depth)
// use unless told otherwise: the statistic with the lower error on the node's maps (README,
// "Map geometry").
constexpr DepthStatistic kNavigationDepth = DepthStatistic::kMedian;
// "expected" or "median"; otherwise odgs::InputError naming `what` (the flag or field).
DepthStatistic parse_depth_statistic(const std::string& text, const std::string& what);
// RenderOptions that produce what `statistic` needs (render_depth / render_median_depth).
void request_depth(DepthStatistic statistic, RenderOptions* options);
// Per-pixel depth of `statistic`, 0 where alpha < min_alpha or the statistic is undefined
// (median: alpha never crossed 0.5). Throws std::invalid_argument when the render lacks
// the buffer the statistic needs.
std::vector<float> view_depth(const RenderOutput& out, DepthStatistic statistic, float min_alpha);

}  // namespace odgs::splat
