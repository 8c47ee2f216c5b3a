// odgs train: fits a Gaussian map to a posed 360VO log or transforms.json (thin CLI over
// odgs::splat::Trainer), evaluates it on the held-out frames and perspective views, and
// writes OUT/map.ply, OUT/metrics.json, OUT/summary.txt, OUT/train_log.csv, OUT/test/*.png,
// OUT/test_persp/*.png.
#include <opencv2/imgcodecs.hpp>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <sstream>

#include "command.h"
#include "config.h"
#include "odgs/capture/error.h"
#include "odgs/capture/log_io.h"
#include "odgs/splat/dataset.h"
#include "odgs/splat/init.h"
#include "odgs/splat/ply.h"
#include "odgs/splat/rasterizer.h"
#include "odgs/splat/trainer.h"

namespace fs = std::filesystem;
using namespace odgs::splat;

namespace {

volatile std::sig_atomic_t g_interrupted = 0;
void on_sigint(int) { g_interrupted = 1; }

// Ctrl-C during loading or training sets a flag; the loop then saves a checkpoint.
struct SigintGuard {
  using Handler = void (*)(int);
  Handler old;
  SigintGuard() : old(std::signal(SIGINT, on_sigint)) { g_interrupted = 0; }
  ~SigintGuard() { std::signal(SIGINT, old); }
};

struct TrainConfig {
  TrainerOptions trainer;
  DatasetOptions dataset;
  InitOptions init;
  long long iterations = 30000;
  double budget_slowdown = 1.5;
  int progress_every = 100;
  int csv_every = 10;
  int random_points = 20000;
  float random_padding = 2.0f;
  bool extent_from_points = true;
};

// Median distance of the model's Gaussians from the mean camera centre: the radius of
// the scene around an ERP camera (the camera spread alone is tiny for egocentric logs).
float scene_radius(const GaussianModel& m, const std::vector<View>& views) {
  if (m.empty() || views.empty()) return 0.0f;
  Eigen::Vector3d c = Eigen::Vector3d::Zero();
  for (const auto& v : views) c += v.T_wc.t;
  c /= static_cast<double>(views.size());
  std::vector<float> d(m.size());
  for (std::size_t i = 0; i < m.size(); ++i)
    d[i] = static_cast<float>((Eigen::Vector3d(m.mean[i * 3], m.mean[i * 3 + 1], m.mean[i * 3 + 2]) - c).norm());
  std::nth_element(d.begin(), d.begin() + d.size() / 2, d.end());
  return d[d.size() / 2];
}

TrainConfig load_train_config(const std::string& path) {
  using odgs::runtime::ConfigSection;
  const ConfigSection root = odgs::runtime::load_config(path);
  const ConfigSection t = root.section("train");
  t.check_keys({"iterations", "reference_iterations", "budget_slowdown", "hold_out_every", "downscale", "camera_model",
                "cubemap_face_size", "trajectory_max_dt", "seed", "sh_degree", "sh_increase_interval", "extent_floor", "extent_from_points",
                "progress_every", "csv_every", "lr", "loss", "render", "init", "densify"});
  TrainConfig c;
  TrainerOptions& o = c.trainer;
  c.iterations = t.get_int("iterations");
  o.reference_iterations = t.get_int("reference_iterations");
  c.budget_slowdown = t.get_double("budget_slowdown");
  c.dataset.hold_out_every = t.get_int("hold_out_every");
  c.dataset.downscale = t.get_int("downscale");
  c.dataset.camera_mode = parse_camera_mode(t.get_string("camera_model"));
  c.dataset.cubemap_face_size = t.get_int("cubemap_face_size");
  c.dataset.trajectory_max_dt = t.get_double("trajectory_max_dt");
  o.seed = static_cast<std::uint64_t>(t.get_int("seed"));
  o.sh_degree = t.get_int("sh_degree");
  o.sh_increase_interval = t.get_int("sh_increase_interval");
  o.extent_floor = static_cast<float>(t.get_double("extent_floor"));
  c.extent_from_points = t.get_bool("extent_from_points");
  c.progress_every = t.get_int("progress_every");
  c.csv_every = t.get_int("csv_every");

  const ConfigSection lr = t.section("lr");
  lr.check_keys({"mean", "mean_final", "mean_delay_mult", "mean_delay_steps", "mean_max_steps", "sh_dc", "sh_rest",
                 "opacity", "log_scale", "quat", "adam_beta1", "adam_beta2", "adam_eps"});
  o.lr.mean = static_cast<float>(lr.get_double("mean"));
  o.mean_lr_final = static_cast<float>(lr.get_double("mean_final"));
  o.mean_lr_delay_mult = static_cast<float>(lr.get_double("mean_delay_mult"));
  o.mean_lr_delay_steps = lr.get_int("mean_delay_steps");
  o.mean_lr_max_steps = lr.get_int("mean_max_steps");
  o.lr.sh_dc = static_cast<float>(lr.get_double("sh_dc"));
  o.lr.sh_rest = static_cast<float>(lr.get_double("sh_rest"));
  o.lr.opacity = static_cast<float>(lr.get_double("opacity"));
  o.lr.log_scale = static_cast<float>(lr.get_double("log_scale"));
  o.lr.quat = static_cast<float>(lr.get_double("quat"));
  o.adam.beta1 = static_cast<float>(lr.get_double("adam_beta1"));
  o.adam.beta2 = static_cast<float>(lr.get_double("adam_beta2"));
  o.adam.eps = static_cast<float>(lr.get_double("adam_eps"));

  const ConfigSection loss = t.section("loss");
  loss.check_keys({"ssim_lambda", "cos_latitude_weighting", "mask_top_fraction", "mask_bottom_fraction"});
  o.loss.ssim_lambda = static_cast<float>(loss.get_double("ssim_lambda"));
  o.loss.cos_latitude_weighting = loss.get_bool("cos_latitude_weighting");
  o.loss.mask_top_fraction = static_cast<float>(loss.get_double("mask_top_fraction"));
  o.loss.mask_bottom_fraction = static_cast<float>(loss.get_double("mask_bottom_fraction"));

  const ConfigSection render = t.section("render");
  render.check_keys({"near", "background", "threads", "eval_dilation"});
  o.render.near = static_cast<float>(render.get_double("near"));
  o.eval_dilation = parse_eval_dilation(render.get_string("eval_dilation"));
  o.render.threads = render.get_int("threads");
  const YAML::Node bg = render.node()["background"];
  if (!bg.IsSequence() || bg.size() != 3)
    throw odgs::InputError(path, bg.Mark().line + 1, "key 'train.render.background' must be a list of 3 numbers");
  for (int k = 0; k < 3; ++k) o.render.background[k] = bg[k].as<float>();

  const ConfigSection init = t.section("init");
  init.check_keys({"knn", "opacity", "min_scale", "max_scale", "random_points", "random_padding"});
  c.init.knn = init.get_int("knn");
  c.init.initial_opacity = static_cast<float>(init.get_double("opacity"));
  c.init.min_scale = static_cast<float>(init.get_double("min_scale"));
  c.init.max_scale = static_cast<float>(init.get_double("max_scale"));
  c.random_points = init.get_int("random_points");
  c.random_padding = static_cast<float>(init.get_double("random_padding"));

  const ConfigSection d = t.section("densify");
  d.check_keys({"start_iteration", "stop_iteration", "interval", "min_interval", "opacity_reset_interval",
                "min_opacity_reset_interval",
                "reset_opacity", "grad_threshold_min", "grad_threshold_max", "grad_threshold_pinhole", "percent_dense",
                "split_count", "prune_min_opacity", "big_prune_after", "prune_max_screen_radius",
                "prune_max_world_size", "max_gaussians", "explained_l1", "weight_prune_interval",
                "weight_prune_views", "min_blend_weight"});
  DensifyOptions& dn = o.densify;
  dn.start_iteration = d.get_int("start_iteration");
  dn.stop_iteration = d.get_int("stop_iteration");
  dn.interval = d.get_int("interval");
  o.min_densify_interval = d.get_int("min_interval");
  dn.opacity_reset_interval = d.get_int("opacity_reset_interval");
  o.min_opacity_reset_interval = d.get_int("min_opacity_reset_interval");
  dn.reset_opacity = static_cast<float>(d.get_double("reset_opacity"));
  dn.grad_threshold_min = static_cast<float>(d.get_double("grad_threshold_min"));
  dn.grad_threshold_max = static_cast<float>(d.get_double("grad_threshold_max"));
  dn.grad_threshold_pinhole = static_cast<float>(d.get_double("grad_threshold_pinhole"));
  dn.percent_dense = static_cast<float>(d.get_double("percent_dense"));
  dn.split_count = d.get_int("split_count");
  dn.min_opacity = static_cast<float>(d.get_double("prune_min_opacity"));
  dn.big_prune_after = d.get_int("big_prune_after");
  dn.max_screen_radius = static_cast<float>(d.get_double("prune_max_screen_radius"));
  dn.max_world_size = static_cast<float>(d.get_double("prune_max_world_size"));
  dn.max_gaussians = static_cast<std::size_t>(std::max(0, d.get_int("max_gaussians")));
  dn.explained_l1 = static_cast<float>(d.get_double("explained_l1"));
  o.weight_prune_interval = d.get_int("weight_prune_interval");
  o.weight_prune_views = d.get_int("weight_prune_views");
  o.min_blend_weight = static_cast<float>(d.get_double("min_blend_weight"));
  if (c.iterations < 1) throw odgs::InputError(path, 0, "key 'train.iterations' must be >= 1");
  if (c.progress_every < 1 || c.csv_every < 1) throw odgs::InputError(path, 0, "train.progress_every and train.csv_every must be >= 1");
  if (!(c.budget_slowdown >= 1.0)) throw odgs::InputError(path, 0, "key 'train.budget_slowdown' must be >= 1");
  try {
    o.check();
    c.dataset.check();
    c.init.max_sh_degree = o.sh_degree;
    c.init.check();
  } catch (const odgs::InputError& e) {
    throw odgs::InputError(path, 0, e.what());
  }
  return c;
}

std::string json_number(double v) {
  if (!std::isfinite(v)) return "null";
  std::ostringstream s;
  s << std::setprecision(8) << v;
  return s.str();
}

std::string json_string(const std::string& v) {
  std::string out = "\"";
  for (char ch : v) {
    if (ch == '"' || ch == '\\') out += '\\';
    if (static_cast<unsigned char>(ch) < 0x20) continue;
    out += ch;
  }
  return out + "\"";
}

std::string views_json(const EvalResult& r) {
  std::string s = "[";
  for (std::size_t i = 0; i < r.views.size(); ++i) {
    const ViewMetrics& m = r.views[i];
    s += std::string(i ? ",\n    " : "\n    ") + "{\"name\": " + json_string(m.name) + ", \"psnr\": " + json_number(m.psnr) +
         ", \"ssim\": " + json_number(m.ssim) + ", \"ws_psnr\": " + json_number(m.ws_psnr) + ", \"loss\": " + json_number(m.loss) + "}";
  }
  return s + (r.views.empty() ? "]" : "\n  ]");
}

std::string format_duration(double s) {
  if (!std::isfinite(s) || s < 0) return "?";
  const long long t = std::llround(s);
  std::ostringstream o;
  if (t >= 3600) o << t / 3600 << "h";
  if (t >= 60) o << (t / 60) % 60 << "m";
  o << t % 60 << "s";
  return o.str();
}

void write_png(const std::string& path, const std::vector<float>& rgb, int w, int h) {
  std::vector<uchar> buf;
  if (!cv::imencode(".png", rgb_to_bgr8(rgb.data(), w, h), buf)) throw std::runtime_error("cannot encode " + path);
  odgs::write_file_atomic(path, std::string(buf.begin(), buf.end()));
}

int run_train(odgs::runtime::Args& a) {
  const SigintGuard sigint;
  const std::string log_dir = a.require("log");
  const std::string out_dir = a.require("out");
  const std::string init_path = a.get("init", "");
  const std::string config_path = a.get("config", odgs::runtime::default_config_path());
  TrainConfig cfg = load_train_config(config_path);
  const bool has_budget = a.has("budget-seconds"), has_iters = a.has("iterations");
  // --eval-only: evaluate (and write) the --init map as it is, without training.
  const bool eval_only = a.flag("eval-only");
  if (eval_only && (has_budget || has_iters || !a.has("init")))
    throw odgs::InputError("odgs train: --eval-only needs --init MAP.ply and no --budget-seconds / --iterations");
  if (has_budget && has_iters) throw odgs::InputError("odgs train: give --budget-seconds or --iterations, not both");
  const double budget = a.get_double("budget-seconds", 0.0);
  if (has_budget && !(budget > 0)) throw odgs::InputError("odgs train: --budget-seconds must be > 0");
  const long long iterations = a.get_int("iterations", cfg.iterations);
  if (iterations < 1) throw odgs::InputError("odgs train: --iterations must be >= 1");
  // Schedules (densification, opacity reset, SH degree, learning-rate decay) are laid out for
  // this many iterations; default: --iterations (or the reference length for budget runs).
  // --schedule-iterations 30000 with --iterations 2000 stops a standard 3DGS run early
  // (OpenSplat's -n instead scales only its split stop and position LR decay, see
  // tools/bench_peer.sh).
  const long long schedule_iterations = a.get_int("schedule-iterations", 0);
  if (schedule_iterations < 0)
    throw odgs::InputError("odgs train: --schedule-iterations must be >= 1 (or 0 for the default)");
  if (a.has("camera-model")) cfg.dataset.camera_mode = parse_camera_mode(a.get("camera-model", "erp"));
  cfg.dataset.trajectory = a.get("trajectory", "");
  cfg.dataset.hold_out_every = static_cast<int>(a.get_int("hold-out-every", cfg.dataset.hold_out_every));
  cfg.dataset.downscale = static_cast<int>(a.get_int("downscale", cfg.dataset.downscale));
  cfg.trainer.seed = static_cast<std::uint64_t>(a.get_int("seed", static_cast<long long>(cfg.trainer.seed)));
  cfg.trainer.render.threads = static_cast<int>(a.get_int("threads", cfg.trainer.render.threads));
  cfg.trainer.densify.max_gaussians =
      static_cast<std::size_t>(a.get_int("max-gaussians", static_cast<long long>(cfg.trainer.densify.max_gaussians)));
  const bool no_images = a.flag("no-images");
  const bool quiet = a.flag("quiet");
  a.finish();
  cfg.trainer.check();

  const auto t_load = std::chrono::steady_clock::now();
  Dataset ds = load_dataset(log_dir, cfg.dataset);
  std::cout << "odgs train: " << ds.kind << " " << ds.source << ": " << ds.num_frames << " frames " << ds.width << "x"
            << ds.height << ", " << ds.train.size() << " training views ("
            << (ds.erp ? to_string(ds.mode) : "pinhole") << "), "
            << ds.test.size() << " held out, " << ds.persp.size() << " perspective views" << std::endl;

  Trainer trainer(cfg.trainer, make_cpu_rasterizer());
  for (auto& v : ds.train) trainer.add_view(std::move(v));
  ds.train.clear();
  std::string init_desc;
  const std::string init_file = !init_path.empty() ? init_path : ds.init_ply;
  if (!init_file.empty()) {
    if (is_gaussian_ply(init_file)) {
      GaussianModel m = load_gaussian_ply(init_file);
      trainer.set_model(std::move(m));
      init_desc = "Gaussian map " + init_file;
    } else {
      const PointCloud pc = read_point_cloud(init_file);
      trainer.set_model(init_from_points(pc, cfg.init, init_file));
      init_desc = std::to_string(pc.xyz.size()) + " points from " + init_file + (pc.has_color() ? "" : " (no colour)");
    }
  } else {
    Eigen::AlignedBox3f box = camera_bounds(trainer.views());
    box.min().array() -= cfg.random_padding;
    box.max().array() += cfg.random_padding;
    trainer.set_model(init_from_points(random_points(box, cfg.random_points, cfg.trainer.seed), cfg.init, "random init"));
    init_desc = std::to_string(cfg.random_points) + " random points in the cameras' box";
  }
  if (cfg.extent_from_points)
    trainer.set_extent(std::max(trainer.extent(), scene_radius(trainer.model(), trainer.views())));
  std::cout << "odgs train: init " << init_desc << "; extent " << trainer.extent() << " m; loaded in "
            << format_duration(std::chrono::duration<double>(std::chrono::steady_clock::now() - t_load).count())
            << std::endl;

  fs::create_directories(out_dir);
  std::ofstream csv(fs::path(out_dir) / "train_log.csv");
  csv << "iteration,seconds,loss,psnr,num_gaussians\n";
  trainer.set_schedule_length(schedule_iterations > 0 ? schedule_iterations
                                                     : (has_budget ? cfg.trainer.reference_iterations : iterations));

  const auto t0 = std::chrono::steady_clock::now();
  double train_seconds = 0.0;
  double loss_acc = 0, psnr_acc = 0;
  int acc_n = 0;
  double prog_loss = 0, prog_psnr = 0;
  int prog_n = 0;
  bool interrupted = false;
  double last_estimate_time = 0;
  long long last_estimate_iter = 0;
  while (!eval_only) {
    if (g_interrupted) {
      interrupted = true;
      break;
    }
    if (!has_budget && trainer.iteration() >= iterations) break;
    if (has_budget && train_seconds >= budget) break;
    const StepResult r = trainer.step();
    train_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    loss_acc += r.loss, psnr_acc += r.psnr, ++acc_n;
    prog_loss += r.loss, prog_psnr += r.psnr, ++prog_n;
    // Budget runs: (re-)estimate the schedule length from the recent speed.
    if (has_budget && (r.iteration == 20 || r.iteration - last_estimate_iter >= 200)) {
      const double rate = (train_seconds - last_estimate_time) / std::max<long long>(1, r.iteration - last_estimate_iter);
      const double slow = r.iteration == 20 ? cfg.budget_slowdown : 1.0;
      const long long est = r.iteration + static_cast<long long>(std::max(0.0, budget - train_seconds) / (rate * slow));
      trainer.set_schedule_length(est);
      last_estimate_time = train_seconds;
      last_estimate_iter = r.iteration;
    }
    if (r.iteration % cfg.csv_every == 0) {
      csv << r.iteration << "," << train_seconds << "," << loss_acc / acc_n << "," << psnr_acc / acc_n << ","
          << r.num_gaussians << "\n";
      loss_acc = psnr_acc = 0, acc_n = 0;
    }
    if (!quiet && r.iteration % cfg.progress_every == 0) {
      const double per_it = train_seconds / r.iteration;
      const double eta = has_budget ? budget - train_seconds : (iterations - r.iteration) * per_it;
      const long long total = has_budget ? trainer.schedule_length() : iterations;
      std::printf("[%6lld/%s%lld %3.0f%%] loss %.4f  psnr %.2f dB  gaussians %zu  %.3f s/it  ETA %s\n", r.iteration,
                  has_budget ? "~" : "", total,
                  100.0 * (has_budget ? train_seconds / budget : static_cast<double>(r.iteration) / iterations),
                  prog_loss / prog_n, prog_psnr / prog_n, r.num_gaussians, per_it, format_duration(eta).c_str());
      std::fflush(stdout);
      prog_loss = prog_psnr = 0, prog_n = 0;
    }
  }
  csv.close();
  const std::string map_path = (fs::path(out_dir) / "map.ply").string();
  trainer.save(map_path);
  if (interrupted) {
    std::ostringstream j;
    j << "{\n  \"interrupted\": true,\n  \"iterations\": " << trainer.iteration() << ",\n  \"train_seconds\": "
      << json_number(train_seconds) << ",\n  \"num_gaussians\": " << trainer.model().size() << "\n}\n";
    odgs::write_file_atomic((fs::path(out_dir) / "checkpoint.json").string(), j.str());
    std::cerr << "odgs train: interrupted at iteration " << trainer.iteration() << "; checkpoint saved to " << map_path
              << " (resume with --init " << map_path << ")" << std::endl;
    return 130;
  }

  // Evaluation (not counted in train_seconds).
  const auto t_eval = std::chrono::steady_clock::now();
  if (!no_images) {
    fs::create_directories(fs::path(out_dir) / "test");
    if (!ds.persp.empty()) fs::create_directories(fs::path(out_dir) / "test_persp");
  }
  auto sink_to = [&](const std::string& sub) -> EvalSink {
    if (no_images) return {};
    return [&, sub](const View& v, const std::vector<float>& rgb) {
      write_png((fs::path(out_dir) / sub / (fs::path(v.name).stem().string() + ".png")).string(), rgb, v.width(), v.height());
    };
  };
  const EvalResult test = trainer.evaluate(ds.test, ds.mode, ds.face_size, sink_to("test"));
  const EvalResult persp = trainer.evaluate(ds.persp, CameraMode::kErp, ds.face_size, sink_to("test_persp"));
  const double eval_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t_eval).count();

