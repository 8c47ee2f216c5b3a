#pragma once
// Rigid poses. A Pose is camera-to-world (T_wc) unless its name says otherwise.
#include <Eigen/Core>
#include <Eigen/Geometry>
#include <string>

namespace odgs {

struct Pose {
  Eigen::Quaterniond q = Eigen::Quaterniond::Identity();  // rotation, unit
  Eigen::Vector3d t = Eigen::Vector3d::Zero();              // translation

  Pose() = default;
  Pose(const Eigen::Quaterniond& rotation, const Eigen::Vector3d& translation)
      : q(rotation.normalized()), t(translation) {}
  static Pose from_matrix(const Eigen::Matrix4d& T);

  Eigen::Matrix3d rotation() const { return q.toRotationMatrix(); }
  Eigen::Matrix4d matrix() const;
  Pose inverse() const;
  Eigen::Vector3d operator*(const Eigen::Vector3d& p) const { return q * p + t; }
  Pose operator*(const Pose& other) const { return {q * other.q, q * other.t + t}; }
  bool is_finite() const;
};

// Which order the four quaternion numbers of a text row are in.
enum class QuatOrder { kXYZW, kWXYZ };
QuatOrder parse_quat_order(const std::string& name);  // "xyzw" | "wxyz", throws InputError
const char* to_string(QuatOrder order);

// Builds a unit quaternion from four file numbers. Normalises when |q| is within
// `tolerance` of 1, otherwise throws InputError(context). NaNs throw.
Eigen::Quaterniond quaternion_from_file_values(const double v[4], QuatOrder order,
                                               const std::string& context,
                                               double tolerance = 1e-3);

// Angle between two rotations, radians.
double rotation_angle(const Eigen::Quaterniond& a, const Eigen::Quaterniond& b);

}  // namespace odgs
