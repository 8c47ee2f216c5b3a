#pragma once
// The mapping node's report: OUT/report.json (machine-readable, through json.h) and
// OUT/report.md (tables), also printed as a summary. Every figure is computed here.
#include <filesystem>
#include <optional>
#include <vector>

#include "json.h"
#include "node_impl.h"
#include "odgs/slam/trajectory_eval.h"
#include "odgs/splat/depth_eval.h"
#include "odgs/splat/trainer.h"

namespace odgs::runtime {

struct NodeReport {
  bool interrupted = false;
  int refine_iterations = 0;
  double refine_seconds = 0, pose_refine_seconds = 0, eval_seconds = 0, save_seconds = 0, total_seconds = 0;
  int held_out_refined = 0;
  std::size_t frames_posed = 0;  // frames with a pose in the written trajectory
  bool has_ate = false;
  std::optional<slam::TrajectoryErrors> ate, ate_frontend;
  splat::EvalResult test, test_frontend, persp;
  std::optional<splat::DepthErrorReports> depth;  // when the log has depth/
  Json extra;  // filled by fill_report
};

void fill_report(const MappingNode::Impl& node, const FrameSource& source, NodeReport* rep);
void write_report(const NodeReport& rep, const std::filesystem::path& out, bool print);

}  // namespace odgs::runtime
