#pragma once
// Internal to odgs bench: PNG plots of a bench.json document, drawn by gnuplot (Debian's
// gnuplot-nox, which tools/setup.sh installs) from data files written next to them.
#include <ostream>
#include <string>

#include "odgs/bench/bench_suite.h"

namespace odgs::bench {

// Writes OUT/plots/<name>.png for every plot with data: held-out PSNR against training time
// (ODGS vs the cube-face baseline, one line per log), PSNR against the Gaussian count, ATE
// against tracking FPS, node PSNR and ATE against the real-time factor, per-stage latency
// bars, rasterizer latency bars. Returns [{title, file (relative to OUT), data}]. A missing
// gnuplot or a failed drawing is reported on `progress` and counted in `failures`.
Json draw_plots(const Json& bench, const std::string& out_dir, std::ostream& progress, int* failures);

}  // namespace odgs::bench
