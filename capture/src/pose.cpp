#include "odgs/capture/pose.h"

#include <cmath>

#include "odgs/capture/error.h"

namespace odgs {

Pose Pose::from_matrix(const Eigen::Matrix4d& T) {
  return Pose(Eigen::Quaterniond(Eigen::Matrix3d(T.block<3, 3>(0, 0))), T.block<3, 1>(0, 3));
}

Eigen::Matrix4d Pose::matrix() const {
  Eigen::Matrix4d T = Eigen::Matrix4d::Identity();
  T.block<3, 3>(0, 0) = rotation();
  T.block<3, 1>(0, 3) = t;
  return T;
}

Pose Pose::inverse() const {
  const Eigen::Quaterniond qi = q.conjugate();
  return {qi, -(qi * t)};
}

bool Pose::is_finite() const { return q.coeffs().allFinite() && t.allFinite(); }

QuatOrder parse_quat_order(const std::string& name) {
  if (name == "xyzw") return QuatOrder::kXYZW;
  if (name == "wxyz") return QuatOrder::kWXYZ;
  throw InputError("quaternion order '" + name + "' is not one of: xyzw, wxyz");
}

const char* to_string(QuatOrder order) { return order == QuatOrder::kXYZW ? "xyzw" : "wxyz"; }

Eigen::Quaterniond quaternion_from_file_values(const double v[4], QuatOrder order,
                                               const std::string& context, double tolerance) {
  for (int i = 0; i < 4; ++i) {
    if (!std::isfinite(v[i])) throw InputError(context + ": quaternion has a non-finite value");
  }
  Eigen::Quaterniond q = order == QuatOrder::kXYZW ? Eigen::Quaterniond(v[3], v[0], v[1], v[2])
                                                   : Eigen::Quaterniond(v[0], v[1], v[2], v[3]);
  const double n = q.norm();
  if (std::abs(n - 1.0) > tolerance) {
    throw InputError(context + ": quaternion norm " + std::to_string(n) +
                     " is not 1 (tolerance " + std::to_string(tolerance) + ", order " +
                     to_string(order) + ")");
  }
  q.coeffs() /= n;
  return q;
}

double rotation_angle(const Eigen::Quaterniond& a, const Eigen::Quaterniond& b) {
  return a.angularDistance(b);
}

}  // namespace odgs