  const std::string mode_name = ds.erp ? to_string(ds.mode) : "pinhole";
  const TrainerTimings& tm = trainer.timings();
  const double it = std::max<long long>(1, trainer.iteration());
  std::ostringstream j;
  j << "{\n  \"dataset\": " << json_string(ds.source) << ",\n  \"kind\": " << json_string(ds.kind)
    << ",\n  \"camera_model\": " << json_string(mode_name) << ",\n  \"resolution\": [" << ds.width << ", "
    << ds.height << "],\n  \"face_size\": " << (ds.mode == CameraMode::kCubemap ? std::to_string(ds.face_size) : "null")
    << ",\n  \"init\": " << json_string(init_desc) << ",\n  \"iterations\": " << trainer.iteration()
    << ",\n  \"train_seconds\": " << json_number(train_seconds) << ",\n  \"seconds_per_iteration\": "
    << json_number(train_seconds / it) << ",\n  \"eval_seconds\": " << json_number(eval_seconds)
    << ",\n  \"num_gaussians\": " << trainer.model().size() << ",\n  \"num_train_views\": " << trainer.views().size()
    << ",\n  \"num_test_views\": " << ds.test.size() << ",\n  \"psnr\": " << json_number(test.psnr)
    << ",\n  \"ssim\": " << json_number(test.ssim) << ",\n  \"ws_psnr\": " << json_number(test.ws_psnr)
    << ",\n  \"persp_psnr\": " << json_number(persp.psnr) << ",\n  \"persp_ssim\": " << json_number(persp.ssim)
    << ",\n  \"loss\": " << json_number(test.loss) << ",\n  \"persp_loss\": " << json_number(persp.loss)
    << ",\n  \"loss_definition\": \"(1 - l) L1 + l (1 - SSIM), l = " << cfg.trainer.loss.ssim_lambda
    << ", uniform pixel weights\",\n  \"downscale\": " << cfg.dataset.downscale
    << ",\n  \"lpips\": null,\n  \"time_breakdown_s_per_it\": {\"render\": " << json_number(tm.render / it)
    << ", \"loss\": " << json_number(tm.loss / it) << ", \"backward\": " << json_number(tm.backward / it)
    << ", \"optimizer\": " << json_number(tm.optimizer / it) << ", \"densify\": " << json_number(tm.densify / it)
    << "},\n  \"test_views\": " << views_json(test) << ",\n  \"persp_views\": " << views_json(persp) << "\n}\n";
  odgs::write_file_atomic((fs::path(out_dir) / "metrics.json").string(), j.str());

