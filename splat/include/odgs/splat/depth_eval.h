#pragma once
// Geometry accuracy of a map: its rendered range against ray-cast range images (the logs'
// depth/), the figure a navigation stack re-rendering the map depends on.
//
// Per pixel: expected range = RenderOutput::depth / alpha (alpha >= min_alpha, else the ray
// is empty and not counted) times `scale` (map units -> metres), relative error
// |r - r_gt| / r_gt where the ray hit something (r_gt > 0). Errors are kept per pixel with
// the pixel's latitude (ERP row) and ground-truth range, so any split can be summarised.
// Used by the mapping node's report and by `odgs eval depth`.
#include <array>
#include <cstddef>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "odgs/splat/rasterizer.h"

namespace odgs::splat {

struct DepthErrorSummary {
  std::size_t pixels = 0;
  double median = 0.0, p90 = 0.0;  // relative errors (0.05 = 5 %); NaN when pixels == 0
};

// Latitude bands of the ERP sphere (degrees, camera frame).
enum class LatBand : int { kBelow60 = 0, kBelow30to60, kEquator30, kAbove30to60, kAbove60, kCount };
const char* to_string(LatBand b);  // "below_60", "below_30_60", "equator_30", "above_30_60", "above_60"

struct DepthErrorReport {
  DepthErrorSummary all;
  DepthErrorSummary below_30;  // lat < -30 deg: the floor around a ground robot
  std::array<DepthErrorSummary, static_cast<int>(LatBand::kCount)> bands;
  DepthErrorSummary near, far;  // ground-truth range < near_far_split_m, >= it
  double near_far_split_m = 2.0;
  std::size_t frames = 0;
  std::size_t empty_rays = 0;   // rays that hit something but the map left below min_alpha
};

class DepthErrorAccumulator {
 public:
  explicit DepthErrorAccumulator(float min_alpha = 0.5f, double near_far_split_m = 2.0);
  // One ERP render against a CV_32F range image of the same size (metres, 0 = no hit).
  // Throws std::invalid_argument on a size or type mismatch.
  void add(const RenderOutput& render, const cv::Mat& range_m, double scale);
  DepthErrorReport report() const;

 private:
  float min_alpha_;
  double split_;
  std::vector<float> error_, range_;
  std::vector<std::int8_t> band_;  // LatBand
  std::size_t frames_ = 0, empty_ = 0;
};

}  // namespace odgs::splat
