#pragma once
// Rasterizer contract shared by every backend (CPU, CUDA): forward renders a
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
#include "odgs/splat/raster_types.h"

namespace odgs::splat {

// Dilation (pixels^2 of `render`) that matches a 0.3 px^2 dilation at the angular pixel
// size of a `trained` camera, compared at the image centre (ERP: W/2pi px per radian,
// pinhole: f px per radian); never below `base` (rendering coarser keeps the usual filter).
float matched_dilation(const CameraModel& trained, const CameraModel& render, float base = 0.3f);
// The same against a pixel density (GaussianModel::fitted_pixels_per_radian); `base` when it
// is unknown (<= 0).
float matched_dilation(double trained_pixels_per_radian, const CameraModel& render, float base = 0.3f);
// What matched_dilation compares: W / 2 pi for ERP, sqrt(fx fy) for pinhole.
double pixels_per_radian(const CameraModel& camera);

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
  // A promise that `model` stays unchanged until the next keep_resident call (nullptr ends
  // it): a device backend then uploads it on its next forward and renders it from device
  // memory afterwards instead of copying it every call (a render service, benchmarks; a
  // model of the same address and size changed meanwhile would render stale). Forwards of
  // other models upload as usual. The CPU backend reads the model in place and ignores it.
  virtual void keep_resident(const GaussianModel* model) { (void)model; }
};

// keep_resident(&model) for a scope, keep_resident(nullptr) at its end (exceptions included).
class ResidentModelScope {
 public:
  ResidentModelScope(Rasterizer& rasterizer, const GaussianModel& model) : rasterizer_(rasterizer) {
    rasterizer_.keep_resident(&model);
  }
  ~ResidentModelScope() { rasterizer_.keep_resident(nullptr); }
  ResidentModelScope(const ResidentModelScope&) = delete;
  ResidentModelScope& operator=(const ResidentModelScope&) = delete;

 private:
  Rasterizer& rasterizer_;
};

// CPU rasterizer (splat/src/raster/): exact ODGS ERP + pinhole EWA, forward and backward,
// seam wrap, multithreaded and bit-identical for any thread count (docs/rasterizer.md).
std::unique_ptr<Rasterizer> make_cpu_rasterizer();

// The CUDA backend (splat/src/cuda/, issue 15): the same projection, binning and blend code
// as the CPU backend, run as kernels. Throws std::runtime_error saying why when it is not
// built or no CUDA device answers. Gradients are accumulated with atomics (their last bits
// vary from run to run) unless RenderOptions::deterministic_backward asks for fixed-order
// sums; the CPU backend is bit-deterministic either way.
std::unique_ptr<Rasterizer> make_cuda_rasterizer();
// The CUDA backend's program run serially on the CPU (no GPU needed): what the tests check
// against the CPU backend on machines without a GPU. Slow; deterministic.
std::unique_ptr<Rasterizer> make_emulated_cuda_rasterizer();
// Empty when the CUDA backend is built and a device answers; otherwise why not, in words
// (not built / no device / driver error). `device` gets the device's name when usable.
std::string cuda_unavailable_reason(std::string* device = nullptr);

// Backend by name: "cpu", "cuda", "cuda-emulated", or "auto" = CUDA when it is built and a
// device answers (said once on stderr), otherwise the CPU. "cuda" without a device, or in a
// build without it, and any other name throw odgs::InputError saying why / listing the names.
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
