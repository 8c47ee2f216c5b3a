#include "odgs/slam/bearing.h"

#include <cmath>

namespace odgs::slam {

double angle_between(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  // atan2 of cross and dot: accurate for tiny and near-pi angles alike.
  return std::atan2(a.cross(b).norm(), a.dot(b));
}

double one_minus_cos(double angle_rad) {
  // 2 sin^2(x/2) avoids the cancellation of 1 - cos(x) for small x.
  const double s = std::sin(0.5 * angle_rad);
  return 2.0 * s * s;
}

}  // namespace odgs::slam
