#include "depth_json.h"

namespace odgs::runtime {

namespace {
Json summary_json(const splat::DepthErrorSummary& s) {
  Json j;
  j["pixels"] = s.pixels;
  j["median_rel_error"] = number_or_null(s.median);
  j["p90_rel_error"] = number_or_null(s.p90);
  return j;
}
}  // namespace

Json depth_report_json(const splat::DepthErrorReport& r, const std::string& definition) {
  Json j;
  j["definition"] = definition;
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
  return j;
}

}  // namespace odgs::runtime
