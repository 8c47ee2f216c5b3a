// The Rasterizer interface over a DeviceEngine (the CUDA backend and its CPU emulation).
#include <stdexcept>
#include <utility>

#include "odgs/splat/raster_engine.h"
#include "odgs/splat/rasterizer.h"
#include "raster/raster_device.h"

namespace odgs::splat {

namespace {

class DeviceRasterizer final : public Rasterizer {
 public:
  explicit DeviceRasterizer(std::unique_ptr<raster::DeviceEngine> engine) : engine_(std::move(engine)) {}
  std::string name() const override { return engine_->name(); }

  void forward(const GaussianModel& model, const CameraModel& camera, const Pose& T_wc, const RenderOptions& options,
               RenderOutput* out) override {
    options.check();
    raster::CameraParams<float> cam = make_camera_params<float>(camera, T_wc);
    configure_camera(options, &cam);
    swap_image_buffers(out, &tmp_);
    // The resident model is uploaded by the first forward after keep_resident and reused after.
    const bool reuse = &model == resident_ && resident_uploaded_;
    resident_uploaded_ = false;  // until this forward has put `model` on the device
    engine_->forward(view_of(model), cam, options, &tmp_, reuse);
    resident_uploaded_ = &model == resident_;
    swap_image_buffers(out, &tmp_);
    out->width = tmp_.width, out->height = tmp_.height;
    out->stats = tmp_.stats;
  }

  void keep_resident(const GaussianModel* model) override {
    resident_ = model;
    resident_uploaded_ = false;
  }

  void backward(const GaussianModel& model, const ImageGradients& dL, GaussianGradients* grads) override {
    swap_gradient_buffers(grads, &g_);  // the caller's capacity into the engine
    engine_->backward(view_of(model), dL.dL_drgb, dL.dL_dalpha, dL.dL_ddepth, dL.dL_ddepth_sq, &g_);
    swap_gradient_buffers(grads, &g_);
  }

 private:
  std::unique_ptr<raster::DeviceEngine> engine_;
  RasterOutputT<float> tmp_;
  RasterGradsT<float> g_;
  const GaussianModel* resident_ = nullptr;  // keep_resident's model
  bool resident_uploaded_ = false;           // the device's copy of the model is resident_'s
};

}  // namespace

std::unique_ptr<Rasterizer> make_emulated_cuda_rasterizer() {
  return std::make_unique<DeviceRasterizer>(raster::make_emulated_device_engine());
}

std::unique_ptr<Rasterizer> make_cuda_rasterizer() {
  return std::make_unique<DeviceRasterizer>(raster::make_cuda_device_engine());
}

}  // namespace odgs::splat
