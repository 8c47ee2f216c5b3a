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
    swap_image_buffers(out, &tmp_);
    engine_.forward(view_of(model), make_camera_params<float>(camera, T_wc), options, &tmp_);
    swap_image_buffers(out, &tmp_);
    out->width = tmp_.width, out->height = tmp_.height;
    out->stats = tmp_.stats;
    last_size_ = model.size();
  }

  void backward(const GaussianModel& model, const ImageGradients& dL, GaussianGradients* grads) override {
    if (model.size() != last_size_)
      throw std::invalid_argument("CpuRasterizer::backward: model size differs from the last forward");
    swap_gradient_buffers(grads, &g_);
    engine_.backward(view_of(model), dL.dL_drgb, dL.dL_dalpha, dL.dL_ddepth, &g_, dL.dL_ddepth_sq);
    swap_gradient_buffers(grads, &g_);
  }

 private:
  RasterEngine<float> engine_;
  RasterOutputT<float> tmp_;
  RasterGradsT<float> g_;
  std::size_t last_size_ = 0;
};

}  // namespace

std::unique_ptr<Rasterizer> make_cpu_rasterizer() { return std::make_unique<CpuRasterizer>(); }

void swap_image_buffers(RenderOutput* o, RasterOutputT<float>* t) {
  std::swap(o->rgb, t->rgb), std::swap(o->alpha, t->alpha), std::swap(o->depth, t->depth);
  std::swap(o->median_depth, t->median_depth), std::swap(o->depth_sq, t->depth_sq);
  std::swap(o->n_contrib, t->n_contrib), std::swap(o->radius_px, t->radius_px);
  std::swap(o->radius_sphere_px, t->radius_sphere_px);
  std::swap(o->latitude, t->latitude), std::swap(o->visible, t->visible);
}

void swap_gradient_buffers(GaussianGradients* g, RasterGradsT<float>* t) {
  std::swap(g->mean, t->mean), std::swap(g->log_scale, t->log_scale), std::swap(g->quat, t->quat);
  std::swap(g->opacity, t->opacity), std::swap(g->sh, t->sh), std::swap(g->mean2d_px, t->mean2d_px);
  g->pose = t->pose;
}

}  // namespace odgs::splat
