#pragma once
// A view's per-pixel photometric error, mean |render - target| over RGB, as a summed-area
// table: the mean error in any pixel box in O(1). The screen-size rule's error gate
// (DensifyOptions::screen_error_ratio) reads it around every Gaussian that is large on screen.
#include <vector>

namespace odgs::splat {

class PixelErrorTable {
 public:
  // render, target: H*W*3 row-major RGB. Throws std::invalid_argument for an empty image.
  void build(const float* render, const float* target, int width, int height);
  int width() const { return w_; }
  int height() const { return h_; }
  double view_mean() const;
  // Mean error over the pixels whose index lies within [u - half, u + half] x [v - half,
  // v + half] (pixel k covers [k, k + 1)): clipped at the top and bottom rows; across the
  // left / right edge when wrap_u (ERP longitude), else clipped. A box wider than the image
  // takes whole rows. The pixel under (u, v) when half is 0; 0 for a box outside the image.
  double box_mean(double u, double v, double half, bool wrap_u) const;

 private:
  double rect_sum(int x0, int x1, int y0, int y1) const;  // inclusive, inside the image
  int w_ = 0, h_ = 0;
  std::vector<double> sat_;  // (h + 1) x (w + 1): sat_[y * (w + 1) + x] = sum over rows < y, columns < x
};

}  // namespace odgs::splat
