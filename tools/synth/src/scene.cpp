// Default implementations of the Scene interface, for scenes that know no better.
#include <algorithm>
#include <cmath>
#include <limits>

#include "odgs/synth/synth.h"

namespace odgs::synth {

double Scene::trace_range(const Eigen::Vector3d& origin, const Eigen::Vector3d& unit_dir) const {
  const Hit h = intersect(origin, unit_dir);
  return h.hit ? h.range : 0.0;
}

double Scene::clearance(const Eigen::Vector3d& p) const {
  // Fibonacci sphere of directions: approximate, for scenes that know no better.
  const int n = 256;
  double best = std::numeric_limits<double>::infinity();
  for (int k = 0; k < n; ++k) {
    const double z = 1.0 - (2.0 * k + 1.0) / n;
    const double r = std::sqrt(std::max(0.0, 1.0 - z * z));
    const double phi = k * 2.399963229728653;
    const double range = trace_range(p, Eigen::Vector3d(r * std::cos(phi), r * std::sin(phi), z));
    if (range > 0) best = std::min(best, range);
  }
  return best;
}

}  // namespace odgs::synth
