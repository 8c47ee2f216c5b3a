// odgs bench: speed against error in one command. The work is odgs::bench::run_bench
// (bench/include/odgs/bench/bench_suite.h); this file parses flags and prints.
#include <cerrno>
#include <cstdlib>
#include <filesystem>
#include <iostream>
#include <limits>

#include "command.h"
#include "default_data.h"
#include "odgs/bench/bench_suite.h"
#include "odgs/capture/error.h"
#include "stop_signal.h"

namespace fs = std::filesystem;

namespace {

// A list flag of numbers ("--budgets 60,120 300"); `fallback` when absent. Meaning (> 0, a
// known section ...) is BenchOptions::check()'s; here only that each item is a number.
std::vector<double> double_list(odgs::runtime::Args& a, const std::string& flag, const std::vector<double>& fallback) {
  if (!a.has(flag)) return fallback;
  std::vector<double> v;
  for (const std::string& s : a.get_list(flag, {})) {
    char* end = nullptr;
    const double d = std::strtod(s.c_str(), &end);
    if (end == s.c_str() || *end != '\0') throw odgs::InputError("--" + flag + ": '" + s + "' is not a number");
    v.push_back(d);
  }
  return v;
}

// The same for integers, each within T's range.
template <class T>
std::vector<T> int_list(odgs::runtime::Args& a, const std::string& flag, const std::vector<T>& fallback) {
  if (!a.has(flag)) return fallback;
  std::vector<T> v;
  for (const std::string& s : a.get_list(flag, {})) {
    char* end = nullptr;
    errno = 0;
    const long long i = std::strtoll(s.c_str(), &end, 10);
    if (end == s.c_str() || *end != '\0' || errno == ERANGE || i < std::numeric_limits<T>::min() ||
        i > std::numeric_limits<T>::max())
      throw odgs::InputError("--" + flag + ": '" + s + "' is not an integer in range");
    v.push_back(static_cast<T>(i));
  }
  return v;
}

// The benchmark logs of a development checkout (../shared/data next to the source tree).
std::vector<std::string> shared_logs() {
  std::vector<std::string> logs;
  const fs::path data = fs::path(ODGS_SOURCE_DIR) / ".." / "shared" / "data";
  for (const char* name : {"oa-roam-A", "oa-ego-A", "oa-roam-A-1k"})
    if (fs::is_directory(data / name / "images")) logs.push_back(fs::weakly_canonical(data / name).string());
  return logs;
}

// --report-only: bench.md and the plots again from OUT/bench.json; no other flag applies.
int rewrite_reports_command(odgs::runtime::Args& a) {
  for (const char* run_flag : {"data", "quick", "budgets", "modes", "max-gaussians", "caps-budget", "speeds", "repeats",
                               "threads", "only", "config", "allow-debug", "no-plots", "peer-iterations", "peer-views",
                               "serve-clients"})
    if (a.has(run_flag)) throw odgs::InputError(std::string("odgs bench: --report-only takes only --out, not --") + run_flag);
  const std::string out = a.get("out", "bench_out");
  a.finish();
  const int failed = odgs::bench::rewrite_reports(out, std::cout);
  std::cout << "bench: rewrote " << (fs::path(out) / "bench.md").string() << " and the plots from bench.json\n";
  return failed > 0 ? 1 : 0;
}

int run_bench_command(odgs::runtime::Args& a) {
  if (a.flag("report-only")) return rewrite_reports_command(a);
  odgs::bench::BenchOptions o;
  const bool quick = a.flag("quick");
  if (quick) o.apply_quick();
  o.logs = a.get_list("data", {});
  o.out_dir = a.get("out", o.out_dir);
  o.budgets_s = double_list(a, "budgets", o.budgets_s);
  o.train_modes = a.get_list("modes", o.train_modes);
  o.max_gaussians = int_list(a, "max-gaussians", o.max_gaussians);
  o.caps_budget_s = a.get_double("caps-budget", o.caps_budget_s);
  o.realtime_speeds = double_list(a, "speeds", o.realtime_speeds);
  o.repeats = static_cast<int>(a.get_int("repeats", o.repeats, 1, 1000));
  o.threads = static_cast<int>(a.get_int("threads", 0, 0, 1024));
  o.peer_iterations = static_cast<int>(a.get_int("peer-iterations", o.peer_iterations, 1, 100000000));
  o.peer_views = int_list(a, "peer-views", o.peer_views);
  o.serve_clients = int_list(a, "serve-clients", o.serve_clients);
  const std::vector<std::string> only = a.get_list("only", {});
  if (!only.empty()) o.only = std::set<std::string>(only.begin(), only.end());
  o.config = a.get("config", "");
  o.allow_debug = a.flag("allow-debug");
  o.plots = !a.flag("no-plots");
  a.finish();
  o.odgs_exe = fs::canonical("/proc/self/exe").string();
  o.bench_programs_dir = (fs::path(o.odgs_exe).parent_path() / "bench").string();
  if (o.logs.empty()) {
    if (!quick) o.logs = shared_logs();
    if (o.logs.empty()) {
      std::cout << "bench: " << (quick ? "--quick" : "no --data and no ../shared/data logs") << ": the bundled default scene\n";
      o.logs = {odgs::runtime::ensure_default_log(true)};
    }
  }
  odgs::runtime::SignalStopGuard guard;  // run_bench checks the options before any run
  int failures = 0;
  const odgs::bench::Json doc = odgs::bench::run_bench(o, std::cout, guard.token(), &failures);
  std::cout << "bench: wrote " << (fs::path(o.out_dir) / "bench.json").string() << ", bench.md and "
            << doc["plots"].size() << " plots in " << static_cast<int>(doc["seconds"].get<double>()) << " s\n";
  if (doc["interrupted"].get<bool>()) {
    std::cout << "bench: interrupted; the reports hold the runs that finished\n";
    return 130;
  }
  if (failures > 0) {
    std::cerr << "bench: " << failures << " run(s) failed (see bench.md and each run's run.log)\n";
    return 1;
  }
  return 0;
}

}  // namespace

