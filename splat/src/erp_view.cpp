// Pinhole views through an ERP render: see erp_view.h.
#include "odgs/splat/erp_view.h"

#include <opencv2/core.hpp>

#include <algorithm>
#include <cmath>
#include <string>

#include "odgs/capture/error.h"
#include "odgs/capture/conventions.h"
#include "odgs/capture/resample.h"

namespace odgs::splat {

Equirectangular via_erp_camera(const Pinhole& view, double scale) {
  if (!(scale > 0 && scale <= kMaxViaErpScale))
    throw InputError("via-ERP scale must be in (0, " + std::to_string(static_cast<int>(kMaxViaErpScale)) + "], got " +
                     std::to_string(scale));
  const double px_per_rad = scale * std::max(view.fx(), view.fy());
  const double h = std::ceil(kPi<double> * px_per_rad);
  if (!(2 * h <= static_cast<double>(kMaxImageSide)))
    throw InputError("via-ERP scale " + std::to_string(scale) + " of a focal length of " +
                     std::to_string(std::max(view.fx(), view.fy())) + " px needs an ERP image wider than " +
                     std::to_string(kMaxImageSide) + " px: lower the scale");
  const int height = std::max(2, static_cast<int>(h));
  return Equirectangular(2 * height, height);
}

namespace {

// A float buffer of the ERP render as an image (no copy); empty when the buffer is.
cv::Mat as_image(const std::vector<float>& buffer, int width, int height, int channels) {
  if (buffer.empty()) return {};
  return cv::Mat(height, width, CV_32FC(channels), const_cast<float*>(buffer.data()));
}

}  // namespace

std::array<int, 4> erp_window_of_view(const Equirectangular& erp, const Pinhole& view) {
  double u0 = erp.width(), u1 = 0, v0 = erp.height(), v1 = 0;
  auto take = [&](double x, double y) {
    Eigen::Vector2d p;
    if (!erp.project(view.unproject({x, y}), &p)) return;
    u0 = std::min(u0, p.x()), u1 = std::max(u1, p.x()), v0 = std::min(v0, p.y()), v1 = std::max(v1, p.y());
  };
  for (int x = 0; x <= view.width(); ++x) take(x, 0), take(x, view.height());
  for (int y = 0; y <= view.height(); ++y) take(0, y), take(view.width(), y);
  const double margin = 3.0;  // the bicubic colour taps reach 2 pixels out
  int x0 = static_cast<int>(std::floor(u0 - margin)), x1 = static_cast<int>(std::ceil(u1 + margin));
  int y0 = static_cast<int>(std::floor(v0 - margin)), y1 = static_cast<int>(std::ceil(v1 + margin));
  if (y0 <= 0 || y1 >= erp.height() || x0 <= 0 || x1 >= erp.width()) x0 = 0, x1 = erp.width();
  y0 = std::max(y0, 0), y1 = std::min(y1, erp.height());
  return {x0, y0, x1, y1};
}

RenderOutput erp_render_to_pinhole(const RenderOutput& erp, const Pinhole& view) {
  const Equirectangular src(erp.width, erp.height);
  const cv::Mat rgb = as_image(erp.rgb, erp.width, erp.height, 3);
  const cv::Mat alpha = as_image(erp.alpha, erp.width, erp.height, 1);
  const cv::Mat depth = as_image(erp.depth, erp.width, erp.height, 1);
  const cv::Mat depth_sq = as_image(erp.depth_sq, erp.width, erp.height, 1);
  RenderOutput out;
  out.width = view.width();
  out.height = view.height();
  out.stats = erp.stats;
  const std::size_t n = static_cast<std::size_t>(out.width) * out.height;
  auto sized = [n](const std::vector<float>& from, std::size_t per_pixel) {
    return from.empty() ? std::vector<float>() : std::vector<float>(n * per_pixel, 0.0f);
  };
  out.rgb = sized(erp.rgb, 3);
  out.alpha = sized(erp.alpha, 1);
  out.depth = sized(erp.depth, 1);
  out.depth_sq = sized(erp.depth_sq, 1);
  out.median_depth = sized(erp.median_depth, 1);
  for (int j = 0; j < out.height; ++j) {
    for (int i = 0; i < out.width; ++i) {
      Eigen::Vector2d p;
      if (!src.project(view.unproject({i + 0.5, j + 0.5}), &p)) continue;
      const std::size_t k = static_cast<std::size_t>(j) * out.width + i;
      if (!rgb.empty()) {
        // Colour bicubic (sharper than bilinear: +0.2-0.3 dB and +0.01 SSIM on the logs' views,
        // README), clamped against the kernel's overshoot; the rest stays bilinear (no alpha
        // outside [0, 1], no depth sum ringing at an edge).
        float* c = &out.rgb[3 * k];
        sample_erp_bicubic(rgb, p.x(), p.y(), c);
        for (int ch = 0; ch < 3; ++ch) c[ch] = std::clamp(c[ch], 0.0f, 1.0f);
      }
      if (!alpha.empty()) sample_erp_bilinear(alpha, p.x(), p.y(), &out.alpha[k]);
      if (!depth.empty()) sample_erp_bilinear(depth, p.x(), p.y(), &out.depth[k]);
      if (!depth_sq.empty()) sample_erp_bilinear(depth_sq, p.x(), p.y(), &out.depth_sq[k]);
      if (!erp.median_depth.empty()) {
        // Pixel centres at +0.5: the nearest pixel is the floor, u wrapping over the seam.
        const int u = ((static_cast<int>(std::floor(p.x())) % erp.width) + erp.width) % erp.width;
        const int v = std::clamp(static_cast<int>(std::floor(p.y())), 0, erp.height - 1);
        out.median_depth[k] = erp.median_depth[static_cast<std::size_t>(v) * erp.width + u];
      }
    }
  }
  return out;
}

void render_pinhole_via_erp(Rasterizer& rasterizer, const GaussianModel& model, const Pinhole& view, const Pose& T_wc,
                            double scale, const RenderOptions& options, RenderOutput* out) {
  const Equirectangular erp = via_erp_camera(view, scale);
  RenderOptions windowed = options;
  const double fitted = model.fitted_pixels_per_radian > 0 ? model.fitted_pixels_per_radian : pixels_per_radian(view);
  windowed.dilation = matched_dilation(fitted, erp, options.dilation);
  windowed.window = erp_window_of_view(erp, view);
  RenderOutput erp_out;
  rasterizer.forward(model, erp, T_wc, windowed, &erp_out);
  *out = erp_render_to_pinhole(erp_out, view);
}

}  // namespace odgs::splat
