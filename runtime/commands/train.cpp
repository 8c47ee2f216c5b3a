// odgs train: fits a Gaussian map to a posed 360VO log or transforms.json (thin CLI over
// odgs::splat::Trainer), evaluates it on the held-out frames and perspective views, and
// writes OUT/map.ply, OUT/metrics.json, OUT/summary.txt, OUT/train_log.csv, OUT/test/*.png,
// OUT/test_persp/*.png.
#include <opencv2/imgcodecs.hpp>

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <optional>

#include "command.h"
#include "output_dir.h"
#include "config.h"
#include "config_bind.h"
#include "odgs/capture/error.h"
#include "odgs/capture/log_io.h"
#include "odgs/splat/dataset.h"
#include "odgs/splat/init.h"
#include "odgs/splat/ply.h"
#include "odgs/splat/rasterizer.h"
#include "odgs/splat/trainer.h"
#include "stop_signal.h"
#include "map_depth_eval.h"
#include "training_report.h"
#include "training_floor.h"
#include "training_run.h"

namespace fs = std::filesystem;
using namespace odgs::splat;
using namespace odgs::runtime;

namespace {

// The command line of one `odgs train`, over the configuration it overrides.
struct TrainJob {
  std::string log_dir, out_dir, init_path;
  TrainConfig cfg;
  TrainingRunOptions run;
  bool eval_only = false;  // evaluate (and write) the --init map as it is, without training
  bool images = true;
};

TrainJob parse_train_args(Args& a) {
  TrainJob job;
  job.log_dir = a.require("log");
  job.out_dir = a.require("out");
  job.init_path = a.get("init", "");
  job.cfg = bind_train(load_checked_config(a.get("config", default_config_path())));
  TrainConfig& cfg = job.cfg;
  const bool has_budget = a.has("budget-seconds"), has_iters = a.has("iterations");
  job.eval_only = a.flag("eval-only");
  if (job.eval_only && (has_budget || has_iters || !a.has("init")))
    throw odgs::InputError("odgs train: --eval-only needs --init MAP.ply and no --budget-seconds / --iterations");
  if (has_budget && has_iters) throw odgs::InputError("odgs train: give --budget-seconds or --iterations, not both");
  job.run.budget_seconds = a.get_double("budget-seconds", 0.0);
  if (has_budget && !(job.run.budget_seconds > 0)) throw odgs::InputError("odgs train: --budget-seconds must be > 0");
  job.run.iterations = a.get_int("iterations", cfg.iterations, 1, 100000000);
  if (job.run.iterations < 1) throw odgs::InputError("odgs train: --iterations must be >= 1");
  // --schedule-iterations 30000 with --iterations 2000 stops a standard 3DGS run early
  // (OpenSplat's -n instead scales only its split stop and position LR decay, see
  // `odgs bench --only peer`, bench/src/peer_section.cpp).
  job.run.schedule_iterations = a.get_int("schedule-iterations", 0, 0, 100000000);
  if (job.run.schedule_iterations < 0)
    throw odgs::InputError("odgs train: --schedule-iterations must be >= 1 (or 0 for the default)");
  if (a.has("camera-model")) cfg.dataset.camera_mode = parse_camera_mode(a.get("camera-model", "erp"));
  cfg.dataset.trajectory = a.get("trajectory", "");
  cfg.dataset.hold_out_every = static_cast<int>(a.get_int("hold-out-every", cfg.dataset.hold_out_every, 0, 1000000));
  cfg.dataset.downscale = static_cast<int>(a.get_int("downscale", cfg.dataset.downscale, 1, 64));
  cfg.trainer.seed = static_cast<std::uint64_t>(a.get_int("seed", static_cast<long long>(cfg.trainer.seed), 0, 1LL << 62));
  cfg.trainer.render.threads = static_cast<int>(a.get_int("threads", cfg.trainer.render.threads, 0, 1024));
  cfg.trainer.densify.max_gaussians =
      static_cast<std::size_t>(a.get_int("max-gaussians", static_cast<long long>(cfg.trainer.densify.max_gaussians), 0, 1000000000));
  cfg.render_backend = a.get("backend", cfg.render_backend);
  job.images = !a.flag("no-images");
  job.run.quiet = a.flag("quiet");
  a.finish();
  make_rasterizer(cfg.render_backend);  // a backend that cannot run here fails before the log is read
  job.run.budget_slowdown = cfg.budget_slowdown;
  job.run.progress_every = cfg.progress_every;
  job.run.csv_every = cfg.csv_every;
  cfg.check();
  return job;
}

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

// What init_model() did.
struct InitOutcome {
  std::string desc;                                   // metrics.json "init"
  std::optional<odgs::runtime::TrainingFloor> floor;  // train.floor.fit with a point cloud
  std::size_t range_samples = 0;                      // attached to the views (train.loss.depth_weight > 0)
};

// The initial model: a 3DGS map to continue from, a point cloud, or random points in the
// cameras' box (init_file empty). A point cloud also gives the floor bound its plane
// (train.floor.fit) and, with train.loss.depth_weight > 0, the views their range samples.
InitOutcome init_model(Trainer& trainer, const TrainConfig& cfg, const std::string& init_file) {
  InitOutcome o;
  std::string& desc = o.desc;
  if (init_file.empty()) {
    Eigen::AlignedBox3f box = camera_bounds(trainer.views());
    box.min().array() -= cfg.random_padding;
    box.max().array() += cfg.random_padding;
    trainer.set_model(init_from_points(random_points(box, cfg.random_points, cfg.trainer.seed), cfg.init, "random init"));
    desc = std::to_string(cfg.random_points) + " random points in the cameras' box";
  } else if (is_gaussian_ply(init_file)) {
    trainer.set_model(load_gaussian_ply(init_file));
    desc = "Gaussian map " + init_file;
  } else {
    const PointCloud pc = read_point_cloud(init_file);
    trainer.set_model(init_from_points(pc, cfg.init, init_file));
    desc = std::to_string(pc.xyz.size()) + " points from " + init_file + (pc.has_color() ? "" : " (no colour)");
    if (cfg.fit_floor) {
      o.floor = odgs::runtime::fit_training_floor(pc, trainer.views());
      trainer.set_floor_plane(o.floor->plane);
    }
    if (cfg.trainer.loss.depth_weight > 0) o.range_samples = trainer.attach_range_samples(pc.xyz, cfg.init.knn);
  }
  if (cfg.extent_from_points)
    trainer.set_extent(std::max(trainer.extent(), scene_radius(trainer.model(), trainer.views())));
  return o;
}

void write_png(const std::string& path, const std::vector<float>& rgb, int w, int h) {
  std::vector<uchar> buf;
  if (!cv::imencode(".png", rgb_to_bgr8(rgb.data(), w, h), buf)) throw std::runtime_error("cannot encode " + path);
  odgs::write_file_atomic(path, std::string(buf.begin(), buf.end()));
}

// Scores the held-out frames and the perspective views, writing their renders to
// OUT/test/ and OUT/test_persp/ unless images are off.
std::pair<EvalResult, EvalResult> evaluate(Trainer& trainer, const Dataset& ds, const std::string& out_dir, bool images) {
  if (images) {
    fs::create_directories(fs::path(out_dir) / "test");
    if (!ds.persp.empty()) fs::create_directories(fs::path(out_dir) / "test_persp");
  }
  auto sink_to = [&](const std::string& sub) -> EvalSink {
    if (!images) return {};
    return [&, sub](const View& v, const std::vector<float>& rgb) {
      write_png((fs::path(out_dir) / sub / (fs::path(v.name).stem().string() + ".png")).string(), rgb, v.width(), v.height());
    };
  };
  EvalResult test = trainer.evaluate(ds.test, ds.mode, ds.face_size, sink_to("test"));
  EvalResult persp = trainer.evaluate(ds.persp, CameraMode::kErp, ds.face_size, sink_to("test_persp"));
  return {std::move(test), std::move(persp)};
}

double seconds_since(std::chrono::steady_clock::time_point t) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t).count();
}

