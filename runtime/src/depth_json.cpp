#include "depth_json.h"

namespace odgs::runtime {

namespace {
Json summary_json(const splat::DepthErrorSummary& s) {
  Json j;
  j["pixels"] = s.pixels;
  j["median_rel_error"] = number_or_null(s.median);
  j["p90_rel_error"] = number_or_null(s.p90);
  j["median_signed_rel_error"] = number_or_null(s.median_signed);
  return j;
}
}  // namespace

Json depth_report_json(const splat::DepthErrorReport& r, const std::string& definition) {
  Json j;
  j["definition"] = definition;
  j["statistic"] = splat::to_string(r.statistic);
  j["frames"] = r.frames;
  j["empty_rays"] = r.empty_rays;
  j["all"] = summary_json(r.all);
  j["below_30"] = summary_json(r.below_30);
  Json bands;
  for (int b = 0; b < static_cast<int>(splat::LatBand::kCount); ++b)
    bands[splat::to_string(static_cast<splat::LatBand>(b))] = summary_json(r.bands[b]);
  j["latitude_bands"] = bands;
  j["near_far_split_m"] = r.near_far_split_m;
  j["near"] = summary_json(r.near);
  j["far"] = summary_json(r.far);
  j["edge_range_ratio"] = splat::kEdgeRangeRatio;
  j["edges"] = summary_json(r.edges);
  j["surfaces"] = summary_json(r.surfaces);
  Json frames = Json::array();
  for (std::size_t f = 0; f < r.per_frame.size(); ++f) {
    Json one = summary_json(r.per_frame[f]);
    one["frame"] = f < r.frame_labels.size() ? r.frame_labels[f] : std::string();
    frames.push_back(one);
  }
  j["per_frame"] = frames;
  return j;
}

Json depth_reports_json(const splat::DepthErrorReports& r, const std::string& definition) {
  Json j = depth_report_json(r.of(splat::kNavigationDepth), definition);
  j["by_statistic"] = {{"expected", depth_report_json(r.expected, definition)},
                       {"median", depth_report_json(r.median, definition)}};
  return j;
}

}  // namespace odgs::runtime
