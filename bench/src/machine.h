#pragma once
// Internal to odgs bench: build type, time and load average (machine_description is public).
#include <string>

#include "odgs/bench/bench_suite.h"

namespace odgs::bench {

std::string build_type();  // CMAKE_BUILD_TYPE of this build
bool is_optimised_build(const std::string& type);  // Release or RelWithDebInfo
std::string utc_now();     // 2026-12-22T10:00:00Z
// /proc/loadavg: {"1min", "5min", "15min"}, or null where it cannot be read.
Json load_average();

}  // namespace odgs::bench
