#include "odgs/splat/floor_bound.h"

#include <cmath>
#include <limits>

namespace odgs::splat {

bool valid_floor_plane(const FloorPlane& floor) {
  return floor.allFinite() && std::abs(floor.head<3>().norm() - 1.0) < 1e-6;
}

bool floor_within_reach(const FloorPlane& floor, const std::vector<Eigen::Vector3d>& centres, double reach,
                        const Eigen::Vector3d& y, const Eigen::Vector3d* extra_centre) {
  if (reach <= 0) return true;
  const Eigen::Vector3d n = floor.head<3>();
  const double d = floor.w();
  auto near = [&](const Eigen::Vector3d& c) {
    const double hc = n.dot(c) + d;
    if (!(hc > 0)) return false;
    Eigen::Vector3d along = y - c;
    along -= n * n.dot(along);  // the offset along the floor
    return along.squaredNorm() <= reach * reach * hc * hc;
  };
  if (extra_centre && near(*extra_centre)) return true;
  for (const Eigen::Vector3d& c : centres)
    if (near(c)) return true;
  return false;
}

std::size_t move_gaussians_above_floor(GaussianModel* model, const FloorPlane& floor,
                                       const std::vector<Eigen::Vector3d>& centres, double tolerance, double reach) {
  if (centres.empty() || !valid_floor_plane(floor)) return 0;
  const Eigen::Vector3d n = floor.head<3>();
  const double d = floor.w();
  GaussianModel& m = *model;
  std::size_t moved = 0;
  for (std::size_t i = 0; i < m.size(); ++i) {
    const Eigen::Vector3d x(m.mean[3 * i], m.mean[3 * i + 1], m.mean[3 * i + 2]);
    const double hx = n.dot(x) + d;
    if (!(hx < 0)) continue;  // on or above the floor (NaN too: not ours to judge)
    std::size_t best = 0;
    double best_d2 = std::numeric_limits<double>::infinity();
    for (std::size_t k = 0; k < centres.size(); ++k) {
      const double d2 = (centres[k] - x).squaredNorm();
      if (d2 < best_d2) best_d2 = d2, best = k;
    }
    const Eigen::Vector3d& c = centres[best];
    const double hc = n.dot(c) + d;
    if (!(hc > 0) || hx >= -tolerance * hc) continue;
    // The ray c -> x meets the floor at c + s (x - c), s = hc / (hc - hx) in (0, 1).
    const double s = hc / (hc - hx);
    const Eigen::Vector3d y = c + s * (x - c);
    if (!floor_within_reach(floor, centres, reach, y)) continue;  // the floor may step down there
    for (int k = 0; k < 3; ++k) {
      m.mean[3 * i + k] = static_cast<float>(y[k]);
      m.log_scale[3 * i + k] += static_cast<float>(std::log(s));
    }
    ++moved;
  }
  return moved;
}

}  // namespace odgs::splat
