// The Trainer's per-view exposure (ExposureOptions): the views' gains, their gauge, and the
// gains of views it never trained on. One place for `odgs train` and the incremental mapper.
#include <map>
#include <stdexcept>
#include <string>
#include <vector>

#include "odgs/splat/trainer.h"

namespace odgs::splat {
namespace {

// The view an exposure setter `who` writes: throws for a bad index or a non-finite exposure.
View& exposed_view(std::vector<View>& views, int vi, const Exposure& e, const char* who) {
  if (vi < 0 || static_cast<std::size_t>(vi) >= views.size())
    throw std::out_of_range(std::string("Trainer::") + who + ": bad view index");
  if (!e.is_finite())
    throw std::invalid_argument(std::string("Trainer::") + who + ": non-finite exposure for view " + views[vi].name);
  return views[vi];
}

}  // namespace

void Trainer::set_view_exposure(int vi, const Exposure& exposure) {
  exposed_view(views_, vi, exposure, "set_view_exposure").exposure = exposure;
}

// FitPlan::fit_exposure: the view's gains refitted to this step's render (a proximal step of
// `step` toward the new fit once it has one), relative to the gauge before this fit joins it
// (fit_view regauges after the step).
void Trainer::refit_view_exposure(int vi, float min_alpha, float step, StepResult* r) {
  View& view = views_[vi];
  const std::size_t pixels = static_cast<std::size_t>(view.width()) * view.height();
  auto e = fit_exposure(render_.rgb.data(), render_.alpha.data(), view.rgb.data(), pixels, min_alpha,
                        exposure_min_pixels(pixels));
  if (!e) return;
  if (view.exposure_fit && step < 1.0f)
    for (int c = 0; c < 3; ++c) {
      const float before = view.exposure_fit->log_gain[c];
      e->log_gain[c] = before + step * (e->log_gain[c] - before);
    }
  view.exposure = e->relative_to(mean_exposure_fit());
  view.exposure_fit = *e;
  r->exposure_fitted = true, r->exposure_fit = *e;
}

void Trainer::set_view_exposure_fit(int vi, const Exposure& fit) {
  exposed_view(views_, vi, fit, "set_view_exposure_fit").exposure_fit = fit;
  update_exposure_gauge();
}

// A geometric mean (a mean of log gains): fixing one view instead (the first) left the map's
// overall brightness free, and on a fixed-exposure log every refit followed the map until it
// was 20 % brighter than every frame (README "Per-view exposure").
Exposure Trainer::mean_exposure_fit() const {
  double sum[3] = {};
  int n = 0;
  for (const View& v : views_)
    if (v.exposure_fit) {
      for (int c = 0; c < 3; ++c) sum[c] += v.exposure_fit->log_gain[c];
      ++n;
    }
  Exposure mean;
  if (n > 0)
    for (int c = 0; c < 3; ++c) mean.log_gain[c] = static_cast<float>(sum[c] / n);
  return mean;
}

void Trainer::update_exposure_gauge() {
  const Exposure mean = mean_exposure_fit();
  for (View& v : views_)
    if (v.exposure_fit) v.exposure = v.exposure_fit->relative_to(mean);
}

std::optional<Exposure> Trainer::fit_exposure_at(const CameraModel& camera, const std::vector<float>& rgb,
                                                 const Pose& T_wc, float min_alpha) {
  const std::size_t pixels = static_cast<std::size_t>(camera.width()) * camera.height();
  if (rgb.size() != pixels * 3) throw std::invalid_argument("Trainer::fit_exposure_at: image size differs from the camera");
  if (model_.empty()) return std::nullopt;
  RenderOutput out;
  raster_->forward(model_, camera, T_wc, options_.render, &out);
  const auto e = fit_exposure(out.rgb.data(), out.alpha.data(), rgb.data(), pixels, min_alpha, exposure_min_pixels(pixels));
  if (!e) return std::nullopt;
  return e->relative_to(mean_exposure_fit());
}

void Trainer::fit_evaluation_exposures(std::vector<View>* frames, std::vector<View>* persp) {
  for (View& v : *frames)
    v.exposure = fit_exposure_at(*v.camera, v.rgb, v.T_wc, options_.exposure.min_alpha).value_or(Exposure{});
  // A perspective view is a crop of its ERP frame: the same exposure (a training view never
  // fitted, as in an evaluation without training, is fitted now, once per frame).
  std::map<int, Exposure> of_frame;
  auto exposure_of_frame = [&](int frame) -> Exposure {
    if (const auto it = of_frame.find(frame); it != of_frame.end()) return it->second;
    Exposure e;
    bool found = false;
    for (const View& v : views_)
      if (!found && v.frame == frame && v.is_erp()) {
        e = v.exposure_fit ? v.exposure
                           : fit_exposure_at(*v.camera, v.rgb, v.T_wc, options_.exposure.min_alpha).value_or(Exposure{});
        found = true;
      }
    for (const View& v : *frames)
      if (!found && v.frame == frame && v.is_erp()) e = v.exposure, found = true;
    return of_frame[frame] = e;
  };
  for (View& v : *persp) v.exposure = v.frame >= 0 ? exposure_of_frame(v.frame) : Exposure{};
}

}  // namespace odgs::splat
