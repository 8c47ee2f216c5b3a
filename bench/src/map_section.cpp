// odgs bench, map section: the mapping node (`odgs map`) deterministic and in real time at
// several replay speeds: ATE, held-out PSNR, depth error, Gaussians, drops, per-stage
// latency and the real-time factor (the log's duration over the node's wall time).
#include <cmath>
#include <filesystem>
#include <sstream>

#include "json.h"
#include "odgs/slam/trajectory_eval.h"
#include "runner.h"

namespace fs = std::filesystem;

namespace odgs::bench {

namespace {

// Median frame interval of LOG/gt.txt (NaN without one): the log's duration is frames x this.
double frame_interval_s(const std::string& log) {
  const fs::path gt = fs::path(log) / "gt.txt";
  if (!fs::exists(gt)) return std::nan("");
  const auto poses = slam::read_trajectory_any(gt.string());
  std::vector<double> dt;
  for (std::size_t i = 1; i < poses.size(); ++i) dt.push_back(poses[i].timestamp - poses[i - 1].timestamp);
  return median_of(dt);
}

void add_report(const Json& r, double frame_dt, Json& row) {
  static const NumberFields kFields = {
      {"frames_read", "frames.read"},
      {"frames_posed", "frames.posed"},
      {"keyframes", "frames.keyframes"},
      {"frames_mapped", "frames.mapped"},
      {"mapper_queue_drops", "drops.mapper_queue_drops"},
      {"ate_rmse_m", "trajectory.ate_rmse_m"},
      {"ate_percent_of_path", "trajectory.ate_rmse_percent_of_path"},
      {"psnr", "held_out.psnr"},
      {"ssim", "held_out.ssim"},
      {"persp_psnr", "perspective.psnr"},
      {"depth_median_rel_error", "depth.all.median_rel_error"},
      {"depth_p90_rel_error", "depth.all.p90_rel_error"},
      {"gaussians", "map.gaussians"},
      {"tracking_ms_median", "stages.tracking.median_ms"},
      {"tracking_fps_median", "stages.tracking.fps_median"},
      {"mapping_frame_fps_median", "stages.mapping_frame.fps_median"},
      {"mapping_keyframe_fps_median", "stages.mapping_keyframe.fps_median"},
      {"mapping_frame_ms_median", "stages.mapping_frame.median_ms"},
      {"mapping_keyframe_ms_median", "stages.mapping_keyframe.median_ms"},
      {"online_wall_s", "stages.online_wall_s"},
      {"online_fps", "stages.online_fps"},
      {"refine_s", "stages.refine_s"},
      {"pose_refine_held_out_s", "stages.pose_refine_held_out_s"},
      {"eval_s", "stages.eval_s"},
      {"total_wall_s", "stages.total_wall_s"},
      {"peak_rss_mb", "stages.peak_rss_mb"},
  };
  copy_numbers(r, kFields, row);
  const double duration = number_at(r, "frames.read") * frame_dt;
  row["log_duration_s"] = runtime::number_or_null(duration);
  row["realtime_factor"] = runtime::number_or_null(duration / number_at(r, "stages.total_wall_s"));
  row["online_realtime_factor"] = runtime::number_or_null(duration / number_at(r, "stages.online_wall_s"));
}

Json map_once(Runner& runner, const std::string& log, double speed) {
  const BenchOptions& o = runner.options();
  const std::string name = log_name(log);
  const bool realtime = speed > 0;
  std::ostringstream tag;
  if (realtime) tag << "realtime_x" << speed; else tag << "deterministic";
  Json row;
  row["log"] = name;
  row["mode"] = realtime ? "realtime" : "deterministic";
  row["speed"] = realtime ? Json(speed) : Json(nullptr);
  const fs::path dir = runner.run_dir("map", name, tag.str());
  std::vector<std::string> args = {"map", "--log", log, "--out", dir.string(), "--quiet", "--no-images"};
  if (realtime) {
    std::ostringstream s;
    s << speed;
    args.insert(args.end(), {"--realtime", "--speed", s.str()});
  }
  if (o.quick) args.insert(args.end(), {"--max-frames", "30", "--refine-iterations", "60"});
  row["quick"] = o.quick;
  const std::string label = "map " + name + " " + tag.str();
  if (!runner.run_odgs(label, args, dir, true, row)) return row;
  try {
    add_report(read_json_file((dir / "report.json").string()), frame_interval_s(log), row);
  } catch (const std::exception& e) {
    runner.fail(label, e.what(), row);
  }
  return row;
}

}  // namespace

Json run_map_section(Runner& runner) {
  Json rows = Json::array();
  for (const std::string& log : runner.options().logs) {
    if (runner.stopped()) return rows;
    rows.push_back(map_once(runner, log, 0.0));
    for (double speed : runner.options().realtime_speeds) {
      if (runner.stopped()) return rows;
      rows.push_back(map_once(runner, log, speed));
    }
  }
  return rows;
}

}  // namespace odgs::bench
