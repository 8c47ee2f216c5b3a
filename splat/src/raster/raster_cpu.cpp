// make_cpu_rasterizer(): the Rasterizer interface over RasterEngine<float>.
#include <stdexcept>
#include <utility>

#include "odgs/splat/raster_engine.h"
#include "odgs/splat/rasterizer.h"

namespace odgs::splat {

namespace {

class CpuRasterizer final : public Rasterizer {
 public:
  std::string name() const override { return std::string("cpu-") + to_string(engine_.kernel_used()); }

  void forward(const GaussianModel& model, const CameraModel& camera, const Pose& T_wc, const RenderOptions& options,
               RenderOutput* out) override {
    // Swap the caller's buffers in and out so their capacity is reused (no copies).
    swap_in(out);
    engine_.forward(view_of(model), make_camera_params<float>(camera, T_wc), options, &tmp_);
    swap_out(out);
    out->width = tmp_.width, out->height = tmp_.height;
    out->stats = tmp_.stats;
    last_size_ = model.size();
  }

  void backward(const GaussianModel& model, const ImageGradients& dL, GaussianGradients* grads) override {
    if (model.size() != last_size_)
      throw std::invalid_argument("CpuRasterizer::backward: model size differs from the last forward");
    std::swap(grads->mean, g_.mean), std::swap(grads->log_scale, g_.log_scale), std::swap(grads->quat, g_.quat);
    std::swap(grads->opacity, g_.opacity), std::swap(grads->sh, g_.sh), std::swap(grads->mean2d_px, g_.mean2d_px);
    engine_.backward(view_of(model), dL.dL_drgb, dL.dL_dalpha, dL.dL_ddepth, &g_, dL.dL_ddepth_sq);
    grads->pose = g_.pose;
    std::swap(grads->mean, g_.mean), std::swap(grads->log_scale, g_.log_scale), std::swap(grads->quat, g_.quat);
    std::swap(grads->opacity, g_.opacity), std::swap(grads->sh, g_.sh), std::swap(grads->mean2d_px, g_.mean2d_px);
  }

 private:
  void swap_in(RenderOutput* o) {
    std::swap(o->rgb, tmp_.rgb), std::swap(o->alpha, tmp_.alpha), std::swap(o->depth, tmp_.depth);
    std::swap(o->median_depth, tmp_.median_depth), std::swap(o->depth_sq, tmp_.depth_sq);
    std::swap(o->n_contrib, tmp_.n_contrib), std::swap(o->radius_px, tmp_.radius_px);
    std::swap(o->radius_sphere_px, tmp_.radius_sphere_px);
    std::swap(o->latitude, tmp_.latitude), std::swap(o->visible, tmp_.visible);
  }
  void swap_out(RenderOutput* o) { swap_in(o); }

  RasterEngine<float> engine_;
  RasterOutputT<float> tmp_;
  RasterGradsT<float> g_;
  std::size_t last_size_ = 0;
};

}  // namespace

std::unique_ptr<Rasterizer> make_cpu_rasterizer() { return std::make_unique<CpuRasterizer>(); }

}  // namespace odgs::splat
