#include "runner.h"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <sstream>
#include <stdexcept>

#include "child_process.h"
#include "json.h"

namespace fs = std::filesystem;

namespace odgs::bench {

double number_at(const Json& j, const std::string& dotted_path) {
  const Json* at = &j;
  std::stringstream path(dotted_path);
  std::string key;
  while (std::getline(path, key, '.')) {
    if (!at->is_object() || !at->contains(key)) return std::nan("");
    at = &(*at)[key];
  }
  return at->is_number() ? at->get<double>() : std::nan("");
}

Json number_field(const Json& j, const std::string& dotted_path) {
  return runtime::number_or_null(number_at(j, dotted_path));
}

void copy_numbers(const Json& from, const NumberFields& fields, Json& row) {
  for (const auto& [key, path] : fields) row[key] = number_field(from, path);
}

void copy_numbers(const Json& from, const std::vector<std::string>& keys, Json& row) {
  for (const std::string& key : keys) row[key] = number_field(from, key);
}

double median_of(std::vector<double> values) {
  values.erase(std::remove_if(values.begin(), values.end(), [](double v) { return !std::isfinite(v); }), values.end());
  if (values.empty()) return std::nan("");
  std::sort(values.begin(), values.end());
  const std::size_t n = values.size();
  return n % 2 ? values[n / 2] : 0.5 * (values[n / 2 - 1] + values[n / 2]);
}

const Json& section_rows(const Json& bench, const std::string& section) {
  static const Json none = Json::array();
  if (!bench.contains("sections") || !bench["sections"].contains(section)) return none;
  return bench["sections"][section]["rows"];
}

Json read_json_file(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error(path + ": missing (the run wrote no such file)");
  try {
    return Json::parse(in);
  } catch (const std::exception& e) {
    throw std::runtime_error(path + ": not valid JSON: " + e.what());
  }
}

std::string log_name(const std::string& log_dir) {
  fs::path p(log_dir);
  while (!p.empty() && p.filename().empty()) p = p.parent_path();
  return p.filename().string();
}

fs::path Runner::run_dir(const std::string& section, const std::string& log, const std::string& tag) const {
  return fs::path(options_.out_dir) / "runs" / section / log / tag;
}

std::vector<std::string> Runner::odgs_argv(std::vector<std::string> args, bool pass_threads) const {
  if (pass_threads && options_.threads > 0) {
    args.push_back("--threads");
    args.push_back(std::to_string(options_.threads));
  }
  if (!options_.config.empty()) {
    args.push_back("--config");
    args.push_back(options_.config);
  }
  args.insert(args.begin(), options_.odgs_exe);
  return args;
}

bool Runner::run_odgs(const std::string& label, std::vector<std::string> args, const fs::path& dir, bool pass_threads,
                      Json& row) {
  return run_program(label, odgs_argv(std::move(args), pass_threads), dir, row);
}

std::string Runner::begin_run(const std::string& label, const std::vector<std::string>& argv, const fs::path& dir) {
  std::error_code ec;
  fs::remove_all(dir, ec);
  fs::create_directories(dir);
  const std::string log = (dir / "run.log").string();
  {
    std::ofstream cmd(log);
    cmd << "#";
    for (const std::string& a : argv) cmd << ' ' << a;
    cmd << '\n';
  }
  progress_ << "bench: " << label << " ..." << std::flush;
  return log;
}

bool Runner::end_run(const std::string& label, int exit_code, double wall_s, const fs::path& dir, Json& row) {
  row["wall_s"] = wall_s;
  row["run_dir"] = dir.string();
  if (exit_code != 0) {
    progress_ << '\n';
    fail(label, "exit code " + std::to_string(exit_code) + ": " + tail_of_file((dir / "run.log").string(), 1), row);
    return false;
  }
  char buf[32];
  std::snprintf(buf, sizeof buf, " %.1f s\n", wall_s);
  progress_ << buf << std::flush;
  return true;
}

bool Runner::run_program(const std::string& label, const std::vector<std::string>& argv, const fs::path& dir,
                         Json& row) {
  const std::string log = begin_run(label, argv, dir);
  const ChildResult r = run_child(argv, log);
  return end_run(label, r.exit_code, r.wall_s, dir, row);
}

void Runner::fail(const std::string& label, const std::string& what, Json& row) {
  ++failures_;
  row["error"] = what;
  if (row.contains("run_dir")) row["log"] = (fs::path(row["run_dir"].get<std::string>()) / "run.log").string();
  progress_ << "bench: FAILED " << label << ": " << what;
  if (row.contains("log")) progress_ << " (see " << row["log"].get<std::string>() << ")";
  progress_ << '\n' << std::flush;
}

}  // namespace odgs::bench
