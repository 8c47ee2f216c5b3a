#include "node_report.h"

#include "depth_json.h"
#include "training_report.h"

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "odgs/capture/log_io.h"
#include "odgs/splat/ply.h"

namespace odgs::runtime {

namespace {

double quantile(std::vector<double> v, double q) {
  if (v.empty()) return std::nan("");
  const std::size_t k = std::min(v.size() - 1, static_cast<std::size_t>(q * (v.size() - 1) + 0.5));
  std::nth_element(v.begin(), v.begin() + k, v.end());
  return v[k];
}

Json stage(const std::vector<double>& ms) {
  double sum = 0;
  for (double v : ms) sum += v;
  Json j;
  j["count"] = ms.size();
  j["median_ms"] = number_or_null(quantile(ms, 0.5));
  j["p90_ms"] = number_or_null(quantile(ms, 0.9));
  j["max_ms"] = number_or_null(quantile(ms, 1.0));
  j["fps_median"] = number_or_null(ms.empty() ? std::nan("") : 1000.0 / std::max(1e-9, quantile(ms, 0.5)));
  j["total_s"] = sum / 1000.0;
  return j;
}

Json eval_json(const splat::EvalResult& r) {
  Json j;
  j["views"] = r.views.size();
  j["psnr"] = number_or_null(r.psnr);
  j["ssim"] = number_or_null(r.ssim);
  j["ws_psnr"] = number_or_null(r.ws_psnr);
  Json per_view = Json::array();
  for (const auto& v : r.views)
    per_view.push_back({{"name", v.name}, {"psnr", number_or_null(v.psnr)}, {"ssim", number_or_null(v.ssim)}});
  j["per_view"] = per_view;
  return j;
}

Json ate_json(const slam::TrajectoryErrors& e) {
  Json j;
  j["associated"] = e.num_associated;
  j["ground_truth"] = e.num_ground_truth;
  j["ate_rmse_m"] = number_or_null(e.ate_rmse_m);
  j["ate_rmse_percent_of_path"] = number_or_null(e.ate_rmse_percent);
  j["path_length_m"] = number_or_null(e.path_length_m);
  j["sim3_scale"] = number_or_null(e.alignment.scale);
  j["rpe_trans_rmse_m"] = number_or_null(e.rpe_trans_rmse_m);
  j["rpe_rot_rmse_deg"] = number_or_null(e.rpe_rot_rmse_deg);
  return j;
}

long peak_rss_kb() {
  std::ifstream f("/proc/self/status");
  std::string line;
  while (std::getline(f, line))
    if (line.rfind("VmHWM:", 0) == 0) return std::atol(line.c_str() + 6);
  return -1;
}

std::string fmt(double v, int prec = 2) {
  if (!std::isfinite(v)) return "n/a";
  char b[64];
  std::snprintf(b, sizeof b, "%.*f", prec, v);
  return b;
}

}  // namespace

namespace {

Json frames_json(const MappingNode::Impl& n, const NodeReport& rep) {
  std::size_t trained = 0;
  for (const auto& f : n.frames) trained += f.sent_to_mapper;
  Json frames;
  frames["read"] = n.frames.size();
  // Final count: frames tracked before initialisation (held-out ones included) are posed
  // once the front end initialises; the live counter of the progress line misses those.
  frames["posed"] = rep.frames_posed;
  frames["posed_while_running"] = n.n_posed.load();
  frames["sent_to_mapper"] = trained;
  frames["mapped"] = n.n_mapped.load();
  frames["held_out"] = n.held_out.size() + n.held_out_skipped;
  frames["held_out_evaluated"] = rep.test.views.size();
  frames["held_out_pose_refined"] = rep.held_out_refined;
  frames["unposed_dropped"] = n.unposed_dropped;
  frames["keyframes"] = n.keyframes_seen;
  return frames;
}

Json drops_json(const MappingNode::Impl& n, const SourceStats& st) {
  Json drops;
  drops["source_mailbox_overwrites"] = st.mailbox_overwrites;
  drops["source_driver_drops"] = st.driver_drops;
  drops["source_corrupt"] = st.corrupt;
  drops["mapper_queue_drops"] = n.queue.drops();
  drops["queue_capacity"] = n.queue.capacity();
  drops["queue_max_depth"] = n.queue.max_depth();
  return drops;
}

Json stages_json(const MappingNode::Impl& n, const NodeReport& rep) {
  Json stages;
  stages["tracking"] = stage(n.track_ms);
  stages["mapping_frame"] = stage(n.frame_map_ms);
  stages["mapping_keyframe"] = stage(n.keyframe_map_ms);
  stages["online_wall_s"] = n.online_seconds;
  stages["online_fps"] = n.online_seconds > 0 ? n.frames.size() / n.online_seconds : 0.0;
  stages["refine_s"] = rep.refine_seconds;
  stages["refine_iterations"] = rep.refine_iterations;
  stages["pose_refine_held_out_s"] = rep.pose_refine_seconds;
  stages["eval_s"] = rep.eval_seconds;
  stages["save_s"] = rep.save_seconds;
  stages["checkpoints"] = n.checkpoints;
  stages["checkpoint_failures"] = n.checkpoint_failures;
  stages["checkpoint_ms_mean"] = n.checkpoints ? n.checkpoint_ms / n.checkpoints : 0.0;
  stages["total_wall_s"] = rep.total_seconds;
  stages["peak_rss_mb"] = peak_rss_kb() / 1024.0;
  return stages;
}

Json map_json(const MappingNode::Impl& n) {
  const splat::IncrementalMapper& m = *n.mapper;
  Json map;
  map["gaussians"] = m.model().size();
  map["bytes_per_gaussian"] = splat::gaussian_ply_row_bytes(m.model().max_sh_degree);
  const std::filesystem::path map_file = std::filesystem::path(n.opt.out_dir) / "map.ply";
  map["file_bytes"] = std::filesystem::exists(map_file) ? Json(std::filesystem::file_size(map_file)) : Json(nullptr);
  map["views"] = m.num_views();
  map["views_removed"] = m.views_removed();
  map["nonfinite_gaussians_removed"] = m.trainer().nonfinite_removed();
  map["views_resumed"] = n.resumed_views;
  map["mapper_iterations"] = m.iterations();
  map["position_rate_length"] = m.mean_lr_length();  // map units: the scene's depth or its extent (mapper.mean_lr_per_range)
  std::vector<double> ipk(n.iterations_per_keyframe.begin(), n.iterations_per_keyframe.end());
  map["iterations_per_keyframe_median"] = number_or_null(quantile(ipk, 0.5));
  const splat::InsertStats& ins = m.total_inserted();
  map["inserted"] = {{"candidates", ins.candidates},         {"unexplained", ins.unexplained},
                     {"from_map_depth", ins.from_map_depth}, {"from_point_depth", ins.from_point_depth},
                     {"from_coarse_depth", ins.from_coarse_depth},
                     {"coarse_extrapolated", ins.coarse_extrapolated},
                     {"from_new_points", ins.from_new_points}, {"from_floor", ins.from_floor},
                     {"floor_clamped", ins.floor_clamped},     {"no_depth", ins.no_depth},
                     {"budget_limited", ins.budget_limited}};
  map["densify"] = densify_json(m.trainer());  // this process's rounds (not those before a resume)
  Json over_time = Json::array();
  for (const auto& [index, count] : n.gaussians_over_time) over_time.push_back(Json::array({index, count}));
  map["gaussians_over_time"] = over_time;
  return map;
}

Json scale_json(const MappingNode::Impl& n) {
  Json scale;
  scale["camera_height_m"] = n.opt.camera_height > 0 ? Json(n.opt.camera_height) : Json(nullptr);
  scale["metric"] = n.scale.applied || n.opt.poses == "gt";
  scale["applied_scale"] = n.scale.scale;
  scale["at_keyframes"] = n.scale.at_keyframes;
  scale["re_estimates_applied"] = n.scale.updates;
  scale["carried_points_rescaled"] = n.scale.carried_points_rescaled;
  scale["note"] = n.opt.poses == "gt" ? "ground-truth poses: metric"
                  : n.scale.applied   ? "scaled to metres from the camera height above the floor"
                  : n.opt.camera_height > 0 ? "camera height given but no floor found yet: " + n.scale.reason
                                            : "arbitrary (monocular; set slam.camera_height for metres)";
  return scale;
}

Json floor_json(const MappingNode::Impl& n) {
  const splat::IncrementalMapper& m = *n.mapper;
  Json floor;
  floor["fits"] = n.floor_fits;
  floor["failures"] = n.floor_failures;
  floor["fit_ms_total"] = n.floor_ms;
  floor["gaussians_moved_onto_floor"] = m.floor_moved();
  const auto& fp = m.floor_plane();
  floor["plane_map_frame"] = fp ? Json::array({(*fp)[0], (*fp)[1], (*fp)[2], (*fp)[3]}) : Json(nullptr);
  return floor;
}

}  // namespace

void fill_report(const MappingNode::Impl& n, const FrameSource& source, NodeReport* rep) {
  Json& j = rep->extra;
  j["source"] = source.describe();
  j["mode"] = n.opt.realtime ? "realtime" : "deterministic";
  j["poses"] = n.opt.poses;
  j["interrupted"] = rep->interrupted;
  j["frames"] = frames_json(n, *rep);
  j["drops"] = drops_json(n, source.stats());
  j["stages"] = stages_json(n, *rep);
  j["map"] = map_json(n);
  j["scale"] = scale_json(n);
  j["floor"] = floor_json(n);
  j["exposure"] = exposure_json(n.mapper->trainer(), n.mapper->options().optimise_exposure,
                                "each held-out frame's exposure fitted against the map at its final pose (ratio of means "
                                "where alpha >= mapper.confident_alpha), also for its perspective views");
  if (rep->has_ate) {
    j["trajectory"] = ate_json(*rep->ate);
    j["trajectory_frontend"] = ate_json(*rep->ate_frontend);
  }
  j["held_out"] = eval_json(rep->test);
  j["held_out_at_frontend_poses"] = eval_json(rep->test_frontend);
  j["perspective"] = eval_json(rep->persp);
  j["depth"] = rep->depth ? depth_reports_json(*rep->depth, "held-out frames at their final poses: rendered range "
                                                              "(alpha >= 0.5) x Sim(3) scale vs ray-cast range")
                         : Json(nullptr);
}

void write_report(const NodeReport& rep, const std::filesystem::path& out, bool print) {
  const Json& j = rep.extra;
  write_json_atomic((out / "report.json").string(), j);
  std::ostringstream md;
  md << "# odgs map report\n\n" << "source: " << j["source"].get<std::string>() << ", mode " << j["mode"].get<std::string>()
     << ", poses " << j["poses"].get<std::string>() << (rep.interrupted ? " (interrupted)" : "") << "\n\n";
  md << "| figure | value |\n|---|---|\n";
  md << "| frames read / posed / mapped | " << j["frames"]["read"] << " / " << j["frames"]["posed"] << " / "
     << j["frames"]["mapped"] << " |\n";
  md << "| keyframes | " << j["frames"]["keyframes"] << " |\n";
  md << "| Gaussians | " << j["map"]["gaussians"] << " |\n";
  if (!j["map"]["file_bytes"].is_null())
    md << "| map.ply | " << j["map"]["file_bytes"].get<double>() / 1e6 << " MB (" << j["map"]["bytes_per_gaussian"]
       << " B per Gaussian) |\n";
  md << "| mapper iterations | " << j["map"]["mapper_iterations"] << " |\n";
  md << "| held-out ERP PSNR / SSIM (final poses) | " << fmt(rep.test.psnr) << " dB / " << fmt(rep.test.ssim, 4) << " |\n";
  md << "| held-out ERP PSNR at front-end poses | " << fmt(rep.test_frontend.psnr) << " dB |\n";
  md << "| perspective PSNR / SSIM | " << fmt(rep.persp.psnr) << " dB / " << fmt(rep.persp.ssim, 4) << " |\n";
  if (rep.has_ate) {
    md << "| ATE RMSE (final poses) | " << fmt(rep.ate->ate_rmse_m, 4) << " m (" << fmt(rep.ate->ate_rmse_percent, 3)
       << " % of path), Sim(3) scale " << fmt(rep.ate->alignment.scale, 4) << " |\n";
    md << "| ATE RMSE (front end) | " << fmt(rep.ate_frontend->ate_rmse_m, 4) << " m ("
       << fmt(rep.ate_frontend->ate_rmse_percent, 3) << " %) |\n";
  }
  if (rep.depth)
    for (splat::DepthStatistic s : {splat::DepthStatistic::kMedian, splat::DepthStatistic::kExpected}) {
      const splat::DepthErrorReport& d = rep.depth->of(s);
      md << "| depth (" << splat::to_string(s) << (s == splat::kNavigationDepth ? ", navigation" : "")
         << ") median / p90 relative error (below -30 deg), bias | " << fmt(100 * d.all.median) << " % / "
         << fmt(100 * d.all.p90) << " % (" << fmt(100 * d.below_30.median) << " %), " << fmt(100 * d.all.median_signed)
         << " % |\n";
    }
  if (j["exposure"]["optimised"].get<bool>() && !j["exposure"]["gain_range"].is_null())
    md << "| per-view exposure: gains (relative to the views' mean) | " << fmt(j["exposure"]["gain_range"][0].get<double>(), 3)
       << " - " << fmt(j["exposure"]["gain_range"][1].get<double>(), 3) << " |\n";
  md << "| scale | " << j["scale"]["note"].get<std::string>() << " |\n";
  md << "| online wall time / FPS | " << fmt(j["stages"]["online_wall_s"].get<double>(), 1) << " s / "
     << fmt(j["stages"]["online_fps"].get<double>(), 1) << " |\n";
  md << "| tracking median | " << j["stages"]["tracking"]["median_ms"] << " ms |\n";
  md << "| mapping per frame / keyframe median | " << j["stages"]["mapping_frame"]["median_ms"] << " / "
     << j["stages"]["mapping_keyframe"]["median_ms"] << " ms |\n";
  md << "| refinement | " << rep.refine_iterations << " iterations, " << fmt(rep.refine_seconds, 1) << " s |\n";
  md << "| total wall time | " << fmt(rep.total_seconds, 1) << " s |\n";
  md << "| drops (source / queue) | " << j["drops"]["source_mailbox_overwrites"] << " / " << j["drops"]["mapper_queue_drops"]
     << " |\n";
  md << "| peak RSS | " << fmt(j["stages"]["peak_rss_mb"].get<double>(), 0) << " MB |\n";
  write_file_atomic((out / "report.md").string(), md.str());
  if (print) std::printf("%s", md.str().c_str());
}

}  // namespace odgs::runtime
