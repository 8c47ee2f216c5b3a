// odgs map: the mapping node (capture -> front end -> incremental ODGS mapper) on a replay
// (default: the bundled synthetic room) or a live V4L2 camera. The work is MappingNode
// (runtime/src/node.h); this file parses flags and prints.
#include <cstdlib>
#include <filesystem>
#include <optional>
#include <iostream>
#include <memory>
#include <string>

#include "command.h"
#include "config_bind.h"
#include "config_bind_node.h"
#include "default_data.h"
#include "node.h"
#include "odgs/capture/error.h"
#include "odgs/capture/replay_source.h"
#include "odgs/capture/v4l2_source.h"
#include "odgs/capture/v4l2_sys.h"
#include "odgs/splat/ply.h"
#include "stop_signal.h"

namespace fs = std::filesystem;

namespace {

std::unique_ptr<odgs::FrameSource> open_source(const std::string& log, const std::string& device, bool realtime,
                                               double speed, const odgs::runtime::ConfigSection& root, bool quiet) {
  if (!device.empty()) {
    odgs::V4l2Options o = odgs::runtime::bind_capture(root);
    o.device = device;
    o.check();
    return std::make_unique<odgs::V4l2Source>(std::make_shared<odgs::KernelV4l2Sys>(), o);
  }
  odgs::ReplayOptions replay;
  replay.verbose = !quiet;
  replay.with_depth = true;  // held-out depth error when the log has depth/
  std::unique_ptr<odgs::FrameSource> src = odgs::open_replay(log, replay, odgs::runtime::bind_log(root));
  if (realtime) src = odgs::make_real_time(std::move(src), speed);
  return src;
}

int run_map(odgs::runtime::Args& a) {
  std::string log = a.get("log", "");
  const std::string device = a.get("device", "");
  const std::string out = a.get("out", "out/map");
  const std::string poses = a.get("poses", "track");
  const std::string config = a.get("config", odgs::runtime::default_config_path());
  const bool realtime = a.flag("realtime");
  const double speed = a.get_double("speed", 1.0);
  const bool quiet = a.flag("quiet");
  const bool no_images = a.flag("no-images");
  const double refine_seconds = a.get_double("refine-seconds", -1);
  const long long refine_iterations = a.get_int("refine-iterations", -1, -1, 100000000);
  const double camera_height = a.get_double("camera-height", -1);
  const long long max_frames = a.get_int("max-frames", 0, 0, 1000000000);
  const long long seed = a.get_int("seed", -1, -1, 1LL << 62);
  const long long threads = a.get_int("threads", -1, -1, 1024);
  const std::string backend_flag = a.get("backend", "");
  const std::string resume = a.get("resume", "");
  const std::optional<std::string> serve = a.flag_or_value("serve");
  const bool has_bind = a.has("bind");
  const std::string serve_bind = a.get("bind", "");
  a.finish();
  if (!log.empty() && !device.empty()) throw odgs::InputError("odgs map: give --log or --device, not both");
  if (!device.empty() && poses == "gt") throw odgs::InputError("odgs map: --poses gt needs a log with gt.txt, not a live camera");
  if (!(speed > 0)) throw odgs::InputError("odgs map: --speed must be > 0");
  if (log.empty() && device.empty()) log = odgs::runtime::ensure_default_log(!quiet);

  const odgs::runtime::ConfigSection root = odgs::runtime::load_checked_config(config);
  odgs::runtime::TrainConfig train = odgs::runtime::bind_train(root);
  odgs::slam::TrackerOptions tracker = odgs::runtime::bind_tracker(root);
  odgs::splat::MapperOptions mapper = odgs::runtime::bind_mapper(root);
  odgs::runtime::NodeOptions node = odgs::runtime::bind_node(root);
  node.out_dir = out;
  node.poses = poses;
  node.realtime = realtime || !device.empty();
  node.quiet = quiet;
  node.write_images = !no_images;
  node.max_frames = max_frames;
  node.hold_out_every = train.dataset.hold_out_every;
  if (refine_seconds >= 0) node.refine_seconds = refine_seconds;
  if (refine_iterations >= 0) node.refine_iterations = static_cast<int>(refine_iterations);
  node.camera_height = camera_height >= 0 ? camera_height : tracker.camera_height;
  if (seed >= 0) train.trainer.seed = mapper.seed = static_cast<std::uint64_t>(seed);
  if (threads >= 0) train.trainer.render.threads = static_cast<int>(threads);
  if (!log.empty() && fs::exists(fs::path(log) / "images")) node.log_dir = log;
  if (serve) {
    if (node.serve_port < 0) node.serve_port = 8090;
    if (!serve->empty()) {
      char* end = nullptr;
      const long p = std::strtol(serve->c_str(), &end, 10);
      if (*end != '\0' || p < 0 || p > 65535) throw odgs::InputError("odgs map: --serve takes a port in [0, 65535], got '" + *serve + "'");
      node.serve_port = static_cast<int>(p);
    }
  }
  if (has_bind) {
    if (node.serve_port < 0) throw odgs::InputError("odgs map: --bind needs --serve (or node.serve_port in the config)");
    node.serve_bind = serve_bind;
  }
  node.check();

  std::unique_ptr<odgs::FrameSource> source = open_source(log, device, node.realtime, speed, root, quiet);
  const odgs::runtime::SignalStopGuard signals;
  // --backend, else the config's train.render.backend (the mapper and the node's render service).
  const std::string backend = backend_flag.empty() ? train.render_backend : backend_flag;
  odgs::runtime::MappingNode n(node, tracker, mapper, train.trainer, backend);
  if (!resume.empty()) {
    if (node.realtime)
      throw odgs::InputError("odgs map: --resume needs a deterministic replay (stream indices of a live or real-time source "
                             "depend on its drops)");
    const fs::path ckpt = fs::path(resume) / "checkpoint.odgs";
    if (!fs::exists(ckpt)) throw odgs::InputError(ckpt.string(), 0, "--resume: no checkpoint here");
    n.resume(odgs::splat::load_checkpoint(ckpt.string()));
  }
  if (poses == "gt") {
    const fs::path ply = fs::path(log) / "points3d.ply";
    if (!fs::exists(ply)) throw odgs::InputError(ply.string(), 0, "--poses gt seeds the map from the log's points3d.ply, which is missing");
    n.set_ground_truth_points(odgs::splat::read_point_cloud(ply.string()));
  }
  const odgs::runtime::NodeResult r = n.run(*source, signals.token());
  std::cerr << "odgs map: " << (r.exit_code == 0 ? "map written to " : "interrupted; outputs written to ") << out
            << " (map.ply, trajectory.tum, report.json)\n";
  return r.exit_code;
}

}  // namespace

