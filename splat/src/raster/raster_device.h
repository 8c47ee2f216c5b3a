#pragma once
// The CUDA backend behind the Rasterizer contract (issue 15): a DeviceEngine runs
// raster_device_pipeline.h's program on an executor, either the GPU (raster_cuda.cu, built
// with -DODGS_CUDA=ON|AUTO and a toolkit) or the CPU, serially ("cuda-emulated": the same
// program without a GPU, for tests and diagnosis; far slower than the CPU backend). Plain
// types only (no Eigen): nvcc compiles the CUDA side.
#include <memory>
#include <string>

#include "odgs/splat/projection.h"
#include "odgs/splat/raster_types.h"

namespace odgs::splat::raster {

class DeviceEngine {
 public:
  virtual ~DeviceEngine() = default;
  virtual std::string name() const = 0;
  // `cam` carries the render options' dilation and reference filter already
  // (configure_camera in raster_engine.h). reuse_model: `g` is the model the last forward
  // uploaded, unchanged since (Rasterizer::keep_resident): it is not uploaded again.
  virtual void forward(const GaussianSet<float>& g, const CameraParams<float>& cam, const RenderOptions& options,
                       RasterOutputT<float>* out, bool reuse_model = false) = 0;
  virtual void backward(const GaussianSet<float>& g, const float* dL_drgb, const float* dL_dalpha, const float* dL_ddepth,
                        const float* dL_ddepth_sq, RasterGradsT<float>* grads) = 0;
};

// The program on the CPU, serially (raster_device_host.cpp).
std::unique_ptr<DeviceEngine> make_emulated_device_engine();

// The GPU (raster_cuda.cu when built, otherwise raster_device_host.cpp's stand-ins).
bool cuda_backend_built();
// Empty when a CUDA device can be used; otherwise why not (not built, no device, driver
// error), in words for an error message. `device` gets the device's name when usable.
std::string cuda_unavailable_reason(std::string* device = nullptr);
// Throws std::runtime_error with cuda_unavailable_reason() when there is no usable device.
std::unique_ptr<DeviceEngine> make_cuda_device_engine();

}  // namespace odgs::splat::raster
