// odgs map: the main job. Builds a Gaussian map from a 360VO-style log (by default the
// bundled synthetic room, rendered on first use): optionally estimates the poses with the
// front end (`odgs track`), then trains the ODGS map (`odgs train`) within a time budget.
// Stages are the same code paths as the individual subcommands, run in sequence.
#include <filesystem>
#include <iostream>
#include <string>
#include <vector>

#include "command.h"
#include "default_data.h"
#include "odgs/capture/error.h"

namespace fs = std::filesystem;

namespace {

int run_stage(const std::string& name, std::vector<std::string> words) {
  const auto& cmds = odgs::runtime::commands();
  const auto it = cmds.find(name);
  if (it == cmds.end()) throw odgs::InputError("odgs map: stage '" + name + "' is not built into this binary");
  words.insert(words.begin(), name);
  std::vector<char*> argv;
  for (auto& w : words) argv.push_back(w.data());
  std::cerr << "odgs map: running odgs";
  for (const auto& w : words) std::cerr << " " << w;
  std::cerr << "\n";
  odgs::runtime::Args args(static_cast<int>(argv.size()), argv.data());
  return it->second.run(args);
}

int run_map(odgs::runtime::Args& a) {
  std::string log = a.get("log", "");
  const std::string out = a.get("out", "out/map");
  const std::string poses = a.get("poses", "gt");
  const std::string budget = a.get("budget-seconds", "120");
  const std::string config = a.get("config", "");
  const bool quiet = a.flag("quiet");
  a.finish();
  if (poses != "gt" && poses != "track") throw odgs::InputError("odgs map: --poses must be gt or track, got '" + poses + "'");
  if (log.empty()) log = odgs::runtime::ensure_default_log(!quiet);
  fs::create_directories(out);

  std::vector<std::string> train = {"--log", log, "--out", (fs::path(out)).string(), "--budget-seconds", budget};
  if (!config.empty()) {
    train.push_back("--config");
    train.push_back(config);
  }
  if (quiet) train.push_back("--quiet");
  if (poses == "track") {
    const std::string track_out = (fs::path(out) / "track").string();
    const int rc = run_stage("track", {"--log", log, "--out", track_out});
    if (rc != 0) return rc;
    train.insert(train.end(), {"--trajectory", (fs::path(track_out) / "trajectory.tum").string(), "--init",
                               (fs::path(track_out) / "points3d.ply").string()});
  } else if (fs::exists(fs::path(log) / "points3d.ply")) {
    train.insert(train.end(), {"--init", (fs::path(log) / "points3d.ply").string()});
  }
  const int rc = run_stage("train", train);
  if (rc == 0) std::cerr << "odgs map: map written to " << (fs::path(out) / "map.ply").string() << "\n";
  return rc;
}

}  // namespace

ODGS_COMMAND(odgs::runtime::Command{
    "map", "build a Gaussian map from a log (default: the bundled synthetic room)",
    "odgs map [--log DIR] [--out DIR=out/map] [--poses gt|track] [--budget-seconds S=120] [--config YAML] [--quiet]\n"
    "  --log DIR         360VO-style log; default: the bundled synthetic room (rendered into the\n"
    "                    cache directory on first use; $ODGS_CACHE_DIR overrides the location)\n"
    "  --poses gt        train with the log's gt.txt poses; 'track' estimates them with the front\n"
    "                    end first (odgs track) and initialises from its triangulated points\n"
    "  --budget-seconds  training wall-clock budget\n"
    "Writes OUT/map.ply, OUT/metrics.json (PSNR/SSIM/WS-PSNR on held-out frames) and OUT/test*/.",
    run_map});
