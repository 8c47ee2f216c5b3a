// The machine and build a benchmark ran on, and its load while it ran.
#include "machine.h"

#include <sys/utsname.h>

#include <ctime>
#include <fstream>
#include <sstream>
#include <thread>

#include "child_process.h"
#include "odgs/bench/bench_suite.h"
#include "odgs/splat/raster_engine.h"

#ifndef ODGS_BUILD_TYPE
#define ODGS_BUILD_TYPE "unknown"
#endif

namespace odgs::bench {

namespace {

std::string cpu_model() {
  std::ifstream in("/proc/cpuinfo");
  std::string line;
  while (std::getline(in, line)) {
    if (line.rfind("model name", 0) == 0) {
      const auto colon = line.find(':');
      if (colon != std::string::npos) return line.substr(line.find_first_not_of(' ', colon + 1));
    }
  }
  return "unknown";
}

std::string quoted(const std::string& s) { return "'" + s + "'"; }

}  // namespace

std::string build_type() { return ODGS_BUILD_TYPE; }

bool is_optimised_build(const std::string& type) { return type == "Release" || type == "RelWithDebInfo"; }

std::string utc_now() {
  const std::time_t t = std::time(nullptr);
  std::tm tm{};
  gmtime_r(&t, &tm);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%SZ", &tm);
  return buf;
}

Json load_average() {
  std::ifstream in("/proc/loadavg");
  double l1 = -1, l5 = -1, l15 = -1;
  if (!(in >> l1 >> l5 >> l15)) return nullptr;
  return Json{{"1min", l1}, {"5min", l5}, {"15min", l15}};
}

Json machine_description(const std::string& source_dir) {
  Json m;
  m["cpu_model"] = cpu_model();
  m["hardware_threads"] = std::thread::hardware_concurrency();
  m["rasterizer_isa"] = splat::to_string(splat::best_blend_kernel());
  utsname u{};
  if (uname(&u) == 0) m["kernel"] = std::string(u.sysname) + " " + u.release + " " + u.machine;
  m["host"] = u.nodename;
  m["date_utc"] = utc_now();
  const std::string git = "git -C " + quoted(source_dir) + " ";
  const std::string rev = command_output(git + "rev-parse --short=12 HEAD 2>/dev/null");
  m["git_revision"] = rev.empty() ? "unknown (not a git checkout)" : rev;
  if (!rev.empty())
    m["git_dirty"] = !command_output(git + "status --porcelain --untracked-files=no 2>/dev/null").empty();
  m["build_type"] = build_type();
  m["compiler"] = __VERSION__;
  return m;
}

}  // namespace odgs::bench
