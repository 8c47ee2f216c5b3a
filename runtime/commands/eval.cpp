// `odgs eval ate`: trajectory accuracy against ground truth.
#include <cstdio>

#include "command.h"
#include "json.h"
#include "odgs/capture/error.h"
#include "odgs/slam/trajectory_eval.h"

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

int run_eval(odgs::runtime::Args& a) {
  const std::string metric = a.take_positional();
  if (metric != "ate")
    throw odgs::InputError("odgs eval", 0, "expected a metric: `odgs eval ate --est traj.tum --gt gt.txt`");
  const std::string est_path = a.require("est");
  const std::string gt_path = a.require("gt");
  const std::string json_path = a.get("json", "");
  odgs::slam::EvalOptions o;
  o.max_time_diff_s = a.get_double("max-dt", o.max_time_diff_s);
  o.with_scale = !a.flag("se3");
  o.rpe_delta = static_cast<int>(a.get_int("rpe-delta", o.rpe_delta));
  a.finish();
  const auto est = odgs::slam::read_trajectory_any(est_path);
  const auto gt = odgs::slam::read_trajectory_any(gt_path);
  const odgs::slam::TrajectoryErrors e = odgs::slam::evaluate_trajectory(est, gt, o);
  std::printf("ATE (%s alignment, %d of %d ground-truth poses associated, %.1f %% with a pose)\n",
              o.with_scale ? "Sim(3)" : "SE(3)", e.num_associated, e.num_ground_truth, 100.0 * e.fraction_with_pose);
  std::printf("  RMSE   %.4f m  = %.3f %% of the %.2f m path\n", e.ate_rmse_m, e.ate_rmse_percent, e.path_length_m);
  std::printf("  mean   %.4f m, median %.4f m, max %.4f m; scale %.5f\n", e.ate_mean_m, e.ate_median_m, e.ate_max_m,
              e.alignment.scale);
  std::printf("RPE (delta %d): translation RMSE %.4f m, rotation RMSE %.3f deg\n", o.rpe_delta, e.rpe_trans_rmse_m,
              e.rpe_rot_rmse_deg);
  if (!json_path.empty()) {
    odgs::runtime::write_json_atomic(json_path, errors_json(e));
    std::printf("wrote %s\n", json_path.c_str());
  }
  return 0;
}

}  // namespace

ODGS_COMMAND(odgs::runtime::Command{
    "eval", "evaluate a result: `eval ate` (trajectory accuracy)",
    "odgs eval ate --est traj.tum --gt gt.txt|traj.tum [--json out.json] [--max-dt S] [--se3] [--rpe-delta N]\n"
    "  Associates poses by timestamp (|dt| <= max-dt, default 0.005 s), aligns the estimate to the\n"
    "  ground truth with Umeyama Sim(3) (SE(3) with --se3), prints ATE RMSE in metres and as % of\n"
    "  the ground-truth path length, RPE, and the fraction of ground-truth frames with a pose.\n"
    "  gt may be a TUM file or a 360VO gt.txt (timestamp frame_id tx ty tz qx qy qz qw).",
    run_eval});
