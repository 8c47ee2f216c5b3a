#include "odgs/splat/pixel_error_table.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace odgs::splat {

void PixelErrorTable::build(const float* render, const float* target, int width, int height) {
  if (width <= 0 || height <= 0) throw std::invalid_argument("PixelErrorTable::build: empty image");
  w_ = width, h_ = height;
  const std::size_t stride = static_cast<std::size_t>(w_) + 1;
  sat_.assign(stride * (static_cast<std::size_t>(h_) + 1), 0.0);
  for (int y = 0; y < h_; ++y) {
    double row = 0.0;
    for (int x = 0; x < w_; ++x) {
      const std::size_t p = (static_cast<std::size_t>(y) * w_ + x) * 3;
      row += (std::fabs(render[p] - target[p]) + std::fabs(render[p + 1] - target[p + 1]) +
              std::fabs(render[p + 2] - target[p + 2])) / 3.0;
      sat_[(y + 1) * stride + x + 1] = sat_[y * stride + x + 1] + row;
    }
  }
}

double PixelErrorTable::view_mean() const {
  if (sat_.empty()) return 0.0;
  return sat_.back() / (static_cast<double>(w_) * h_);
}

double PixelErrorTable::rect_sum(int x0, int x1, int y0, int y1) const {
  const std::size_t s = static_cast<std::size_t>(w_) + 1;
  return sat_[(y1 + 1) * s + x1 + 1] - sat_[y0 * s + x1 + 1] - sat_[(y1 + 1) * s + x0] + sat_[y0 * s + x0];
}

double PixelErrorTable::box_mean(double u, double v, double half, bool wrap_u) const {
  if (sat_.empty() || !std::isfinite(u) || !std::isfinite(v) || !(half >= 0.0)) return 0.0;
  const int y0 = std::max(0, static_cast<int>(std::floor(v - half)));
  const int y1 = std::min(h_ - 1, static_cast<int>(std::floor(v + half)));
  if (y0 > y1) return 0.0;
  const double lo = std::floor(u - half), hi = std::floor(u + half);
  double sum = 0.0;
  long long columns = 0;
  if (wrap_u && hi - lo + 1 >= w_) {
    sum = rect_sum(0, w_ - 1, y0, y1), columns = w_;
  } else if (wrap_u) {
    // Columns lo..hi modulo the width: one range, or two across the seam.
    const int a = static_cast<int>(lo - std::floor(lo / w_) * w_);
    const int count = static_cast<int>(hi - lo) + 1;
    const int first = std::min(count, w_ - a);
    sum = rect_sum(a, a + first - 1, y0, y1);
    if (count > first) sum += rect_sum(0, count - first - 1, y0, y1);
    columns = count;
  } else {
    const int x0 = static_cast<int>(std::max(0.0, lo)), x1 = static_cast<int>(std::min<double>(w_ - 1, hi));
    if (x0 > x1) return 0.0;
    sum = rect_sum(x0, x1, y0, y1), columns = x1 - x0 + 1;
  }
  return sum / (static_cast<double>(columns) * (y1 - y0 + 1));
}

}  // namespace odgs::splat