  const std::string test_label = ds.erp ? "held-out ERP    " : "held-out frames ";
  std::ostringstream s;
  s << std::fixed << std::setprecision(2);
  s << "odgs train summary (" << ds.source << ", " << mode_name << ", " << ds.width << "x" << ds.height << ")\n"
    << "  iterations      " << trainer.iteration() << " in " << train_seconds << " s (" << std::setprecision(3)
    << train_seconds / it << " s/it: render " << tm.render / it << ", loss " << tm.loss / it << ", backward "
    << tm.backward / it << ", adam " << tm.optimizer / it << ", densify " << tm.densify / it << ")\n"
    << std::setprecision(2) << "  gaussians       " << trainer.model().size() << "\n"
    << "  " << test_label
    << (test.empty() ? std::string("n/a")
                     : "PSNR " + json_number(test.psnr) + " dB, SSIM " + json_number(test.ssim) +
                           (std::isfinite(test.ws_psnr) ? ", WS-PSNR " + json_number(test.ws_psnr) + " dB" : "") +
                           ", loss " + json_number(test.loss))
    << " (" << ds.test.size() << " frames)\n"
    << "  perspective     " << (persp.empty() ? std::string("n/a") : "PSNR " + json_number(persp.psnr) + " dB, SSIM " +
                                                                         json_number(persp.ssim))
    << " (" << ds.persp.size() << " views, no fine-tuning)\n"
    << "  LPIPS           not computed (no network weights offline)\n"
    << "  outputs         " << map_path << ", metrics.json, train_log.csv" << (no_images ? "" : ", test/") << "\n";
  odgs::write_file_atomic((fs::path(out_dir) / "summary.txt").string(), s.str());
  std::cout << s.str();
  return 0;
}

}  // namespace

