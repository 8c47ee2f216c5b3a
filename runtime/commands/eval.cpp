// `odgs eval ate`: trajectory accuracy against ground truth; `odgs eval depth`: a map's
// rendered range against a log's ray-cast depth; `odgs eval persp`: the log's perspective
// views resampled from its own ERP frames (what a map that only reproduces the frames scores).
#include <cstdio>

#include "command.h"
#include "depth_json.h"
#include "json.h"
#include "map_depth_eval.h"
#include "odgs/capture/error.h"
#include "odgs/slam/trajectory_eval.h"
#include "odgs/splat/ply.h"
#include "odgs/splat/rasterizer.h"
#include "persp_ceiling.h"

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

// One row: the median-depth and expected-depth errors of the same rays.
void print_summary(const char* label, const odgs::splat::DepthErrorSummary& m, const odgs::splat::DepthErrorSummary& e) {
  std::printf("  %-16s %9zu px  median %6.2f %%  p90 %7.2f %%  bias %+6.2f %%  | median %6.2f %%  p90 %7.2f %%  bias %+6.2f %%\n",
              label, m.pixels, 100.0 * m.median, 100.0 * m.p90, 100.0 * m.median_signed, 100.0 * e.median,
              100.0 * e.p90, 100.0 * e.median_signed);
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
  o.error_image_dir = a.get("error-images", "");
  o.error_image_max = a.get_double("error-max", o.error_image_max);
  a.finish();
  o.check();  // before the map is read: a bad flag is named first
  const odgs::splat::GaussianModel model = odgs::splat::load_gaussian_ply(map_path);
  const odgs::splat::DepthErrorReports rs = odgs::runtime::evaluate_map_depth(model, log_dir, o);
  const odgs::splat::DepthErrorReport &m = rs.median, &e = rs.expected;
  std::printf("depth of %s (%zu Gaussians) at %zu frames of %s, %s poses: relative range error, alpha >= %.2f\n",
              map_path.c_str(), model.size(), m.frames, log_dir.c_str(), o.poses_tum.empty() ? "ground-truth" : "TUM",
              o.min_alpha);
  std::printf("  %-16s %-59s | %s\n", "", "median depth (transmittance crosses 0.5)", "expected depth (depth / alpha)");
  print_summary("all", m.all, e.all);
  print_summary("below -30 deg", m.below_30, e.below_30);
  for (int b = 0; b < static_cast<int>(odgs::splat::LatBand::kCount); ++b)
    print_summary(odgs::splat::to_string(static_cast<odgs::splat::LatBand>(b)), m.bands[b], e.bands[b]);
  print_summary("near (< 2 m)", m.near, e.near);
  print_summary("far (>= 2 m)", m.far, e.far);
  print_summary("depth edges", m.edges, e.edges);
  print_summary("surfaces", m.surfaces, e.surfaces);
  for (std::size_t f = 0; f < m.per_frame.size(); ++f)
    print_summary(("frame " + m.frame_labels[f]).c_str(), m.per_frame[f], e.per_frame[f]);
  std::printf("  rays that hit the scene but the map left empty: %zu (median) / %zu (expected)\n", m.empty_rays,
              e.empty_rays);
  std::printf("  navigation outputs use %s depth\n", odgs::splat::to_string(odgs::splat::kNavigationDepth));
  if (!json_path.empty()) {
    odgs::runtime::Json j =
        odgs::runtime::depth_reports_json(rs, "rendered range (alpha >= min_alpha) x scale vs ray-cast range, relative error");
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

int run_eval_persp(odgs::runtime::Args& a) {
  const std::string log_dir = a.require("log");
  const std::string json_path = a.get("json", "");
  const int hold_out_every = static_cast<int>(a.get_int("hold-out-every", 8, 0, 1000000));
  const std::string map_path = a.get("map", "");
  const int erp_width = static_cast<int>(a.get_int("erp-width", 0, 0, 65536));
  const std::string backend = a.get("backend", "auto");
  const int threads = static_cast<int>(a.get_int("threads", 0, 0, 4096));
  const bool pinhole = a.flag("pinhole");
  const double via_erp = a.get_double("via-erp", 0.0);
  odgs::runtime::MapPoses poses;
  poses.tum = a.get("poses", "");
  poses.max_dt = a.get_double("max-dt", poses.max_dt);
  poses.scale = a.get_double("scale", poses.scale);
  a.finish();
  if (map_path.empty() && !poses.tum.empty()) throw odgs::InputError("--poses needs --map (where the map's frames are)");
  poses.check();
  if (map_path.empty() && (erp_width > 0 || pinhole)) throw odgs::InputError(erp_width > 0 ? "--erp-width needs --map" : "--pinhole needs --map");
  if (via_erp != 0.0 && !pinhole) throw odgs::InputError("--via-erp needs --pinhole (the views as odgs render makes them)");
  if (pinhole && erp_width > 0) throw odgs::InputError("--erp-width is for the ERP resampling; --pinhole renders each view itself");
  if (erp_width % 2 != 0) throw odgs::InputError("--erp-width must be an even number (0: the frames' width)");
  odgs::runtime::PerspCeiling c;
  if (map_path.empty()) {
    c = odgs::runtime::erp_resampling_ceiling(log_dir, hold_out_every);
    std::printf("perspective views of %s resampled from their ERP frames (bilinear, float):\n", log_dir.c_str());
  } else if (pinhole) {
    odgs::runtime::ViewRenderOptions vo;
    vo.threads = threads;
    vo.via_erp = static_cast<float>(via_erp);
    try {
      vo.check();
    } catch (const odgs::InputError& e) {
      throw odgs::InputError(std::string("odgs eval persp: --via-erp: ") + e.what());
    }
    const std::unique_ptr<odgs::splat::Rasterizer> rasterizer = odgs::splat::make_rasterizer(backend);
    const odgs::splat::GaussianModel model = odgs::splat::load_gaussian_ply(map_path);
    c = odgs::runtime::map_view_renders(log_dir, hold_out_every, model, *rasterizer, vo, poses);
    if (via_erp > 0)
      std::printf("perspective views of %s as odgs render --via-erp %g makes them from %s (through an ERP render):\n",
                  log_dir.c_str(), via_erp, map_path.c_str());
    else
      std::printf("perspective views of %s as odgs render makes them from %s (pinhole projection):\n", log_dir.c_str(),
                  map_path.c_str());
  } else {
    const std::unique_ptr<odgs::splat::Rasterizer> rasterizer = odgs::splat::make_rasterizer(backend);
    const odgs::splat::GaussianModel model = odgs::splat::load_gaussian_ply(map_path);
    int width = 0;
    c = odgs::runtime::map_erp_resampling(log_dir, hold_out_every, model, *rasterizer, erp_width, threads, &width, poses);
    std::printf("perspective views of %s resampled from ERP renders (%d x %d) of %s at their frames' poses:\n",
                log_dir.c_str(), width, width / 2, map_path.c_str());
  }
  for (const odgs::runtime::PerspCeilingView& v : c.views)
    std::printf("  %-22s from %-12s%s PSNR %6.2f dB  SSIM %.4f\n", v.name.c_str(), v.frame.c_str(),
                v.frame_held_out ? " (held out)" : "           ", v.psnr, v.ssim);
  std::printf("  mean over %zu views: PSNR %.2f dB, SSIM %.4f (views of held-out frames %.2f dB over %zu, of trained "
              "frames %.2f dB over %zu)\n",
              c.views.size(), c.mean_psnr, c.mean_ssim, c.mean_psnr_held_out, c.held_out, c.mean_psnr_trained, c.trained);
  std::printf("  pixels per degree at a view's centre: %.2f x the ERP frame's\n", c.views.front().pixels_per_degree_ratio);
  if (!json_path.empty()) {
    odgs::runtime::Json j;
    j["log"] = log_dir;
    j["definition"] =
        pinhole ? std::string("persp/ views rendered from the map at their own pose and camera as odgs render makes them (") +
                      (via_erp > 0 ? "through an ERP render of via_erp x their pixels per radian" : "pinhole projection") +
                      ", 8-bit), against the view's image; mean of per-view PSNR / SSIM"
                : std::string("persp/ views resampled (bilinear, float) from ") +
                      (map_path.empty() ? "the ERP frame" : "an ERP render of the map at the pose") +
                      " of their frame id at their relative rotation, against the view's image; mean of per-view "
                      "PSNR / SSIM";
    j["render"] = pinhole ? odgs::runtime::Json(via_erp > 0 ? "via_erp" : "pinhole") : odgs::runtime::Json(nullptr);
    j["via_erp"] = via_erp;
    j["poses"] = map_path.empty() ? odgs::runtime::Json(nullptr) : odgs::runtime::Json(poses.tum.empty() ? "gt" : poses.tum);
    j["scale"] = poses.scale;
    j["map"] = map_path.empty() ? odgs::runtime::Json(nullptr) : odgs::runtime::Json(map_path);
    j["mean_psnr"] = number_or_null(c.mean_psnr);
    j["mean_ssim"] = number_or_null(c.mean_ssim);
    j["mean_psnr_views_of_held_out_frames"] = number_or_null(c.mean_psnr_held_out);
    j["mean_psnr_views_of_trained_frames"] = number_or_null(c.mean_psnr_trained);
    j["hold_out_every"] = hold_out_every;
    odgs::runtime::Json views = odgs::runtime::Json::array();
    for (const odgs::runtime::PerspCeilingView& v : c.views)
      views.push_back({{"name", v.name}, {"frame", v.frame}, {"frame_held_out", v.frame_held_out},
                       {"psnr", number_or_null(v.psnr)}, {"ssim", number_or_null(v.ssim)},
                       {"centre_offset_m", v.centre_offset_m}, {"pixels_per_degree_ratio", v.pixels_per_degree_ratio}});
    j["views"] = views;
    odgs::runtime::write_json_atomic(json_path, j);
    std::printf("wrote %s\n", json_path.c_str());
  }
  return 0;
}

int run_eval(odgs::runtime::Args& a) {
  const std::string metric = a.take_positional();
  if (metric == "depth") return run_eval_depth(a);
  if (metric == "persp") return run_eval_persp(a);
  if (metric != "ate")
    throw odgs::InputError("odgs eval", 0,
                           "expected a metric: `odgs eval ate --est traj.tum --gt gt.txt`, `odgs eval depth --map M.ply "
                           "--log DIR` or `odgs eval persp --log DIR`");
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
    "eval", "evaluate a result: `eval ate` (trajectory accuracy), `eval depth` (map geometry), `eval persp` (the data's own perspective score)",
    "odgs eval ate --est traj.tum --gt gt.txt|traj.tum [--json out.json] [--max-dt S] [--se3] [--rpe-delta N]\n"
    "  Associates poses by timestamp (|dt| <= max-dt, default 0.005 s), aligns the estimate to the\n"
    "  ground truth with Umeyama Sim(3) (SE(3) with --se3), prints ATE RMSE in metres and as % of\n"
    "  the ground-truth path length, RPE, and the fraction of ground-truth frames with a pose.\n"
    "  gt may be a TUM file or a 360VO gt.txt (timestamp frame_id tx ty tz qx qy qz qw).\n"
    "odgs eval depth --map M.ply --log DIR [--every 8] [--poses T.tum] [--scale S] [--min-alpha 0.5]\n"
    "                [--json out.json] [--error-images DIR [--error-max 0.3]] [--threads N] [--quiet]\n"
    "  Renders the map at every Nth frame of the log (0 = all; 8 = the held-out frames) at the\n"
    "  log's ground-truth poses (or the TUM file's, nearest stamp within --max-dt) and compares\n"
    "  its range times --scale with the log's depth/ (rays with alpha >= min-alpha), for both\n"
    "  median depth (where transmittance crosses 0.5, what navigation outputs use) and expected\n"
    "  depth (depth / alpha): median and p90 relative error and the median signed error (bias,\n"
    "  negative = too near), overall, below -30 deg, by latitude band, near / far (2 m), at depth\n"
    "  edges / on surfaces, per frame. --error-images writes\n"
    "  DIR/<frame>.depth_error.png (median depth's signed error: dark blue <= -error-max, too near;\n"
    "  green 0; dark red >= +error-max, too far; black: no hit in the log, grey: the map left the\n"
    "  ray empty).\n"
    "odgs eval persp --log DIR [--hold-out-every 8] [--json out.json]\n"
    "                [--map M.ply [--erp-width W | --pinhole [--via-erp S]] [--poses T.tum [--scale S] [--max-dt 0.005]]\n"
    "                 [--backend B] [--threads N]]\n"
    "  Resamples every persp/ view from the ERP frame it was taken with (bilinear, in float, the\n"
    "  view's rotation relative to the frame) and scores it against the view's image: the\n"
    "  perspective PSNR / SSIM of a map that reproduces each ERP frame exactly and adds nothing\n"
    "  (a 90-degree view has more pixels per degree at its centre than the ERP frame; a map beats\n"
    "  this only with detail gathered across frames). Split by whether the frame is held out.\n"
    "  With --map: the views resampled from ERP renders of the map (W x W/2, default the frames'\n"
    "  size, low-pass filter matched to it) at the frames' gt.txt poses instead of the frames: the\n"
    "  map's perspective score through its own ERP projection. With --map and --pinhole: each view\n"
    "  rendered at its own pose and camera as odgs render / the service make it (8-bit; the Gaussians'\n"
    "  pinhole projection, or with --via-erp S through an ERP render of S x its pixels per radian).\n"
    "  --poses: the map's frames at a TUM trajectory's poses (a node's trajectory.tum, nearest stamp\n"
    "  within --max-dt) instead of gt.txt's, views offset from their frame by metres / --scale.",
    run_eval});
