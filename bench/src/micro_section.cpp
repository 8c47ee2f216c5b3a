// odgs bench, raster and serve sections: the Google Benchmark programs bench_rasterizer and
// bench_serve (bench/*.cpp), run with repetitions and a warm-up, their medians read back from
// the JSON they write.
#include <cstdlib>
#include <filesystem>
#include <set>
#include <sstream>

#include "runner.h"

namespace fs = std::filesystem;

namespace odgs::bench {

namespace {

double to_ms(double v, const std::string& unit) {
  if (unit == "ns") return v * 1e-6;
  if (unit == "us") return v * 1e-3;
  if (unit == "s") return v * 1e3;
  return v;  // ms
}

// Keys Google Benchmark writes itself; every other number of an entry is a user counter.
const std::set<std::string>& standard_keys() {
  static const std::set<std::string> k = {"name", "family_index", "per_family_instance_index", "run_name", "run_type",
                                          "repetitions", "repetition_index", "threads", "aggregate_name",
                                          "aggregate_unit", "iterations", "real_time", "cpu_time", "time_unit",
                                          "label", "error_occurred", "error_message"};
  return k;
}

Json run_benchmark_program(Runner& runner, const std::string& section, const std::string& program,
                           const std::string& filter, bool quick) {
  const BenchOptions& o = runner.options();
  const fs::path exe = fs::path(o.bench_programs_dir) / program;
  const fs::path dir = runner.run_dir(section, "micro", program);
  Json rows = Json::array();
  Json status;
  if (!fs::exists(exe)) {
    runner.fail(section, exe.string() + " not found (build it: cmake --build build --target " + program +
                             "; it needs Google Benchmark, libbenchmark-dev)", status);
    rows.push_back(status);
    return rows;
  }
  const std::string out = (dir / "benchmark.json").string();
  std::vector<std::string> argv = {exe.string(), "--benchmark_out=" + out, "--benchmark_out_format=json",
                                   "--benchmark_repetitions=" + std::to_string(std::max(3, o.repeats)),
                                   "--benchmark_report_aggregates_only=true", "--benchmark_min_warmup_time=0.2"};
  if (!filter.empty()) argv.push_back("--benchmark_filter=" + filter);
  if (quick) argv.push_back("--benchmark_min_time=0.05");
  if (o.threads > 0) ::setenv("ODGS_BENCH_THREADS", std::to_string(o.threads).c_str(), 1);
  if (!runner.run_program(section + " " + program, argv, dir, status)) {
    rows.push_back(status);
    return rows;
  }
  try {
    for (Json& r : benchmark_medians(read_json_file(out))) {
      r["program"] = program;
      rows.push_back(std::move(r));
    }
  } catch (const std::exception& e) {
    runner.fail(section + " " + program, e.what(), status);
    rows.push_back(status);
  }
  return rows;
}

}  // namespace

Json benchmark_medians(const Json& doc) {
  Json rows = Json::array();
  if (!doc.contains("benchmarks") || !doc["benchmarks"].is_array())
    throw std::runtime_error("Google Benchmark output without a \"benchmarks\" array");
  std::set<std::string> with_median;
  for (const Json& b : doc["benchmarks"])
    if (b.value("aggregate_name", "") == "median") with_median.insert(b.value("run_name", ""));
  for (const Json& b : doc["benchmarks"]) {
    const std::string run_name = b.value("run_name", b.value("name", ""));
    Json row;
    row["name"] = run_name;
    if (b.value("error_occurred", false)) {
      row["skipped"] = b.value("error_message", "error");
      rows.push_back(row);
      continue;
    }
    const bool median = b.value("aggregate_name", "") == "median";
    const bool single = b.value("run_type", "iteration") == "iteration" && !with_median.count(run_name);
    if (!median && !single) continue;
    const std::string unit = b.value("time_unit", "ns");
    row["real_time_ms"] = to_ms(b.value("real_time", 0.0), unit);
    row["cpu_time_ms"] = to_ms(b.value("cpu_time", 0.0), unit);
    row["repetitions"] = b.value("repetitions", 1);
    row["iterations"] = b.value("iterations", 0);
    row["threads"] = b.value("threads", 1);
    if (b.contains("label")) row["label"] = b["label"];
    Json counters = Json::object();
    for (auto it = b.begin(); it != b.end(); ++it)
      if (!standard_keys().count(it.key()) && it.value().is_number()) counters[it.key()] = it.value();
    row["counters"] = counters;
    rows.push_back(std::move(row));
  }
  return rows;
}

Json run_raster_section(Runner& runner) {
  const bool quick = runner.options().quick;
  return run_benchmark_program(runner, "raster", "bench_rasterizer",
                               quick ? "BM_ErpForward/W:512/kGauss:50/|BM_ErpForwardBackward/W:512/kGauss:50/|"
                                       "BM_PinholeForward"
                                     : "",
                               quick);
}

Json run_serve_section(Runner& runner) {
  const bool quick = runner.options().quick;
  Json rows = run_benchmark_program(runner, "serve", "bench_serve",
                                    quick ? "BM_(Direct|Post)_Pinhole320x240_Depth32/" : "", quick);
  for (Json& r : run_served_node_runs(runner)) rows.push_back(std::move(r));
  return rows;
}

}  // namespace odgs::bench
