// odgs bench, peer section: side by side with OpenSplat's CPU trainer (peers.md §1.5). The
// re-created peer scene (`odgs synth --scene spheres`: 40 pinhole cameras 640x480 on a ring,
// 20k points) trained N iterations at 160x120 (--downscale 4) with OpenSplat's `-n N` schedule
// semantics (densify until N/2, position rate decayed over N), one camera held out and the
// others trained, as `opensplat DIR --cpu -n N --val --val-image NAME`. Figures: held-out loss
// (0.8 L1 + 0.2 D-SSIM, OpenSplat's validation loss), PSNR, SSIM, Gaussians, seconds.
#include <yaml-cpp/yaml.h>

#include <filesystem>
#include <fstream>

#include "config.h"
#include "odgs/capture/log_io.h"
#include "runner.h"

namespace fs = std::filesystem;

namespace odgs::bench {

namespace {

// The children's config with OpenSplat's -n N schedule: clone/split until N/2, the position
// learning rate decayed over N steps (the other schedule numbers already equal OpenSplat's).
void write_peer_config(const std::string& base, int iterations, const fs::path& out) {
  YAML::Node root = YAML::LoadFile(base);
  YAML::Node train = root["train"];
  if (!train || !train["densify"] || !train["densify"]["stop_iteration"] || !train["lr"] || !train["lr"]["mean_max_steps"])
    throw std::runtime_error(base + ": no train.densify.stop_iteration or train.lr.mean_max_steps to set for the peer schedule");
  train["densify"]["stop_iteration"] = iterations / 2;
  train["lr"]["mean_max_steps"] = iterations;
  YAML::Emitter e;
  e << root;
  write_file_atomic(out.string(), std::string(e.c_str()) + "\n");
}

// A copy of the scene whose transforms.json lists camera `held_out` first, so that
// --hold-out-every <frames> holds out that camera alone (images and points are links).
int write_held_out_view(const fs::path& scene, int held_out, const fs::path& out) {
  fs::create_directories(out);
  for (const char* link : {"images", "points.ply"}) {
    std::error_code ec;
    fs::remove(out / link, ec);
    fs::create_symlink(fs::absolute(scene / link), out / link);
  }
  Json t = read_json_file((scene / "transforms.json").string());
  Json& frames = t["frames"];
  const int n = static_cast<int>(frames.size());
  if (held_out < 0 || held_out >= n)
    throw std::runtime_error("peer: held-out camera " + std::to_string(held_out) + " is not one of the " +
                             std::to_string(n) + " cameras");
  Json rotated = Json::array();
  for (int i = 0; i < n; ++i) rotated.push_back(frames[(i + held_out) % n]);
  frames = rotated;
  write_file_atomic((out / "transforms.json").string(), t.dump(2) + "\n");
  return n;
}

}  // namespace

Json run_peer_section(Runner& runner) {
  const BenchOptions& o = runner.options();
  Json rows = Json::array();
  const fs::path root = fs::path(o.out_dir) / "runs" / "peer";
  const fs::path scene = root / "spheres";
  Json status;
  if (!fs::exists(scene / "transforms.json")) {
    if (!runner.run_odgs("peer: odgs synth --scene spheres", {"synth", "--scene", "spheres", "--out", scene.string(), "--quiet"},
                         root / "synth", false, status)) {
      rows.push_back(status);
      return rows;
    }
  }
  const int iterations = o.peer_iterations;
  const fs::path cfg = root / "opensplat_schedule.yaml";
  try {
    write_peer_config(o.config.empty() ? runtime::default_config_path() : o.config, iterations, cfg);
  } catch (const std::exception& e) {
    runner.fail("peer config", e.what(), status);
    rows.push_back(status);
    return rows;
  }
  for (int view : o.peer_views) {
    if (runner.stopped()) break;
    Json row;
    row["held_out_camera"] = view;
    row["iterations"] = iterations;
    const fs::path data = root / ("spheres_val" + std::to_string(view));
    const fs::path dir = root / ("val" + std::to_string(view));
    const std::string label = "peer spheres held-out camera " + std::to_string(view);
    try {
      const int n = write_held_out_view(scene, view, data);
      // --config is the peer schedule (written above from the options' config).
      const std::vector<std::string> argv = {o.odgs_exe, "train", "--log", data.string(), "--out", dir.string(), "--iterations",
                                       std::to_string(iterations), "--schedule-iterations", "30000", "--downscale", "4",
                                       "--hold-out-every", std::to_string(n), "--config", cfg.string(), "--no-images",
                                       "--quiet"};
      if (!runner.run_program(label, argv, dir, row)) {
        rows.push_back(row);
        continue;
      }
      const Json m = read_json_file((dir / "metrics.json").string());
      copy_numbers(m, std::vector<std::string>{"num_train_views", "num_gaussians", "loss", "psnr", "ssim", "train_seconds"},
                   row);
    } catch (const std::exception& e) {
      runner.fail(label, e.what(), row);
    }
    rows.push_back(row);
  }
  return rows;
}

}  // namespace odgs::bench
