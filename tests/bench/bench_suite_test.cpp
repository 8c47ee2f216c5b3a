// odgs bench's library: Google Benchmark output read back, options refused with the flag
// named, child runs and their failures, bench.md cells, plots drawn by gnuplot.
#include <gtest/gtest.h>
#include <sys/stat.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "child_process.h"
#include "odgs/bench/bench_suite.h"
#include "odgs/capture/error.h"
#include "plots.h"
#include "report.h"
#include "runner.h"

namespace fs = std::filesystem;
using odgs::bench::Json;

namespace {

fs::path scratch(const std::string& name) {
  const fs::path p = fs::temp_directory_path() / ("odgs_bench_test_" + name + "_" + std::to_string(::getpid()));
  fs::remove_all(p);
  fs::create_directories(p);
  return p;
}

// A log folder check() accepts (an images/ folder).
fs::path fake_log(const fs::path& root) {
  fs::create_directories(root / "log" / "images");
  return root / "log";
}

std::string write_script(const fs::path& path, const std::string& body) {
  std::ofstream(path) << "#!/bin/sh\n" << body << "\n";
  fs::permissions(path, fs::perms::owner_all);
  return path.string();
}

odgs::bench::BenchOptions valid_options(const fs::path& root) {
  odgs::bench::BenchOptions o;
  o.logs = {fake_log(root).string()};
  o.out_dir = (root / "out").string();
  o.odgs_exe = "/bin/true";
  o.allow_debug = true;
  return o;
}

void expect_refused(const odgs::bench::BenchOptions& o, const std::string& needle) {
  try {
    o.check();
    ADD_FAILURE() << "check() accepted options that should name " << needle;
  } catch (const odgs::InputError& e) {
    EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
  }
}

}  // namespace

TEST(BenchmarkMedians, TakesTheMedianAggregateInMillisecondsWithItsCounters) {
  const Json doc = Json::parse(R"({"context": {}, "benchmarks": [
    {"name": "BM_A/real_time_mean", "run_name": "BM_A/real_time", "run_type": "aggregate", "aggregate_name": "mean",
     "repetitions": 3, "iterations": 5, "real_time": 9.0, "cpu_time": 8.0, "time_unit": "ms", "visible": 11.0},
    {"name": "BM_A/real_time_median", "run_name": "BM_A/real_time", "run_type": "aggregate", "aggregate_name": "median",
     "repetitions": 3, "iterations": 5, "real_time": 2500.0, "cpu_time": 2000.0, "time_unit": "us", "visible": 12.0,
     "label": "cpu-avx2 threads=2"},
    {"name": "BM_B", "run_name": "BM_B", "run_type": "iteration", "repetitions": 1, "iterations": 7,
     "real_time": 3.0e6, "cpu_time": 1.0e6, "time_unit": "ns"},
    {"name": "BM_C", "run_name": "BM_C", "run_type": "iteration", "error_occurred": true,
     "error_message": "AVX-512 not available"}]})");
  const Json rows = odgs::bench::benchmark_medians(doc);
  ASSERT_EQ(rows.size(), 3u);
  EXPECT_EQ(rows[0]["name"], "BM_A/real_time");
  EXPECT_DOUBLE_EQ(rows[0]["real_time_ms"].get<double>(), 2.5);
  EXPECT_DOUBLE_EQ(rows[0]["cpu_time_ms"].get<double>(), 2.0);
  EXPECT_DOUBLE_EQ(rows[0]["counters"]["visible"].get<double>(), 12.0);  // the median's, not the mean's
  EXPECT_EQ(rows[0]["label"], "cpu-avx2 threads=2");
  EXPECT_EQ(rows[1]["name"], "BM_B");  // a single run without repetitions
  EXPECT_DOUBLE_EQ(rows[1]["real_time_ms"].get<double>(), 3.0);
  EXPECT_EQ(rows[2]["skipped"], "AVX-512 not available");
  EXPECT_THROW(odgs::bench::benchmark_medians(Json::parse(R"({"context": {}})")), std::runtime_error);
}

TEST(BenchNumbers, DottedPathsAndMediansIgnoreWhatIsNotANumber) {
  const Json j = Json::parse(R"({"a": {"b": 2.5, "s": "x", "n": null}})");
  EXPECT_DOUBLE_EQ(odgs::bench::number_at(j, "a.b"), 2.5);
  EXPECT_TRUE(std::isnan(odgs::bench::number_at(j, "a.s")));
  EXPECT_TRUE(std::isnan(odgs::bench::number_at(j, "a.n")));
  EXPECT_TRUE(std::isnan(odgs::bench::number_at(j, "a.b.c")));
  EXPECT_TRUE(odgs::bench::number_field(j, "missing").is_null());
  EXPECT_DOUBLE_EQ(odgs::bench::median_of({3, 1, std::nan(""), 2}), 2.0);
  EXPECT_DOUBLE_EQ(odgs::bench::median_of({4, 1, 3, 2}), 2.5);
  EXPECT_TRUE(std::isnan(odgs::bench::median_of({std::nan("")})));
  EXPECT_EQ(odgs::bench::log_name("/data/oa-roam-A/"), "oa-roam-A");
}

