#pragma once
// `odgs bench`: speed against error in one command. Runs the project's own commands as child
// processes (odgs train / track / map, so every run starts from a fresh process and is
// measured as a user would run it) and the Google Benchmark programs (bench_rasterizer,
// bench_serve), reads back what each wrote (metrics.json, track.json, report.json, the
// benchmarks' JSON), and writes OUT/bench.json (every figure with its settings and the
// machine), OUT/bench.md (tables) and OUT/plots/*.png (gnuplot).
//
// Sections: train (ODGS ERP and the cube-face 3DGS baseline at several wall-clock budgets,
// and ODGS at several Gaussian budgets), track (front-end settings: ATE against FPS), map
// (the node, deterministic and real time: ATE, held-out PSNR against the real-time factor,
// per-stage latency), raster (rasterizer micro-benchmarks), serve (render-service latency),
// peer (the OpenSplat comparison scene: held-out loss after OpenSplat's iteration count).
#include <ostream>
#include <set>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "stop_signal.h"

namespace odgs::bench {

using Json = nlohmann::ordered_json;

struct BenchOptions {
  std::vector<std::string> logs;       // 360VO-style logs to run on (at least one)
  std::string out_dir = "bench_out";
  bool quick = false;                  // tiny budgets and settings (the test suite runs this)
  std::vector<double> budgets_s = {60, 120, 300, 600};  // train: wall-clock budgets
  std::vector<std::string> train_modes = {"erp", "cubemap"};
  std::vector<long long> max_gaussians = {20000, 50000, 100000};  // train: ODGS at these caps ...
  double caps_budget_s = 120;          // ... each with this budget
  std::vector<double> realtime_speeds = {1.0};  // map: real-time replays at these speeds
  // serve: the node in real time (1x) with this many render-service clients, each (0 clients =
  // the map section's real-time run).
  std::vector<int> serve_clients = {0, 2};
  int repeats = 3;                     // track and micro-benchmarks: medians over this many runs
  int peer_iterations = 2000;          // peer: OpenSplat's -n N on the spheres ring ...
  std::vector<int> peer_views = {16, 8};  // ... once per held-out camera
  std::set<std::string> only = {"train", "track", "map", "raster", "serve", "peer"};
  int threads = 0;                     // > 0: --threads N for the children (0: their default)
  bool allow_debug = false;            // run on a non-Release build anyway
  bool plots = true;                   // draw PNGs with gnuplot
  std::string odgs_exe;                // the odgs executable the children run
  std::string bench_programs_dir;      // where bench_rasterizer and bench_serve are
  std::string config;                  // --config YAML for the children ("" = their default)
  // Quick mode: settings that keep a run of the bundled default scene under a few minutes.
  void apply_quick();
  void check() const;                  // throws InputError naming the flag
};

// The sections `--only` accepts, in the order they run.
const std::vector<std::string>& section_names();

// The machine and build: CPU model, cores, rasterizer ISA, date (UTC), git revision, build
// type, compiler, hardware threads.
Json machine_description(const std::string& source_dir);

// Runs the sections, writes OUT/bench.json, bench.md and plots (progress on `progress`),
// and returns bench.json's document. A failed run is recorded with its error (and log file)
// and the others go on; `failures` counts them. Stops between runs when `stop` fires (bench.json
// then says "interrupted": true).
Json run_bench(const BenchOptions& options, std::ostream& progress, const runtime::StopToken& stop, int* failures);

// Re-reads OUT/bench.json and writes bench.md and the plots again (new styling or tables
// without re-running anything); returns the number of plots that failed. Throws InputError
// when OUT/bench.json is missing or not a bench document.
int rewrite_reports(const std::string& out_dir, std::ostream& progress);

}  // namespace odgs::bench