ODGS_COMMAND(odgs::runtime::Command{
    "train", "fit a Gaussian-splatting map to a posed ERP log (ODGS) or transforms.json",
    "odgs train --log DIR|transforms.json --out OUT [--init PLY] [--budget-seconds S | --iterations N]\n"
    "           [--camera-model erp|cubemap] [--trajectory TUM] [--config YAML] [--seed N] [--threads N]\n"
    "           [--hold-out-every N] [--downscale N] [--max-gaussians N] [--schedule-iterations N]\n"
    "           [--no-images] [--quiet] [--eval-only]\n"
    "  --log             360VO-style log (images/, gt.txt, persp/) or nerfstudio transforms.json\n"
    "  --init            initial points: PLY with x y z [red green blue] (ASCII or binary), or a 3DGS map to\n"
    "                    continue from; default: the transforms.json ply_file_path, else random points\n"
    "  --budget-seconds  wall-clock training budget (evaluation and saving excluded)\n"
    "  --iterations      iteration count (default train.iterations of the config)\n"
    "  --camera-model    erp (ODGS) or cubemap (3DGS on the 6 cube faces; evaluated stitched back to ERP)\n"
    "  --trajectory      TUM file of camera-to-world poses overriding gt.txt (matched by timestamp)\n"
    "  --eval-only       evaluate the --init map without training (metrics.json, test images)\n"
    "  --downscale       reduce the frames by this integer factor (area averaging, intrinsics scaled)\n"
    "  --schedule-iterations  run length the densification / opacity-reset / SH / learning-rate schedules\n"
    "                    are laid out for (default: --iterations, or train.reference_iterations with a\n"
    "                    budget); e.g. --iterations 2000 --schedule-iterations 30000 = the first 2000\n"
    "                    iterations of a standard 3DGS run\n"
    "Writes OUT/map.ply (INRIA 3DGS layout), OUT/metrics.json, OUT/summary.txt, OUT/train_log.csv\n"
    "(loss, PSNR and Gaussian count over time), OUT/test/<frame>.png and OUT/test_persp/<view>.png.\n"
    "Ctrl-C saves OUT/map.ply as a checkpoint and exits with code 130.",
    [](odgs::runtime::Args& a) -> int { return run_train(a); }});
