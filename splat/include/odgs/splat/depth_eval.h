#pragma once
// Geometry accuracy of a map: its rendered range against ray-cast range images (the logs'
// depth/), the figure a navigation stack re-rendering the map depends on.
//
// Per pixel: the range of the chosen statistic (expected = RenderOutput::depth / alpha,
// median = RenderOutput::median_depth; alpha >= min_alpha, else the ray is empty and not
// counted) times `scale` (map units -> metres), relative error
// |r - r_gt| / r_gt (and its sign) where the ray hit something (r_gt > 0). Errors are kept per pixel with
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
  // Median of the signed error (r - r_gt) / r_gt: negative = the map is too near. A bias as
  // large as the median error says the map is off by a scale, not scattered around the truth.
  double median_signed = 0.0;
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
  // Rays at a depth discontinuity of the ground truth (a 3x3 neighbour, longitude wrapping,
  // has no hit or a range more than kEdgeRangeRatio times larger) and the others: a pixel
  // straddling an occluding edge has no single right range, so its error says little about
  // the map's surfaces.
  DepthErrorSummary edges, surfaces;
  std::vector<DepthErrorSummary> per_frame;  // in the order the frames were added
  std::vector<std::string> frame_labels;     // the label each was added with
  std::size_t frames = 0;
  std::size_t empty_rays = 0;   // rays that hit something but the map left below min_alpha
  DepthStatistic statistic = DepthStatistic::kExpected;
};

constexpr double kEdgeRangeRatio = 1.1;

class DepthErrorAccumulator {
 public:
  explicit DepthErrorAccumulator(float min_alpha = 0.5f, double near_far_split_m = 2.0,
                                 DepthStatistic statistic = DepthStatistic::kExpected);
  // One ERP render against a CV_32F range image of the same size (metres, 0 = no hit).
  // Throws std::invalid_argument on a size or type mismatch or when the render lacks the
  // statistic's buffer (request_depth()). A median-depth ray whose alpha reached min_alpha
  // but never 0.5 counts as empty.
  void add(const RenderOutput& render, const cv::Mat& range_m, double scale, const std::string& label = "");
  DepthErrorReport report() const;
  std::size_t frames() const { return frames_; }

 private:
  float min_alpha_;
  double split_;
  DepthStatistic statistic_;
  std::vector<float> error_, range_;
  std::vector<std::int8_t> band_;  // LatBand
  std::vector<std::uint8_t> edge_;
  std::vector<std::uint32_t> frame_;
  std::vector<std::string> labels_;
  std::size_t frames_ = 0, empty_ = 0;
};

// Both statistics of the same renders, and which one navigation outputs use.
struct DepthErrorReports {
  DepthErrorReport expected, median;
  const DepthErrorReport& of(DepthStatistic s) const { return s == DepthStatistic::kMedian ? median : expected; }
};

class DepthErrorAccumulators {
 public:
  explicit DepthErrorAccumulators(float min_alpha = 0.5f, double near_far_split_m = 2.0);
  // The render needs both depth buffers: request_depth(DepthStatistic::kMedian, &options).
  void add(const RenderOutput& render, const cv::Mat& range_m, double scale, const std::string& label = "");
  DepthErrorReports report() const;
  std::size_t frames() const;

 private:
  DepthErrorAccumulator expected_, median_;
};

}  // namespace odgs::splat