ODGS_COMMAND(odgs::runtime::Command{
    "map", "the mapping node: front end + incremental ODGS mapper on a log, a replay or a live camera",
    "odgs map [--log DIR | --device /dev/videoN] [--out DIR=out/map] [--poses track|gt] [--realtime [--speed X]]\n"
    "         [--refine-seconds S | --refine-iterations N] [--camera-height M] [--config YAML] [--seed N]\n"
    "         [--threads N] [--backend auto|cpu|cuda] [--max-frames N] [--resume OUT] [--no-images] [--quiet]\n"
    "         [--serve [PORT=8090] [--bind ADDR]]\n"
    "  --log DIR         any replay source: 360VO log, EuRoC folder (odgs record), folder with\n"
    "                    timestamps.txt, ERP video; default: the bundled synthetic room (rendered into\n"
    "                    the cache directory on first use; $ODGS_CACHE_DIR overrides the location)\n"
    "  --device PATH     a live V4L2 360-degree camera (capture: section of the config); implies real time\n"
    "  --poses track     poses from the front end (default); 'gt' uses the log's gt.txt and seeds\n"
    "                    the map from its points3d.ply (ablation)\n"
    "  --realtime        release the replay on its timestamps (x --speed); frames are dropped when\n"
    "                    tracking or mapping lags, as with a live camera. Default: deterministic, every\n"
    "                    frame, a fixed mapper schedule, the same output every run\n"
    "  --refine-seconds  refinement at the end for this long (default node.refine_iterations iterations)\n"
    "  --serve [PORT]    the render service (odgs serve --help) while mapping, from snapshots the mapper\n"
    "                    publishes about once a second and with the final map; stops when the node ends.\n"
    "                    Loopback unless --bind names another address; 0 = any free port (printed)\n"
    "  --resume OUT      continue from OUT/checkpoint.odgs (same source and config; the frames it had\n"
    "                    consumed run through the front end again, then mapping goes on)\n"
    "  --camera-height   metres above the floor (slam.camera_height): the map is scaled to metres\n"
    "Every 8th frame (train.hold_out_every) is tracked but never trained on; it is evaluated at its\n"
    "pose refined against the map. Writes OUT/map.ply (INRIA layout), OUT/trajectory.tum (every posed\n"
    "frame), OUT/keyframes/, OUT/report.json + report.md, OUT/test/*.png, OUT/test_persp/*.png and\n"
    "OUT/checkpoint.odgs. Ctrl-C / SIGTERM stops, writes the outputs and exits with 130.",
    run_map});