TEST(BenchOptions, RefusesBadSettingsNamingTheFlag) {
  const fs::path root = scratch("options");
  EXPECT_NO_THROW(valid_options(root).check());
  auto o = valid_options(root);
  o.logs = {};
  expect_refused(o, "--data");
  o = valid_options(root);
  o.logs = {(root / "nowhere").string()};
  expect_refused(o, "not a 360VO-style log");
  o = valid_options(root);
  o.only = {"train", "bogus"};
  expect_refused(o, "unknown section 'bogus'");
  o = valid_options(root);
  o.budgets_s = {60, -1};
  expect_refused(o, "--budgets");
  o = valid_options(root);
  o.max_gaussians = {0};
  expect_refused(o, "--max-gaussians");
  o = valid_options(root);
  o.train_modes = {"erp", "fisheye"};
  expect_refused(o, "--modes");
  o = valid_options(root);
  o.realtime_speeds = {0};
  expect_refused(o, "--speeds");
  o = valid_options(root);
  o.peer_views = {};
  expect_refused(o, "--peer-views");
  o = valid_options(root);
  o.odgs_exe = (root / "no_odgs").string();
  expect_refused(o, "executable");
  fs::remove_all(root);
}

TEST(ChildProcess, ReportsExitCodesSignalsAndKeepsTheOutputInTheLog) {
  const fs::path root = scratch("child");
  const std::string ok = write_script(root / "ok.sh", "echo hello; echo oops >&2; exit 0");
  const std::string bad = write_script(root / "bad.sh", "echo first; echo the reason; exit 3");
  const std::string killed = write_script(root / "killed.sh", "kill -9 $$");
  const auto r = odgs::bench::run_child({ok}, (root / "ok.log").string());
  EXPECT_EQ(r.exit_code, 0);
  EXPECT_GE(r.wall_s, 0.0);
  EXPECT_EQ(odgs::bench::tail_of_file((root / "ok.log").string(), 2), "hello\noops");
  EXPECT_EQ(odgs::bench::run_child({bad}, (root / "bad.log").string()).exit_code, 3);
  EXPECT_EQ(odgs::bench::tail_of_file((root / "bad.log").string(), 1), "the reason");
  EXPECT_EQ(odgs::bench::run_child({killed}, (root / "killed.log").string()).exit_code, 128 + 9);
  EXPECT_EQ(odgs::bench::run_child({(root / "missing").string()}, (root / "missing.log").string()).exit_code, 127);
  EXPECT_EQ(odgs::bench::tail_of_file((root / "nothing.log").string(), 3), "");
  fs::remove_all(root);
}

TEST(RunBench, AFailedRunIsRecordedWithItsLogAndTheOthersGoOn) {
  const fs::path root = scratch("failing");
  auto o = valid_options(root);
  o.odgs_exe = write_script(root / "odgs", "echo \"odgs: error: $1 refused\" >&2; exit 3");
  o.only = {"track", "map"};
  o.apply_quick();
  o.plots = false;
  std::ostringstream progress;
  int failures = 0;
  const Json doc = odgs::bench::run_bench(o, progress, {}, &failures);
  const Json& track = doc["sections"]["track"]["rows"];
  const Json& map = doc["sections"]["map"]["rows"];
  ASSERT_EQ(track.size(), 2u);  // both quick settings ran, though each failed
  ASSERT_EQ(map.size(), 2u);    // deterministic and one real-time speed
  for (const Json* rows : {&track, &map})
    for (const Json& r : *rows) {
      ASSERT_TRUE(r.contains("error")) << r.dump();
      EXPECT_NE(r["error"].get<std::string>().find("exit code 3: odgs: error:"), std::string::npos) << r.dump();
      EXPECT_TRUE(fs::exists(r["log"].get<std::string>())) << r.dump();
    }
  EXPECT_EQ(failures, 1 + 2 + 2);  // the track warm-up, 2 settings, 2 node runs
  EXPECT_EQ(doc["failures"], failures);
  EXPECT_FALSE(doc["interrupted"].get<bool>());
  // The reports are written all the same, the failures in them.
  EXPECT_TRUE(fs::exists(root / "out" / "bench.json"));
  std::ifstream md(root / "out" / "bench.md");
  const std::string text((std::istreambuf_iterator<char>(md)), std::istreambuf_iterator<char>());
  EXPECT_NE(text.find("failed: exit code 3"), std::string::npos);
  EXPECT_NE(progress.str().find("FAILED map log deterministic"), std::string::npos) << progress.str();
  fs::remove_all(root);
}