ODGS_COMMAND(odgs::runtime::Command{
    "bench", "speed against error: train, track, map, rasterizer and render-service benchmarks, tables and plots",
    "odgs bench [--data DIR...] [--out DIR=bench_out] [--quick] [--budgets 60,120,300,600]\n"
    "           [--only train,track,map,raster,serve,peer] [--modes erp,cubemap] [--max-gaussians 20000,50000,100000]\n"
    "           [--caps-budget 120] [--speeds 1] [--repeats 3] [--peer-iterations 2000] [--peer-views 16,8]\n"
    "           [--serve-clients 0,2] [--threads N] [--config YAML]\n"
    "           [--allow-debug] [--no-plots]\n"
    "odgs bench --report-only [--out DIR=bench_out]   bench.md and the plots again from OUT/bench.json\n"
    "  Runs on each log (default: the benchmark logs in ../shared/data when present, else the\n"
    "  bundled default scene):\n"
    "    train   odgs train at each --budgets (seconds) for ODGS (erp) and the cube-face 3DGS\n"
    "            baseline (cubemap), and ODGS at each --max-gaussians cap for --caps-budget s;\n"
    "    track   odgs track at 7 front-end settings (features, BA window, detector), --repeats\n"
    "            times each after a warm-up: median timings, ATE against gt.txt;\n"
    "    map     odgs map deterministic and real time at each --speeds: ATE, held-out PSNR,\n"
    "            depth error, drops, per-stage latency, real-time factor;\n"
    "    raster  build/bench/bench_rasterizer, serve  build/bench/bench_serve (Google Benchmark,\n"
    "            medians of max(3, --repeats) repetitions after a 0.2 s warm-up); serve also runs\n"
    "            odgs map --realtime --serve with each --serve-clients count of clients asking for\n"
    "            320x240 depth views nonstop: the node's tracking latency, drops, PSNR, and the\n"
    "            clients' answers, errors and latency;\n"
    "    peer    once, not per log: OpenSplat's comparison scene (odgs synth --scene spheres), trained\n"
    "            --peer-iterations with OpenSplat's -n N schedule at 160x120, each --peer-views camera\n"
    "            held out in turn: held-out loss, PSNR, Gaussians, seconds (README has OpenSplat's).\n"
    "  Writes OUT/bench.json (every figure with its settings, the machine, build, git revision,\n"
    "  load average before and after each section), OUT/bench.md (tables), OUT/plots/*.png\n"
    "  (gnuplot: PSNR vs training time, PSNR vs Gaussians, ATE vs tracking FPS, node PSNR and ATE\n"
    "  vs real-time factor, per-stage and rasterizer latency bars) and OUT/runs/ (every run's\n"
    "  outputs and run.log). A failed run is recorded and the others go on; exit 1 then.\n"
    "  --quick: the bundled default scene (unless --data), budgets 4 and 8 s, caps 3000 and\n"
    "  10000, 2 tracker settings, the node on 30 frames, small micro-benchmarks, 1000 peer\n"
    "  iterations on camera 16: about a minute and a half.\n"
    "  Refuses a non-Release build unless --allow-debug. Lists take commas or spaces.\n"
    "  Numbers vary with the machine's load: run it alone (the load average is recorded).",
    run_bench_command});
