#pragma once
// The CPU rasterizer engine, templated on the scalar: RasterEngine<float> is what
// make_cpu_rasterizer() wraps (with SIMD blend kernels), RasterEngine<double> is the
// scalar double-precision path used by the finite-difference tests. Both share every
// line of the projection (projection.h), binning, sorting and blending logic.
//
// Pipeline of forward(): per-Gaussian projection + SH colour -> per-axis 3-sigma
// extents -> tile ranges (16x16 tiles; ERP columns wrap around the seam) -> per-tile
// lists sorted by (radial depth, index) -> front-to-back blend per tile. backward()
// replays each pixel back to front (3DGS), writes every (tile, Gaussian) gradient into its
// own slot, and reduces the slots of each Gaussian in a fixed order, so results are
// bit-identical for any thread count.
#include <array>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <vector>

#include "odgs/splat/projection.h"
#include "odgs/splat/raster_types.h"
#include "odgs/splat/rasterizer.h"

namespace odgs::splat {

GaussianSet<float> view_of(const GaussianModel& model);

// Camera + pose in rasterizer form (world->camera rotation etc.).
template <typename T>
raster::CameraParams<T> make_camera_params(const CameraModel& camera, const Pose& T_wc);
// The render options' part of the camera: its dilation and, for pinhole evaluation renders,
// the reference ERP filter (RenderOptions::ref_erp_width). Every backend's forward applies it.
template <typename T>
void configure_camera(const RenderOptions& options, raster::CameraParams<T>* cam);

// Swap the image buffers of a Rasterizer's output with an engine's (backends render into
// the caller's vectors this way, reusing their capacity), and the gradient buffers likewise.
void swap_image_buffers(RenderOutput* out, RasterOutputT<float>* engine_out);
void swap_gradient_buffers(GaussianGradients* grads, RasterGradsT<float>* engine_grads);

const char* to_string(BlendKernel k);
// The kernel that kAuto resolves to on this CPU.
BlendKernel best_blend_kernel();

// Profiling of the last forward / backward (only when set_profiling(true); zero
// otherwise). Stage times are CPU milliseconds of the calling thread (with
// threads = 1 that is the whole stage, independent of machine load); kernel times are the
// CPU time spent inside the blend kernels summed over all threads (gather and sort
// excluded), for the benchmark's kernel pairs/s figure.
struct StageTimes {
  double project_ms = 0, bin_ms = 0, sort_blend_ms = 0;           // forward
  double replay_ms = 0, reduce_ms = 0;                            // backward
  double kernel_fwd_thread_ms = 0, kernel_bwd_thread_ms = 0;      // inside the kernels
  std::uint64_t pairs_bwd = 0;                                    // evaluations in the backward kernels
};

// One engine serves one caller at a time (it keeps the state of its last forward for the
// backward and owns a worker pool); use one engine per concurrent renderer.
template <typename T>
class RasterEngine {
 public:
  RasterEngine();
  ~RasterEngine();
  RasterEngine(const RasterEngine&) = delete;
  RasterEngine& operator=(const RasterEngine&) = delete;

  // Renders; `out` vectors are resized (capacity reused).
  void forward(const GaussianSet<T>& g, const raster::CameraParams<T>& cam, const RenderOptions& options,
               RasterOutputT<T>* out);
  // Gradients for the last forward (same Gaussians). Null image gradients = no loss on
  // that output (dL_ddepth_sq needs a forward with render_depth_sq). Overwrites `grads`
  // (resized to the model).
  void backward(const GaussianSet<T>& g, const T* dL_drgb, const T* dL_dalpha, const T* dL_ddepth,
                RasterGradsT<T>* grads, const T* dL_ddepth_sq = nullptr);
  // Blend kernel used by the last forward (always kScalar for double).
  BlendKernel kernel_used() const;
  const StageTimes& stage_times() const;
  void set_profiling(bool on);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

extern template class RasterEngine<float>;
extern template class RasterEngine<double>;

}  // namespace odgs::splat
