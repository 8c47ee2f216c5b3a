#include <cmath>

#include "odgs/capture/conventions.h"
#include "odgs/slam/geometry.h"

namespace odgs::slam {

double parallax_angle(const Pose& T_w1, const Pose& T_w2, const Eigen::Vector3d& X_w) {
  return angle_between(X_w - T_w1.t, X_w - T_w2.t);
}

bool triangulate_point(const Pose& T_w1, const Eigen::Vector3d& f1, const Pose& T_w2, const Eigen::Vector3d& f2,
                       const TriangulationOptions& options, Eigen::Vector3d* X_w) {
  const double deg = kPi<double> / 180.0;
  const Eigen::Vector3d d1 = (T_w1.q * f1).normalized();
  const Eigen::Vector3d d2 = (T_w2.q * f2).normalized();
  // Rays c1 + s d1 and c2 + u d2: closest points (midpoint method).
  const Eigen::Vector3d c1 = T_w1.t, c2 = T_w2.t, w = c1 - c2;
  const double b = d1.dot(d2), d = d1.dot(w), e = d2.dot(w);
  const double denom = 1.0 - b * b;
  // Rays nearly parallel: parallax too small to triangulate at all.
  if (denom < std::pow(std::sin(std::max(options.min_parallax_deg, 0.05) * deg), 2)) return false;
  const double s = (b * e - d) / denom;
  const double u = (e - b * d) / denom;
  // In front along both bearings (the spherical cheirality test).
  if (!(s > 0) || !(u > 0)) return false;
  const Eigen::Vector3d X = 0.5 * ((c1 + s * d1) + (c2 + u * d2));
  if (parallax_angle(T_w1, T_w2, X) < options.min_parallax_deg * deg) return false;
  const double max_err = options.max_error_deg * deg;
  if (angle_between(d1, X - c1) > max_err || angle_between(d2, X - c2) > max_err) return false;
  if ((X - c1).dot(d1) <= 0 || (X - c2).dot(d2) <= 0) return false;
  *X_w = X;
  return true;
}

}  // namespace odgs::slam
