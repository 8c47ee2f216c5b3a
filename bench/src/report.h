#pragma once
// Internal to odgs bench: bench.md, the tables of a bench.json document.
#include <string>

#include "odgs/bench/bench_suite.h"

namespace odgs::bench {

std::string bench_markdown(const Json& bench);

// A number of a row as text with `decimals` digits ("-" when absent, null or not a number).
std::string cell(const Json& row, const std::string& key, int decimals);

}  // namespace odgs::bench
