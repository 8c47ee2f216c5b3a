#pragma once
// The one JSON form of a depth-accuracy report (splat::DepthErrorReport): the mapping
// node's report.json "depth" and `odgs eval depth --json` write the same object.
#include "json.h"
#include "odgs/splat/depth_eval.h"

namespace odgs::runtime {

Json depth_report_json(const splat::DepthErrorReport& r, const std::string& definition);
// The navigation statistic's report (splat::kNavigationDepth) with both statistics under
// "by_statistic" ("expected", "median").
Json depth_reports_json(const splat::DepthErrorReports& r, const std::string& definition);

}  // namespace odgs::runtime
