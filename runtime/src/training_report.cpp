#include "training_report.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <iomanip>
#include <sstream>

#include "depth_json.h"
#include "json.h"
#include "odgs/capture/log_io.h"
#include "odgs/splat/ply.h"

namespace odgs::runtime {

using splat::EvalResult;
using splat::Trainer;

namespace {

// A metric in the summary: 8 significant digits, "null" when not finite (as in the JSON).
std::string metric_text(double v) {
  if (!std::isfinite(v)) return "null";
  std::ostringstream s;
  s << std::setprecision(8) << v;
  return s.str();
}

Json views_json(const EvalResult& r) {
  Json a = Json::array();
  for (const splat::ViewMetrics& m : r.views) {
    Json v;
    v["name"] = m.name;
    v["psnr"] = number_or_null(m.psnr);
    v["ssim"] = number_or_null(m.ssim);
    v["ws_psnr"] = number_or_null(m.ws_psnr);
    v["loss"] = number_or_null(m.loss);
    a.push_back(std::move(v));
  }
  return a;
}

Json time_breakdown_json(const splat::TrainerTimings& tm, double it) {
  Json t;
  t["render"] = number_or_null(tm.render / it);
  t["loss"] = number_or_null(tm.loss / it);
  t["backward"] = number_or_null(tm.backward / it);
  t["optimizer"] = number_or_null(tm.optimizer / it);
  t["densify"] = number_or_null(tm.densify / it);
  return t;
}

std::string loss_definition(const Trainer& trainer) {
  std::ostringstream s;
  s << "(1 - l) L1 + l (1 - SSIM), l = " << trainer.options().loss.ssim_lambda << ", uniform pixel weights";
  return s.str();
}

Json metrics_json(const Trainer& trainer, const MetricsReportInfo& info, const EvalResult& test, const EvalResult& persp) {
  const double it = static_cast<double>(std::max<long long>(1, trainer.iteration()));
  Json j;
  j["dataset"] = info.dataset;
  j["kind"] = info.kind;
  j["camera_model"] = info.camera_model;
  j["resolution"] = {info.width, info.height};
  j["face_size"] = info.face_size ? Json(*info.face_size) : Json(nullptr);
  j["init"] = info.init;
  j["iterations"] = trainer.iteration();
  j["train_seconds"] = number_or_null(info.train_seconds);
  j["seconds_per_iteration"] = number_or_null(info.train_seconds / it);
  j["eval_seconds"] = number_or_null(info.eval_seconds);
  j["num_gaussians"] = trainer.model().size();
  j["bytes_per_gaussian"] = splat::gaussian_ply_row_bytes(trainer.model().max_sh_degree);
  j["map_file_bytes"] = !info.map_path.empty() && std::filesystem::exists(info.map_path)
                            ? Json(std::filesystem::file_size(info.map_path))
                            : Json(nullptr);
  j["depth"] = info.depth ? depth_reports_json(*info.depth, "held-out frames at the training poses (gt.txt or --trajectory, scale 1): rendered range "
                                                            "(alpha >= 0.5) vs the log's ray-cast range")
                          : Json(nullptr);
  if (info.floor) {
    const TrainingFloor& f = *info.floor;
    Json fj;
    fj["fitted"] = f.plane.has_value();
    fj["reason"] = f.reason;
    fj["plane"] = f.plane ? Json({(*f.plane)[0], (*f.plane)[1], (*f.plane)[2], (*f.plane)[3]}) : Json(nullptr);
    fj["median_camera_height"] = f.plane ? Json(f.median_camera_height) : Json(nullptr);
    fj["candidates"] = f.candidates;
    fj["inliers"] = f.inliers;
    fj["tilt_deg"] = f.tilt_deg;
    fj["gaussians_moved_onto_floor"] = trainer.floor_moved();
    j["floor"] = fj;
  } else {
    j["floor"] = nullptr;
  }
  const splat::TrainerOptions& to = trainer.options();
  j["range_samples"] = to.loss.depth_weight > 0
                           ? Json{{"depth_weight", to.loss.depth_weight},
                                  {"per_layer", to.loss.depth_per_layer},
                                  {"attached", info.range_samples},
                                  {"map_check_iteration", to.range_samples.map_check_iteration > 0
                                                              ? Json(trainer.scaled(to.range_samples.map_check_iteration))
                                                              : Json(nullptr)},
                                  {"dropped_by_map_check", trainer.range_samples_dropped()},
                                  {"hidden_margin", to.loss.depth_hidden_margin},
                                  {"uses", trainer.depth_samples_used()},
                                  {"hidden", trainer.depth_samples_hidden()}}
                           : Json(nullptr);
  const splat::GrowthStop& gs = trainer.growth_stop();
  j["growth_stop"] = gs.enabled() ? Json{{"min_gain_per_doubling", trainer.options().densify.growth_stop_gain},
                                         {"rounds", trainer.options().densify.growth_stop_rounds},
                                         {"stopped_at_iteration", gs.stopped() ? Json(gs.stopped_at()) : Json(nullptr)},
                                         {"gaussians_at_stop", gs.stopped() ? Json(gs.count_at_stop()) : Json(nullptr)},
                                         {"last_gain_per_doubling", number_or_null(gs.last_gain())}}
                                  : Json(nullptr);
  j["densify"] = densify_json(trainer);
  j["exposure"] = exposure_json(trainer, trainer.options().exposure.optimise,
                                "each held-out frame's exposure fitted against the map at its pose (ratio of means where "
                                "alpha >= train.exposure.min_alpha); a perspective view takes its ERP frame's",
                                &info.held_out_exposures);
  j["nonfinite_gaussians_removed"] = trainer.nonfinite_removed();
  j["size_bound_removed"] = trainer.size_bound_removed();
  j["num_train_views"] = trainer.views().size();
  j["num_test_views"] = info.num_test_views;
  j["psnr"] = number_or_null(test.psnr);
  j["ssim"] = number_or_null(test.ssim);
  j["ws_psnr"] = number_or_null(test.ws_psnr);
  j["persp_psnr"] = number_or_null(persp.psnr);
  j["persp_ssim"] = number_or_null(persp.ssim);
  j["loss"] = number_or_null(test.loss);
  j["persp_loss"] = number_or_null(persp.loss);
  j["loss_definition"] = loss_definition(trainer);
  j["downscale"] = info.downscale;
  j["lpips"] = nullptr;
  j["time_breakdown_s_per_it"] = time_breakdown_json(trainer.timings(), it);
  j["test_views"] = views_json(test);
  j["persp_views"] = views_json(persp);
  return j;
}

}  // namespace

Json densify_json(const splat::Trainer& trainer) {
  const splat::DensifyResult& t = trainer.densify_totals();
  return Json{{"cloned", t.cloned},
              {"split", t.split},
              {"screen_large_split", t.screen_large},
              {"exchanged_at_budget", t.exchanged},
              {"pruned", t.pruned},
              {"skipped_for_budget", t.skipped_budget},
              {"skipped_explained", t.skipped_explained},
              {"screen_error_ratio", trainer.options().densify.screen_error_ratio},
              {"screen_gate_refused", trainer.screen_gate_refused()}};
}

namespace {

// The training views' gains, all channels: their range and how many views were fitted.
struct GainSummary {
  double lo = 1e30, hi = -1e30;
  std::size_t fitted = 0;
};

GainSummary gain_summary(const std::vector<splat::View>& views) {
  GainSummary s;
  for (const splat::View& v : views) {
    s.fitted += v.exposure_fit.has_value();
    for (const float g : v.exposure.gain()) s.lo = std::min<double>(s.lo, g), s.hi = std::max<double>(s.hi, g);
  }
  return s;
}

}  // namespace

Json exposure_json(const splat::Trainer& trainer, bool optimised, const std::string& held_out,
                   const std::vector<std::pair<std::string, splat::Exposure>>* held_out_gains) {
  Json e;
  e["optimised"] = optimised;
  if (!optimised) return e;
  Json gains = Json::object();
  for (const splat::View& v : trainer.views()) {
    const std::array<float, 3> g = v.exposure.gain();
    gains[v.name] = Json::array({g[0], g[1], g[2]});
  }
  const GainSummary s = gain_summary(trainer.views());
  e["views"] = trainer.views().size();
  e["fitted_against_the_map"] = s.fitted;
  e["gain_range"] = trainer.views().empty() ? Json(nullptr) : Json::array({s.lo, s.hi});
  const std::array<float, 3> mean_fit = trainer.mean_exposure_fit().gain();
  e["mean_fit_gain"] = Json::array({mean_fit[0], mean_fit[1], mean_fit[2]});
  e["gauge"] = "the views' geometric mean gain is 1: the map's colours are their mean exposure";
  e["held_out"] = held_out;
  e["view_gains"] = std::move(gains);
  if (held_out_gains) {
    Json held = Json::object();
    for (const auto& [name, x] : *held_out_gains) {
      const std::array<float, 3> g = x.gain();
      held[name] = Json::array({g[0], g[1], g[2]});
    }
    e["held_out_gains"] = std::move(held);
  }
  return e;
}

namespace {

std::string exposure_line(const Trainer& trainer) {
  const auto& views = trainer.views();
  if (!trainer.options().exposure.optimise || views.empty()) return "fixed (train.exposure.optimise off)";
  const GainSummary g = gain_summary(views);
  std::ostringstream s;
  s << std::fixed << std::setprecision(3) << "per view: gains " << g.lo << " - " << g.hi << " (" << g.fitted << " of "
    << views.size() << " views fitted; held-out frames fitted at their poses)";
  return s.str();
}

std::string test_line(const EvalResult& test) {
  if (test.empty()) return "n/a";
  return "PSNR " + metric_text(test.psnr) + " dB, SSIM " + metric_text(test.ssim) +
         (std::isfinite(test.ws_psnr) ? ", WS-PSNR " + metric_text(test.ws_psnr) + " dB" : "") + ", loss " +
         metric_text(test.loss);
}

std::string depth_line(const MetricsReportInfo& info) {
  if (!info.depth) return "n/a (the log has no depth/)";
  const splat::DepthErrorReport& d = info.depth->of(splat::kNavigationDepth);
  std::ostringstream s;
  s << std::fixed << std::setprecision(2) << "median " << 100 * d.all.median << " %, p90 " << 100 * d.all.p90
    << " %, below -30 deg " << 100 * d.below_30.median << " % (" << splat::to_string(splat::kNavigationDepth)
    << " depth; expected depth " << 100 * info.depth->expected.all.median << " %)";
  return s.str();
}

std::string summary_text(const Trainer& trainer, const MetricsReportInfo& info, const EvalResult& test,
                         const EvalResult& persp) {
  const double it = static_cast<double>(std::max<long long>(1, trainer.iteration()));
  const splat::TrainerTimings& tm = trainer.timings();
  std::ostringstream s;
  s << std::fixed << std::setprecision(2);
  s << "odgs train summary (" << info.dataset << ", " << info.camera_model << ", " << info.width << "x" << info.height
    << ")\n"
    << "  iterations      " << trainer.iteration() << " in " << info.train_seconds << " s (" << std::setprecision(3)
    << info.train_seconds / it << " s/it: render " << tm.render / it << ", loss " << tm.loss / it << ", backward "
    << tm.backward / it << ", adam " << tm.optimizer / it << ", densify " << tm.densify / it << ")\n"
    << std::setprecision(2) << "  gaussians       " << trainer.model().size() << "\n"
    << "  " << (info.erp ? "held-out ERP    " : "held-out frames ") << test_line(test) << " (" << info.num_test_views
    << " frames)\n"
    << "  perspective     "
    << (persp.empty() ? std::string("n/a") : "PSNR " + metric_text(persp.psnr) + " dB, SSIM " + metric_text(persp.ssim))
    << " (" << info.num_persp_views << " views, no fine-tuning)\n"
    << "  depth           " << depth_line(info) << "\n"
    << "  exposure        " << exposure_line(trainer) << "\n"
    << "  LPIPS           not computed (no network weights offline)\n"
    << "  outputs         " << info.map_path << ", metrics.json, train_log.csv" << (info.images ? ", test/" : "")
    << "\n";
  return s.str();
}

}  // namespace

MetricsReportInfo metrics_report_info(const splat::Dataset& ds, int downscale) {
  MetricsReportInfo info;
  info.dataset = ds.source;
  info.kind = ds.kind;
  info.camera_model = ds.erp ? splat::to_string(ds.mode) : "pinhole";
  info.erp = ds.erp;
  info.width = ds.width;
  info.height = ds.height;
  if (ds.mode == splat::CameraMode::kCubemap) info.face_size = ds.face_size;
  info.downscale = downscale;
  info.num_test_views = ds.test.size();
  info.num_persp_views = ds.persp.size();
  return info;
}

std::string write_metrics_report(const std::string& out_dir, const Trainer& trainer, const MetricsReportInfo& info,
                                 const EvalResult& test, const EvalResult& persp) {
  namespace fs = std::filesystem;
  write_json_atomic((fs::path(out_dir) / "metrics.json").string(), metrics_json(trainer, info, test, persp));
  const std::string summary = summary_text(trainer, info, test, persp);
  odgs::write_file_atomic((fs::path(out_dir) / "summary.txt").string(), summary);
  return summary;
}

}  // namespace odgs::runtime
