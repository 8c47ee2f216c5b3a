// make_cpu_rasterizer(): the Rasterizer interface over RasterEngine<float>.
#include <stdexcept>
#include <utility>

#include "odgs/splat/raster_engine.h"
#include "odgs/splat/rasterizer.h"

namespace odgs::splat {

void GaussianGradients::resize_zero(std::size_t n) {
  mean.assign(3 * n, 0.0f);
  log_scale.assign(3 * n, 0.0f);
  quat.assign(4 * n, 0.0f);
  opacity.assign(n, 0.0f);
  sh.assign(static_cast<std::size_t>(kShFloats) * n, 0.0f);
  mean2d_px.assign(2 * n, 0.0f);
}

std::vector<float>& GaussianGradients::buffer(Param p) {
  switch (p) {
    case Param::kMean: return mean;
    case Param::kLogScale: return log_scale;
    case Param::kQuat: return quat;
    case Param::kOpacity: return opacity;
    case Param::kSh: return sh;
    default: break;
  }
  throw std::out_of_range("GaussianGradients::buffer: bad parameter family");
}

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
    engine_.backward(view_of(model), dL.dL_drgb, dL.dL_dalpha, dL.dL_ddepth, &g_);
    std::swap(grads->mean, g_.mean), std::swap(grads->log_scale, g_.log_scale), std::swap(grads->quat, g_.quat);
    std::swap(grads->opacity, g_.opacity), std::swap(grads->sh, g_.sh), std::swap(grads->mean2d_px, g_.mean2d_px);
  }

 private:
  void swap_in(RenderOutput* o) {
    std::swap(o->rgb, tmp_.rgb), std::swap(o->alpha, tmp_.alpha), std::swap(o->depth, tmp_.depth);
    std::swap(o->n_contrib, tmp_.n_contrib), std::swap(o->radius_px, tmp_.radius_px);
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

std::vector<float> normalised_depth(const RenderOutput& out, float min_alpha) {
  std::vector<float> d(out.depth.size(), 0.0f);
  for (std::size_t i = 0; i < d.size() && i < out.alpha.size(); ++i)
    if (out.alpha[i] >= min_alpha) d[i] = out.depth[i] / out.alpha[i];
  return d;
}

}  // namespace odgs::splat
