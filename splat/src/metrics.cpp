#include "odgs/splat/metrics.h"

#include <algorithm>
#include <cmath>

#include "odgs/capture/conventions.h"
#include "odgs/splat/loss.h"

namespace odgs::splat {

namespace {

float clamp01(float v) { return std::min(1.0f, std::max(0.0f, v)); }

double psnr_of_mse(double m) { return m <= 1e-10 ? 100.0 : 10.0 * std::log10(1.0 / m); }

}  // namespace

double mse(const float* a, const float* b, int width, int height) {
  const std::size_t n = static_cast<std::size_t>(width) * height * 3;
  double s = 0.0;
  for (std::size_t i = 0; i < n; ++i) {
    const double d = clamp01(a[i]) - clamp01(b[i]);
    s += d * d;
  }
  return n ? s / static_cast<double>(n) : 0.0;
}

double psnr(const float* a, const float* b, int width, int height) { return psnr_of_mse(mse(a, b, width, height)); }

double ssim_metric(const float* a, const float* b, int width, int height) {
  const std::size_t n = static_cast<std::size_t>(width) * height * 3;
  std::vector<float> ca(a, a + n), cb(b, b + n);
  for (auto& v : ca) v = clamp01(v);
  for (auto& v : cb) v = clamp01(v);
  return ssim(ca.data(), cb.data(), width, height, nullptr, nullptr);
}

double ws_psnr(const float* a, const float* b, int width, int height) {
  double s = 0.0, wsum = 0.0;
  for (int y = 0; y < height; ++y) {
    const double w = std::cos((y + 0.5 - height / 2.0) * kPi<double> / height);
    double row = 0.0;
    for (int i = 0; i < width * 3; ++i) {
      const std::size_t k = static_cast<std::size_t>(y) * width * 3 + i;
      const double d = clamp01(a[k]) - clamp01(b[k]);
      row += d * d;
    }
    s += w * row;
    wsum += w * width * 3;
  }
  return psnr_of_mse(wsum > 0 ? s / wsum : 0.0);
}

}  // namespace odgs::splat
