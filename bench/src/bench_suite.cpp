// odgs bench: options, the order of the sections, and bench.json / bench.md / plots.
#include "odgs/bench/bench_suite.h"

#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>

#include "json.h"
#include "machine.h"
#include "output_dir.h"
#include "odgs/capture/error.h"
#include "odgs/capture/log_io.h"
#include "plots.h"
#include "report.h"
#include "runner.h"

namespace fs = std::filesystem;

namespace odgs::bench {

const std::vector<std::string>& section_names() {
  static const std::vector<std::string> names = {"train", "track", "map", "raster", "serve", "peer"};
  return names;
}

void BenchOptions::apply_quick() {
  quick = true;
  budgets_s = {4, 8};
  max_gaussians = {3000, 10000};
  caps_budget_s = 4;
  realtime_speeds = {2.0};
  repeats = 1;
  peer_iterations = 1000;  // the least with OpenSplat's schedule: densification starts at 500 and stops at N/2
  peer_views = {16};
  serve_clients = {1};
}

void BenchOptions::check() const {
  if (logs.empty()) throw InputError("odgs bench: no log to run on (--data DIR ...)");
  for (const std::string& log : logs)
    if (!fs::is_directory(fs::path(log) / "images"))
      throw InputError(log, 0, "--data: not a 360VO-style log (no images/ folder)");
  if (out_dir.empty()) throw InputError("odgs bench: --out must not be empty");
  if (only.empty()) throw InputError("odgs bench: --only names no section");
  for (const std::string& s : only)
    if (std::find(section_names().begin(), section_names().end(), s) == section_names().end())
      throw InputError("odgs bench: --only: unknown section '" + s + "' (train, track, map, raster, serve, peer)");
  if (only.count("train")) {
    if (budgets_s.empty()) throw InputError("odgs bench: --budgets lists no budget");
    for (double b : budgets_s)
      if (!(b > 0) || !std::isfinite(b)) throw InputError("odgs bench: --budgets: every budget must be > 0 seconds");
    for (long long c : max_gaussians)
      if (c <= 0) throw InputError("odgs bench: --max-gaussians: every cap must be > 0");
    if (!(caps_budget_s > 0)) throw InputError("odgs bench: --caps-budget must be > 0 seconds");
    for (const std::string& m : train_modes)
      if (m != "erp" && m != "cubemap") throw InputError("odgs bench: --modes: '" + m + "' is not erp or cubemap");
  }
  for (double s : realtime_speeds)
    if (!(s > 0) || !std::isfinite(s)) throw InputError("odgs bench: --speeds: every speed must be > 0");
  if (only.count("peer")) {
    if (peer_iterations < 1) throw InputError("odgs bench: --peer-iterations must be >= 1");
    if (peer_views.empty()) throw InputError("odgs bench: --peer-views lists no camera");
    for (int v : peer_views)
      if (v < 0) throw InputError("odgs bench: --peer-views: camera indices are >= 0");
  }
  for (int c : serve_clients)
    if (c < 0 || c > 64) throw InputError("odgs bench: --serve-clients: each count must be in [0, 64]");
  if (repeats < 1) throw InputError("odgs bench: --repeats must be >= 1");
  if (threads < 0) throw InputError("odgs bench: --threads must be >= 0");
  if (odgs_exe.empty() || !fs::exists(odgs_exe)) throw InputError("odgs bench: the odgs executable '" + odgs_exe + "' is missing");
  if (!allow_debug && !is_optimised_build(build_type()))
    throw InputError("odgs bench: this is a " + build_type() +
                     " build, whose timings say nothing about a Release one: rebuild with "
                     "-DCMAKE_BUILD_TYPE=Release, or pass --allow-debug to run anyway");
}

namespace {

Json options_json(const BenchOptions& o) {
  Json j;
  j["logs"] = o.logs;
  j["quick"] = o.quick;
  j["sections"] = std::vector<std::string>(o.only.begin(), o.only.end());
  j["train_budgets_s"] = o.budgets_s;
  j["train_modes"] = o.train_modes;
  j["train_max_gaussians"] = o.max_gaussians;
  j["train_caps_budget_s"] = o.caps_budget_s;
  j["map_realtime_speeds"] = o.realtime_speeds;
  j["peer_iterations"] = o.peer_iterations;
  j["peer_views"] = o.peer_views;
  j["serve_clients"] = o.serve_clients;
  j["repeats"] = o.repeats;
  j["threads"] = o.threads > 0 ? Json(o.threads) : Json("the commands' default (all hardware threads)");
  j["config"] = o.config.empty() ? "config/default.yaml" : o.config;
  j["odgs_exe"] = o.odgs_exe;
  return j;
}

// Warm-up for every section: reads each log's files once, so the first timed run does not
// pay for the disk (the page cache holds them afterwards). Returns the bytes read.
std::uintmax_t warm_page_cache(const std::vector<std::string>& logs) {
  std::uintmax_t bytes = 0;
  std::vector<char> buf(1 << 20);
  for (const std::string& log : logs)
    for (const auto& e : fs::recursive_directory_iterator(log, fs::directory_options::skip_permission_denied)) {
      if (!e.is_regular_file()) continue;
      std::ifstream in(e.path(), std::ios::binary);
      while (in.read(buf.data(), static_cast<std::streamsize>(buf.size())) || in.gcount() > 0) bytes += in.gcount();
    }
  return bytes;
}

}  // namespace

Json run_bench(const BenchOptions& options, std::ostream& progress, const runtime::StopToken& stop, int* failures) {
  options.check();
  runtime::prepare_output_dir(options.out_dir);  // fails now, naming the folder, not after an hour of runs
  Runner runner(options, progress, stop);
  Json doc;
  doc["format"] = "odgs bench 1";
  doc["machine"] = machine_description(ODGS_SOURCE_DIR);
  doc["options"] = options_json(options);
  doc["load_average_before"] = load_average();
  progress << "bench: warm-up: reading the logs once (page cache) ..." << std::flush;
  const auto tw = std::chrono::steady_clock::now();
  doc["warmup"] = {{"page_cache_bytes", warm_page_cache(options.logs)},
                   {"seconds", std::chrono::duration<double>(std::chrono::steady_clock::now() - tw).count()},
                   {"also", "track: one discarded 10-frame run per log; raster/serve: Google Benchmark's 0.2 s warm-up"}};
  progress << ' ' << doc["warmup"]["page_cache_bytes"].get<std::uintmax_t>() / (1 << 20) << " MB\n";
  const std::map<std::string, std::function<Json(Runner&)>> sections = {
      {"train", run_train_section}, {"track", run_track_section}, {"map", run_map_section},
      {"raster", run_raster_section}, {"serve", run_serve_section}, {"peer", run_peer_section}};
  const auto t0 = std::chrono::steady_clock::now();
  Json results = Json::object();
  for (const std::string& name : section_names()) {
    if (!options.only.count(name) || runner.stopped()) continue;
    progress << "bench: == " << name << " ==\n" << std::flush;
    Json s;
    s["load_average_before"] = load_average();
    const auto ts = std::chrono::steady_clock::now();
    s["rows"] = sections.at(name)(runner);
    s["seconds"] = std::chrono::duration<double>(std::chrono::steady_clock::now() - ts).count();
    s["load_average_after"] = load_average();
    results[name] = std::move(s);
  }
  doc["sections"] = std::move(results);
  doc["load_average_after"] = load_average();
  doc["seconds"] = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  doc["interrupted"] = runner.stopped();
  int plot_failures = 0;
  doc["plots"] = options.plots ? draw_plots(doc, options.out_dir, progress, &plot_failures) : Json::array();
  doc["failures"] = runner.failures() + plot_failures;
  doc["run_failures"] = runner.failures();
  runtime::write_json_atomic((fs::path(options.out_dir) / "bench.json").string(), doc);
  write_file_atomic((fs::path(options.out_dir) / "bench.md").string(), bench_markdown(doc));
  if (failures) *failures = runner.failures() + plot_failures;
  return doc;
}

int rewrite_reports(const std::string& out_dir, std::ostream& progress) {
  const fs::path path = fs::path(out_dir) / "bench.json";
  Json doc;
  try {
    doc = read_json_file(path.string());
  } catch (const std::exception& e) {
    throw InputError(std::string("odgs bench --report-only: ") + e.what());
  }
  if (doc.value("format", "") != "odgs bench 1" || !doc.contains("sections") || !doc.contains("machine"))
    throw InputError(path.string(), 0, "--report-only: not a bench.json written by odgs bench (no \"format\": \"odgs bench 1\")");
  int plot_failures = 0;
  doc["plots"] = draw_plots(doc, out_dir, progress, &plot_failures);
  doc["failures"] = doc.value("run_failures", 0) + plot_failures;
  runtime::write_json_atomic(path.string(), doc);
  write_file_atomic((fs::path(out_dir) / "bench.md").string(), bench_markdown(doc));
  return plot_failures;
}

}  // namespace odgs::bench
