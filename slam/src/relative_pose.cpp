// Relative pose on bearings with OpenGV (central 5-point RANSAC, nonlinear refinement).
#include <opengv/relative_pose/CentralRelativeAdapter.hpp>
#include <opengv/relative_pose/methods.hpp>
#include <opengv/sac/Ransac.hpp>
#include <opengv/sac_problems/relative_pose/CentralRelativePoseSacProblem.hpp>

#include <cmath>
#include <memory>

#include "odgs/capture/conventions.h"
#include "odgs/capture/error.h"
#include "odgs/slam/geometry.h"

namespace odgs::slam {
namespace {

opengv::bearingVectors_t to_opengv(const Bearings& b) {
  opengv::bearingVectors_t out;
  out.reserve(b.size());
  for (const auto& v : b) out.push_back(v.normalized());
  return out;
}

std::vector<int> select_inliers(const std::vector<double>& residuals, double max_rad) {
  std::vector<int> in;
  for (std::size_t i = 0; i < residuals.size(); ++i)
    if (residuals[i] <= max_rad) in.push_back(static_cast<int>(i));
  return in;
}

}  // namespace

std::vector<double> relative_pose_residuals(const Bearings& f1, const Bearings& f2, const Pose& T_12) {
  const Eigen::Matrix3d R = T_12.rotation();
  const Eigen::Vector3d t = T_12.t.normalized();
  std::vector<double> r(f1.size());
  for (std::size_t i = 0; i < f1.size(); ++i) {
    const Eigen::Vector3d a = f1[i].normalized();
    const Eigen::Vector3d b = R * f2[i].normalized();  // view-2 bearing in view 1
    const Eigen::Vector3d n = t.cross(b);                // epipolar plane normal (view 1)
    const Eigen::Vector3d m = t.cross(a);
    const double nn = n.norm(), mn = m.norm();
    const double e1 = nn > 1e-12 ? std::asin(std::min(1.0, std::abs(a.dot(n)) / nn)) : 0.0;
    const double e2 = mn > 1e-12 ? std::asin(std::min(1.0, std::abs(b.dot(m)) / mn)) : 0.0;
    r[i] = std::max(e1, e2);
  }
  return r;
}

PoseEstimate estimate_relative_pose(const Bearings& f1, const Bearings& f2, const RelativePoseOptions& options) {
  options.check();
  if (f1.size() != f2.size())
    throw InputError("estimate_relative_pose", 0, "f1 and f2 differ in size");
  PoseEstimate est;
  if (f1.size() < 8) return est;
  using Problem = opengv::sac_problems::relative_pose::CentralRelativePoseSacProblem;
  const opengv::bearingVectors_t b1 = to_opengv(f1), b2 = to_opengv(f2);  // adapter keeps references
  opengv::relative_pose::CentralRelativeAdapter adapter(b1, b2);
  const auto algorithm = options.solver == RelativePoseSolver::kNister ? Problem::NISTER : Problem::STEWENIUS;
  opengv::sac::Ransac<Problem> ransac;
  ransac.sac_model_ = std::make_shared<Problem>(adapter, algorithm, options.ransac.random_seed);
  const double max_rad = options.ransac.max_error_deg * kPi<double> / 180.0;
  // The relative-pose score sums (1 - cos) of both views.
  ransac.threshold_ = 2.0 * one_minus_cos(max_rad);
  ransac.max_iterations_ = options.ransac.max_iterations;
  ransac.probability_ = options.ransac.probability;
  if (!ransac.computeModel(0)) return est;
  est.iterations = ransac.iterations_;
  opengv::transformation_t T = ransac.model_coefficients_;
  std::vector<int> inliers = ransac.inliers_;
  if (options.ransac.refine && static_cast<int>(inliers.size()) >= 8) {
    adapter.sett12(T.col(3));
    adapter.setR12(T.block<3, 3>(0, 0));
    T = opengv::relative_pose::optimize_nonlinear(adapter, inliers);
  }
  Eigen::Matrix3d R = T.block<3, 3>(0, 0);
  Eigen::Vector3d t = T.col(3);
  if (!R.allFinite() || !t.allFinite() || t.norm() < 1e-12) return est;
  est.pose = Pose(Eigen::Quaterniond(R), t.normalized());
  est.inliers = select_inliers(relative_pose_residuals(f1, f2, est.pose), max_rad);
  est.success = static_cast<int>(est.inliers.size()) >= options.ransac.min_inliers;
  return est;
}

}  // namespace odgs::slam
