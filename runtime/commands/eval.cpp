// `odgs eval ate`: trajectory accuracy against ground truth; `odgs eval depth`: a map's
// rendered range against a log's ray-cast depth.
#include <cstdio>

#include "command.h"
#include "depth_json.h"
#include "json.h"
#include "map_depth_eval.h"
#include "odgs/capture/error.h"
#include "odgs/slam/trajectory_eval.h"
#include "odgs/splat/ply.h"

namespace {

using odgs::runtime::number_or_null;

odgs::runtime::Json errors_json(const odgs::slam::TrajectoryErrors& e) {
  odgs::runtime::Json j;
  j["num_estimated"] = e.num_estimated;
  j["num_ground_truth"] = e.num_ground_truth;
  j["num_associated"] = e.num_associated;
  j["fraction_with_pose"] = number_or_null(e.fraction_with_pose);
  j["path_length_m"] = number_or_null(e.path_length_m);
  j["ate_rmse_m"] = number_or_null(e.ate_rmse_m);
  j["ate_rmse_percent_of_path"] = number_or_null(e.ate_rmse_percent);
  j["ate_mean_m"] = number_or_null(e.ate_mean_m);
  j["ate_median_m"] = number_or_null(e.ate_median_m);
  j["ate_max_m"] = number_or_null(e.ate_max_m);
  j["rpe_trans_rmse_m"] = number_or_null(e.rpe_trans_rmse_m);
  j["rpe_rot_rmse_deg"] = number_or_null(e.rpe_rot_rmse_deg);
  j["alignment_scale"] = number_or_null(e.alignment.scale);
  return j;
}

void print_summary(const char* label, const odgs::splat::DepthErrorSummary& s) {
  std::printf("  %-22s %9zu px  median %6.2f %%  p90 %7.2f %%\n", label, s.pixels, 100.0 * s.median, 100.0 * s.p90);
}

int run_eval_depth(odgs::runtime::Args& a) {
  const std::string map_path = a.require("map");
  const std::string log_dir = a.require("log");
  const std::string json_path = a.get("json", "");
  odgs::runtime::MapDepthEvalOptions o;
  o.every = static_cast<int>(a.get_int("every", o.every, 0, 1000000));
  o.poses_tum = a.get("poses", "");
  o.max_dt = a.get_double("max-dt", o.max_dt);
  o.scale = a.get_double("scale", o.scale);
  o.min_alpha = static_cast<float>(a.get_double("min-alpha", o.min_alpha));
  o.threads = static_cast<int>(a.get_int("threads", o.threads, 0, 1024));
  o.progress = !a.flag("quiet");
  a.finish();
  const odgs::splat::GaussianModel model = odgs::splat::load_gaussian_ply(map_path);
  const odgs::splat::DepthErrorReport r = odgs::runtime::evaluate_map_depth(model, log_dir, o);
  std::printf("depth of %s (%zu Gaussians) at %zu frames of %s, %s poses: relative range error, alpha >= %.2f\n",
              map_path.c_str(), model.size(), r.frames, log_dir.c_str(), o.poses_tum.empty() ? "ground-truth" : "TUM",
              o.min_alpha);
  print_summary("all", r.all);
  print_summary("below -30 deg", r.below_30);
  for (int b = 0; b < static_cast<int>(odgs::splat::LatBand::kCount); ++b)
    print_summary(odgs::splat::to_string(static_cast<odgs::splat::LatBand>(b)), r.bands[b]);
  print_summary("near (< 2 m)", r.near);
  print_summary("far (>= 2 m)", r.far);
  std::printf("  rays that hit the scene but the map left empty: %zu\n", r.empty_rays);
  if (!json_path.empty()) {
    odgs::runtime::Json j = odgs::runtime::depth_report_json(
        r, "expected range (alpha-normalised) x scale vs ray-cast range, relative error");
    j["map"] = map_path;
    j["log"] = log_dir;
    j["gaussians"] = model.size();
    j["poses"] = o.poses_tum.empty() ? "gt" : o.poses_tum;
    j["scale"] = o.scale;
    odgs::runtime::write_json_atomic(json_path, j);
    std::printf("wrote %s\n", json_path.c_str());
  }
  return 0;
}

int run_eval(odgs::runtime::Args& a) {
  const std::string metric = a.take_positional();
  if (metric == "depth") return run_eval_depth(a);
  if (metric != "ate")
    throw odgs::InputError("odgs eval", 0,
                           "expected a metric: `odgs eval ate --est traj.tum --gt gt.txt` or `odgs eval depth --map M.ply "
                           "--log DIR`");
  const std::string est_path = a.require("est");
  const std::string gt_path = a.require("gt");
  const std::string json_path = a.get("json", "");
  odgs::slam::EvalOptions o;
  o.max_time_diff_s = a.get_double("max-dt", o.max_time_diff_s);
  o.with_scale = !a.flag("se3");
  o.rpe_delta = static_cast<int>(a.get_int("rpe-delta", o.rpe_delta, 1, 1000000));
  a.finish();
  const auto est = odgs::slam::read_trajectory_any(est_path);
  const auto gt = odgs::slam::read_trajectory_any(gt_path);
  const odgs::slam::TrajectoryErrors e = odgs::slam::evaluate_trajectory(est, gt, o);
  std::printf("ATE (%s alignment, %d of %d ground-truth poses associated, %.1f %% with a pose)\n",
              o.with_scale ? "Sim(3)" : "SE(3)", e.num_associated, e.num_ground_truth, 100.0 * e.fraction_with_pose);
  std::printf("  RMSE   %.4f m  = %.3f %% of the %.2f m path\n", e.ate_rmse_m, e.ate_rmse_percent, e.path_length_m);
  std::printf("  mean   %.4f m, median %.4f m, max %.4f m; scale %.5f\n", e.ate_mean_m, e.ate_median_m, e.ate_max_m,
              e.alignment.scale);
  if (e.rpe_pairs > 0)
    std::printf("RPE (delta %d, %d pairs): translation RMSE %.4f m, rotation RMSE %.3f deg\n", o.rpe_delta, e.rpe_pairs,
                e.rpe_trans_rmse_m, e.rpe_rot_rmse_deg);
  else
    std::printf("RPE (delta %d): not measured, no two associated poses %d apart\n", o.rpe_delta, o.rpe_delta);
  if (!json_path.empty()) {
    odgs::runtime::write_json_atomic(json_path, errors_json(e));
    std::printf("wrote %s\n", json_path.c_str());
  }
  return 0;
}

}  // namespace