TEST(RunBench, StopsBetweenRunsWhenAsked) {
  const fs::path root = scratch("stop");
  auto o = valid_options(root);
  o.odgs_exe = write_script(root / "odgs", "exit 0");
  o.only = {"track"};
  o.plots = false;
  std::atomic<bool> stop{true};
  std::ostringstream progress;
  int failures = 0;
  const Json doc = odgs::bench::run_bench(o, progress, odgs::runtime::StopToken(&stop), &failures);
  EXPECT_TRUE(doc["interrupted"].get<bool>());
  EXPECT_FALSE(doc["sections"].contains("track"));
  EXPECT_EQ(progress.str().find("bench: track"), std::string::npos) << progress.str();
  fs::remove_all(root);
}

TEST(BenchMarkdown, CellsSayWhatIsMissingAndTablesShowFailures) {
  const Json row = Json::parse(R"({"psnr": 30.123456, "n": null, "s": "text"})");
  EXPECT_EQ(odgs::bench::cell(row, "psnr", 2), "30.12");
  EXPECT_EQ(odgs::bench::cell(row, "n", 2), "-");
  EXPECT_EQ(odgs::bench::cell(row, "s", 2), "-");
  EXPECT_EQ(odgs::bench::cell(row, "absent", 2), "-");
  Json doc = Json::parse(R"({"machine": {"cpu_model": "Test CPU", "hardware_threads": 2, "git_revision": "abc"},
    "options": {"logs": ["/d/log"], "quick": false}, "load_average_before": null, "load_average_after": null,
    "seconds": 1, "sections": {"track": {"rows": [
      {"log": "log", "setting": "features 800", "ate_percent_of_path": 0.1234, "tracking_fps_median": 50.0},
      {"log": "log", "setting": "features 1500", "error": "exit code 1: boom"}]}}})");
  const std::string md = odgs::bench::bench_markdown(doc);
  EXPECT_NE(md.find("Test CPU"), std::string::npos);
  EXPECT_NE(md.find("| log | features 800 | - | 0.123 |"), std::string::npos) << md;
  EXPECT_NE(md.find("| log | failed: exit code 1: boom |"), std::string::npos) << md;
  EXPECT_EQ(md.find("## Trainer"), std::string::npos);  // no section, no table
}

TEST(BenchPlots, DrawsAPngPerPlotWithData) {
  if (odgs::bench::command_output("command -v gnuplot").empty())
    GTEST_SKIP() << "gnuplot is not installed (tools/setup.sh installs gnuplot-nox): plots not drawn";
  const fs::path root = scratch("plots");
  const Json doc = Json::parse(R"J({"sections": {
    "train": {"rows": [
      {"log": "L", "trainer": "ODGS (ERP)", "series": "time_budget", "train_seconds": 10, "psnr": 20},
      {"log": "L", "trainer": "ODGS (ERP)", "series": "time_budget", "train_seconds": 20, "psnr": 22},
      {"log": "L", "trainer": "ODGS (ERP)", "series": "time_budget", "error": "exit code 1"}]},
    "track": {"rows": [{"log": "L", "setting": "features 800", "tracking_fps_median": 80, "ate_percent_of_path": 0.2}]}}})J");
  std::ostringstream progress;
  int failures = 0;
  const Json plots = odgs::bench::draw_plots(doc, root.string(), progress, &failures);
  EXPECT_EQ(failures, 0) << progress.str();
  ASSERT_EQ(plots.size(), 2u) << progress.str();  // only the plots with data
  for (const Json& p : plots) {
    std::ifstream png(root / p["file"].get<std::string>(), std::ios::binary);
    char magic[8] = {};
    png.read(magic, 8);
    EXPECT_EQ(std::string(magic + 1, 3), "PNG") << p.dump();
  }
  fs::remove_all(root);
}

TEST(RewriteReports, RefusesAFolderWithoutABenchDocument) {
  const fs::path root = scratch("rewrite");
  std::ostringstream progress;
  EXPECT_THROW(odgs::bench::rewrite_reports(root.string(), progress), odgs::InputError);  // no bench.json
  std::ofstream(root / "bench.json") << R"({"psnr": 30})";
  try {
    odgs::bench::rewrite_reports(root.string(), progress);
    ADD_FAILURE() << "accepted a JSON file that is not a bench document";
  } catch (const odgs::InputError& e) {
    EXPECT_NE(std::string(e.what()).find("not a bench.json written by odgs bench"), std::string::npos) << e.what();
  }
  EXPECT_FALSE(fs::exists(root / "bench.md"));
  fs::remove_all(root);
}