int run_train(Args& a) {
  // Ctrl-C (or SIGTERM) during loading or training ends the run with a checkpoint.
  const SignalStopGuard stop_guard;
  TrainJob job = parse_train_args(a);
  // Before any work: a folder the map cannot be written to fails now, not after the budget.
  prepare_output_dir(job.out_dir);
  remove_stale_outputs(job.out_dir, {"checkpoint.json", "metrics.json"});
  const auto t_load = std::chrono::steady_clock::now();
  Dataset ds = load_dataset(job.log_dir, job.cfg.dataset);
  std::cout << "odgs train: " << ds.kind << " " << ds.source << ": " << ds.num_frames << " frames " << ds.width << "x"
            << ds.height << ", " << ds.train.size() << " training views ("
            << (ds.erp ? to_string(ds.mode) : "pinhole") << "), "
            << ds.test.size() << " held out, " << ds.persp.size() << " perspective views" << std::endl;

  Trainer trainer(job.cfg.trainer, make_rasterizer(job.cfg.render_backend));
  for (auto& v : ds.train) trainer.add_view(std::move(v));
  ds.train.clear();
  const InitOutcome init = init_model(trainer, job.cfg, !job.init_path.empty() ? job.init_path : ds.init_ply);
  std::cout << "odgs train: init " << init.desc << "; extent " << trainer.extent() << " m; loaded in "
            << format_duration(seconds_since(t_load)) << std::endl;
  if (init.floor) std::cout << "odgs train: " << describe(*init.floor) << std::endl;
  if (job.cfg.trainer.loss.depth_weight > 0 && init.range_samples == 0)
    std::cerr << "odgs train: warning: train.loss.depth_weight is " << job.cfg.trainer.loss.depth_weight
              << " but no view has a range sample (they come from --init as a point cloud; init: " << init.desc
              << "); the range term is inactive" << std::endl;
  else if (job.cfg.trainer.loss.depth_weight > 0)
    std::cout << "odgs train: " << init.range_samples << " range samples from the initial cloud over "
              << trainer.views().size() << " views (train.loss.depth_weight " << job.cfg.trainer.loss.depth_weight
              << (job.cfg.trainer.loss.depth_per_layer ? ", per layer" : ", expected range") << ")" << std::endl;

  std::ofstream csv(fs::path(job.out_dir) / "train_log.csv");
  write_training_csv_header(csv);
  TrainingRunResult run;
  if (!job.eval_only) run = run_training(trainer, job.run, stop_guard.token(), &csv);
  csv.close();
  const std::string map_path = (fs::path(job.out_dir) / "map.ply").string();
  trainer.save(map_path);
  if (run.interrupted) {
    write_checkpoint_json((fs::path(job.out_dir) / "checkpoint.json").string(), trainer, run);
    std::cerr << "odgs train: interrupted at iteration " << trainer.iteration() << "; checkpoint saved to " << map_path
              << " (resume with --init " << map_path << ")" << std::endl;
    return 130;
  }

  // Evaluation (not counted in train_seconds).
  const auto t_eval = std::chrono::steady_clock::now();
  // Held-out frames' gains were never trained: fitted against the map (3 numbers per frame).
  if (job.cfg.trainer.exposure.optimise) trainer.fit_evaluation_exposures(&ds.test, &ds.persp);
  const auto [test, persp] = evaluate(trainer, ds, job.out_dir, job.images);
  MetricsReportInfo info = metrics_report_info(ds, job.cfg.dataset.downscale);
  info.init = init.desc;
  info.floor = init.floor;
  info.range_samples = init.range_samples;
  if (job.cfg.trainer.exposure.optimise)
    for (const View& v : ds.test) info.held_out_exposures.emplace_back(v.name, v.exposure);
  info.train_seconds = run.seconds;
  info.map_path = map_path;
  info.images = job.images;
  if (ds.kind == "360vo")
    info.depth = odgs::runtime::held_out_depth(trainer.model(), ds.source, job.cfg.dataset.hold_out_every,
                                               job.cfg.dataset.trajectory, job.cfg.trainer.render.threads);
  info.eval_seconds = seconds_since(t_eval);
  std::cout << write_metrics_report(job.out_dir, trainer, info, test, persp);
  return 0;
}

}  // namespace