ODGS_COMMAND(odgs::runtime::Command{
    "eval", "evaluate a result: `eval ate` (trajectory accuracy), `eval depth` (map geometry)",
    "odgs eval ate --est traj.tum --gt gt.txt|traj.tum [--json out.json] [--max-dt S] [--se3] [--rpe-delta N]\n"
    "  Associates poses by timestamp (|dt| <= max-dt, default 0.005 s), aligns the estimate to the\n"
    "  ground truth with Umeyama Sim(3) (SE(3) with --se3), prints ATE RMSE in metres and as % of\n"
    "  the ground-truth path length, RPE, and the fraction of ground-truth frames with a pose.\n"
    "  gt may be a TUM file or a 360VO gt.txt (timestamp frame_id tx ty tz qx qy qz qw).\n"
    "odgs eval depth --map M.ply --log DIR [--every 8] [--poses T.tum] [--scale S] [--min-alpha 0.5]\n"
    "                [--json out.json] [--threads N] [--quiet]\n"
    "  Renders the map at every Nth frame of the log (0 = all; 8 = the held-out frames) at the\n"
    "  log's ground-truth poses (or the TUM file's, nearest stamp within --max-dt) and compares\n"
    "  the expected range (rendered depth / alpha, rays with alpha >= min-alpha) times --scale with\n"
    "  the log's depth/: median and p90 relative error, overall, below -30 deg, by latitude band\n"
    "  and near / far (2 m).",
    run_eval});
