#include "odgs/splat/depth_eval.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace odgs::splat {

namespace {

// `e` holds signed relative errors.
DepthErrorSummary summarise(std::vector<float> e) {
  DepthErrorSummary s;
  s.pixels = e.size();
  if (e.empty()) {
    s.median = s.p90 = s.median_signed = std::nan("");
    return s;
  }
  auto at = [&](double q) {
    const std::size_t k = std::min(e.size() - 1, static_cast<std::size_t>(q * static_cast<double>(e.size() - 1) + 0.5));
    std::nth_element(e.begin(), e.begin() + static_cast<std::ptrdiff_t>(k), e.end());
    return static_cast<double>(e[k]);
  };
  s.median_signed = at(0.5);
  for (float& v : e) v = std::abs(v);
  s.median = at(0.5);
  s.p90 = at(0.9);
  return s;
}

LatBand band_of(double lat_deg) {
  if (lat_deg < -60) return LatBand::kBelow60;
  if (lat_deg < -30) return LatBand::kBelow30to60;
  if (lat_deg <= 30) return LatBand::kEquator30;
  if (lat_deg <= 60) return LatBand::kAbove30to60;
  return LatBand::kAbove60;
}

// 1 where the ground-truth range has a discontinuity in the 3x3 neighbourhood (rows clamp,
// columns wrap: an ERP image closes at the seam).
std::vector<std::uint8_t> depth_edges(const cv::Mat& range_m) {
  const int W = range_m.cols, H = range_m.rows;
  std::vector<std::uint8_t> edge(static_cast<std::size_t>(W) * H, 0);
  for (int y = 0; y < H; ++y)
    for (int x = 0; x < W; ++x) {
      const float r = range_m.at<float>(y, x);
      if (!(r > 0)) continue;
      bool e = false;
      for (int dy = -1; dy <= 1 && !e; ++dy) {
        const int yy = std::min(H - 1, std::max(0, y + dy));
        for (int dx = -1; dx <= 1 && !e; ++dx) {
          const float n = range_m.at<float>(yy, (x + dx + W) % W);
          e = !(n > 0) || !std::isfinite(n) || n > kEdgeRangeRatio * r || r > kEdgeRangeRatio * n;
        }
      }
      edge[static_cast<std::size_t>(y) * W + x] = e;
    }
  return edge;
}

}  // namespace

const char* to_string(LatBand b) {
  switch (b) {
    case LatBand::kBelow60: return "below_60";
    case LatBand::kBelow30to60: return "below_30_60";
    case LatBand::kEquator30: return "equator_30";
    case LatBand::kAbove30to60: return "above_30_60";
    case LatBand::kAbove60: return "above_60";
    default: return "?";
  }
}

DepthErrorAccumulator::DepthErrorAccumulator(float min_alpha, double near_far_split_m, DepthStatistic statistic)
    : min_alpha_(min_alpha), split_(near_far_split_m), statistic_(statistic) {}

void DepthErrorAccumulator::add(const RenderOutput& out, const cv::Mat& range_m, double scale, const std::string& label) {
  const int W = out.width, H = out.height;
  if (range_m.type() != CV_32F || range_m.cols != W || range_m.rows != H)
    throw std::invalid_argument("depth evaluation: the range image is not CV_32F " + std::to_string(W) + "x" +
                                std::to_string(H) + " like the render");
  const std::vector<float> depth = view_depth(out, statistic_, min_alpha_);
  const std::vector<std::uint8_t> edge = depth_edges(range_m);
  for (int y = 0; y < H; ++y) {
    const double lat = 90.0 - 180.0 * (y + 0.5) / H;
    const auto band = static_cast<std::int8_t>(band_of(lat));
    const float* gt = range_m.ptr<float>(y);
    for (int x = 0; x < W; ++x) {
      const std::size_t p = static_cast<std::size_t>(y) * W + x;
      if (!(gt[x] > 0) || !std::isfinite(gt[x])) continue;
      if (!(depth[p] > 0)) {
        ++empty_;
        continue;
      }
      const double r = scale * depth[p];
      error_.push_back(static_cast<float>((r - gt[x]) / gt[x]));  // signed
      range_.push_back(gt[x]);
      band_.push_back(band);
      edge_.push_back(edge[p]);
      frame_.push_back(static_cast<std::uint32_t>(frames_));
    }
  }
  ++frames_;
  labels_.push_back(label);
}

DepthErrorReport DepthErrorAccumulator::report() const {
  DepthErrorReport r;
  r.near_far_split_m = split_;
  r.frames = frames_;
  r.empty_rays = empty_;
  r.statistic = statistic_;
  r.all = summarise(error_);
  std::array<std::vector<float>, static_cast<int>(LatBand::kCount)> bands;
  std::vector<float> below30, near, far, edges, surfaces;
  std::vector<std::vector<float>> per_frame(frames_);
  for (std::size_t i = 0; i < error_.size(); ++i) {
    bands[band_[i]].push_back(error_[i]);
    (edge_[i] ? edges : surfaces).push_back(error_[i]);
    per_frame[frame_[i]].push_back(error_[i]);
    if (band_[i] <= static_cast<int>(LatBand::kBelow30to60)) below30.push_back(error_[i]);
    (range_[i] < split_ ? near : far).push_back(error_[i]);
  }
  for (int b = 0; b < static_cast<int>(LatBand::kCount); ++b) r.bands[b] = summarise(std::move(bands[b]));
  r.below_30 = summarise(std::move(below30));
  r.near = summarise(std::move(near));
  r.far = summarise(std::move(far));
  r.edges = summarise(std::move(edges));
  r.surfaces = summarise(std::move(surfaces));
  for (auto& f : per_frame) r.per_frame.push_back(summarise(std::move(f)));
  r.frame_labels = labels_;
  return r;
}

DepthErrorAccumulators::DepthErrorAccumulators(float min_alpha, double near_far_split_m)
    : expected_(min_alpha, near_far_split_m, DepthStatistic::kExpected),
      median_(min_alpha, near_far_split_m, DepthStatistic::kMedian) {}

void DepthErrorAccumulators::add(const RenderOutput& render, const cv::Mat& range_m, double scale,
                                 const std::string& label) {
  expected_.add(render, range_m, scale, label);
  median_.add(render, range_m, scale, label);
}

DepthErrorReports DepthErrorAccumulators::report() const { return {expected_.report(), median_.report()}; }

std::size_t DepthErrorAccumulators::frames() const { return expected_.frames(); }

}  // namespace odgs::splat
