#pragma once
// Internal to odgs bench: what the sections share. A Runner starts the measured child runs
// (each in its own folder under OUT/runs/, its output in run.log there), prints progress,
// and records failures without stopping the other runs.
#include <filesystem>
#include <ostream>
#include <string>
#include <vector>

#include "odgs/bench/bench_suite.h"

namespace odgs::bench {

// j at a dotted path ("held_out.psnr"), NaN when a step is missing or the value is not a number.
double number_at(const Json& j, const std::string& dotted_path);
// The same as a JSON number, null when NaN.
Json number_field(const Json& j, const std::string& dotted_path);
// row[key] = number_field(from, path) for each (key, path); the second form for keys named
// as in `from`.
using NumberFields = std::vector<std::pair<std::string, std::string>>;
void copy_numbers(const Json& from, const NumberFields& fields, Json& row);
void copy_numbers(const Json& from, const std::vector<std::string>& keys, Json& row);
// Median of the finite values (NaN when there is none).
double median_of(std::vector<double> values);
// The rows of a section of a bench.json document (an empty array when it did not run).
const Json& section_rows(const Json& bench, const std::string& section);
// Reads a JSON file; throws std::runtime_error naming the file.
Json read_json_file(const std::string& path);

class Runner {
 public:
  Runner(const BenchOptions& options, std::ostream& progress, const runtime::StopToken& stop)
      : options_(options), progress_(progress), stop_(stop) {}
  const BenchOptions& options() const { return options_; }
  std::ostream& progress() { return progress_; }
  bool stopped() const { return stop_.stop_requested(); }
  int failures() const { return failures_; }

  // Runs `odgs <args...>` (plus --config when the options set one, and --threads when they set it and
  // `pass_threads`) with its outputs in `dir` (emptied first; the args refer to it), and
  // fills row["wall_s"] and row["run_dir"]. On failure fills row["error"] (exit code and the
  // log's last line) and row["log"], counts it, prints it, and returns false.
  bool run_odgs(const std::string& label, std::vector<std::string> args, const std::filesystem::path& dir,
                bool pass_threads, Json& row);
  // The same for any program (argv[0] a path: a Google Benchmark binary), nothing added.
  bool run_program(const std::string& label, const std::vector<std::string>& argv, const std::filesystem::path& dir,
                   Json& row);
  // The two halves of run_program, for a child that runs while the caller works (see
  // serve_clients.cpp): begin_run empties `dir`, writes the command line to its run.log,
  // prints the label and returns the log's path; end_run records the result like run_program.
  std::string begin_run(const std::string& label, const std::vector<std::string>& argv,
                        const std::filesystem::path& dir);
  bool end_run(const std::string& label, int exit_code, double wall_s, const std::filesystem::path& dir, Json& row);
  // odgs's argv for `args` (the executable first; --config as run_odgs adds it).
  std::vector<std::string> odgs_argv(std::vector<std::string> args, bool pass_threads) const;
  // Records a failure that is not a child's exit (unreadable output, missing program).
  void fail(const std::string& label, const std::string& what, Json& row);
  // OUT/runs/<section>/<log name>/<tag>
  std::filesystem::path run_dir(const std::string& section, const std::string& log, const std::string& tag) const;

 private:
  const BenchOptions& options_;
  std::ostream& progress_;
  runtime::StopToken stop_;
  int failures_ = 0;
};

// The sections. Each returns the rows of its table (one JSON object per run).
Json run_train_section(Runner& runner);
Json run_track_section(Runner& runner);
Json run_map_section(Runner& runner);
Json run_raster_section(Runner& runner);
Json run_serve_section(Runner& runner);
Json run_peer_section(Runner& runner);
// The serve section's second part: the node in real time with render-service clients.
Json run_served_node_runs(Runner& runner);

// Rows of a Google Benchmark JSON output (--benchmark_format=json): one per benchmark, from
// its "median" aggregate (or its single run without repetitions): name, real_time_ms,
// cpu_time_ms, repetitions, iterations, label and the user counters; a benchmark that
// skipped itself (SkipWithError) gives {name, skipped: message}.
Json benchmark_medians(const Json& google_benchmark_output);

// The name a log goes by in tables: its folder's name.
std::string log_name(const std::string& log_dir);

}  // namespace odgs::bench