ODGS_COMMAND(odgs::runtime::Command{
    "train", "fit a Gaussian-splatting map to a posed ERP log (ODGS) or transforms.json",
    "odgs train --log DIR|transforms.json --out OUT [--init PLY] [--budget-seconds S | --iterations N]\n"
    "           [--camera-model erp|cubemap] [--trajectory TUM] [--config YAML] [--seed N] [--threads N]\n"
    "           [--hold-out-every N] [--downscale N] [--max-gaussians N] [--schedule-iterations N]\n"
    "           [--backend auto|cpu|cuda] [--no-images] [--quiet] [--eval-only]\n"
    "  --log             360VO-style log (images/, gt.txt, persp/) or nerfstudio transforms.json\n"
    "  --init            initial points: PLY with x y z [red green blue] (ASCII or binary), or a 3DGS map to\n"
    "                    continue from; default: the transforms.json ply_file_path, else random points\n"
    "  --budget-seconds  wall-clock training budget (evaluation and saving excluded)\n"
    "  --iterations      iteration count (default train.iterations of the config)\n"
    "  --camera-model    erp (ODGS) or cubemap (3DGS on the 6 cube faces; evaluated stitched back to ERP)\n"
    "  --backend         rasterizer: auto (cuda when built and a GPU answers, else cpu; default train.render.backend), cpu, cuda\n"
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
    [](Args& a) -> int { return run_train(a); }});
