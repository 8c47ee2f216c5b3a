// Absolute pose on bearings with OpenGV (Kneip P3P RANSAC, nonlinear refinement).
#include <opengv/absolute_pose/CentralAbsoluteAdapter.hpp>
#include <opengv/absolute_pose/methods.hpp>
#include <opengv/sac/Ransac.hpp>
#include <opengv/sac_problems/absolute_pose/AbsolutePoseSacProblem.hpp>

#include <memory>

#include "odgs/capture/conventions.h"
#include "odgs/capture/error.h"
#include "odgs/slam/geometry.h"

namespace odgs::slam {

std::vector<double> absolute_pose_residuals(const Bearings& f, const Points3d& X_w, const Pose& T_wc) {
  const Pose T_cw = T_wc.inverse();
  std::vector<double> r(f.size());
  for (std::size_t i = 0; i < f.size(); ++i) r[i] = angle_between(f[i], T_cw * X_w[i]);
  return r;
}

PoseEstimate estimate_absolute_pose(const Bearings& f, const Points3d& X_w, const RansacOptions& options) {
  options.check();
  if (f.size() != X_w.size()) throw InputError("estimate_absolute_pose", 0, "bearings and points differ in size");
  PoseEstimate est;
  if (f.size() < 4) return est;
  using Problem = opengv::sac_problems::absolute_pose::AbsolutePoseSacProblem;
  opengv::bearingVectors_t b;
  opengv::points_t p;
  b.reserve(f.size());
  p.reserve(f.size());
  for (std::size_t i = 0; i < f.size(); ++i) {
    b.push_back(f[i].normalized());
    p.push_back(X_w[i]);
  }
  opengv::absolute_pose::CentralAbsoluteAdapter adapter(b, p);  // keeps references to b, p
  opengv::sac::Ransac<Problem> ransac;
  ransac.sac_model_ = std::make_shared<Problem>(adapter, Problem::KNEIP, options.random_seed);
  const double max_rad = options.max_error_deg * kPi<double> / 180.0;
  ransac.threshold_ = one_minus_cos(max_rad);
  ransac.max_iterations_ = options.max_iterations;
  ransac.probability_ = options.probability;
  if (!ransac.computeModel(0)) return est;
  est.iterations = ransac.iterations_;
  // OpenGV returns [R|t] with R camera->world and t the camera centre: T_wc.
  opengv::transformation_t T = ransac.model_coefficients_;
  if (options.refine && ransac.inliers_.size() >= 4) {
    adapter.sett(T.col(3));
    adapter.setR(T.block<3, 3>(0, 0));
    T = opengv::absolute_pose::optimize_nonlinear(adapter, ransac.inliers_);
  }
  const Eigen::Matrix3d R = T.block<3, 3>(0, 0);
  const Eigen::Vector3d t = T.col(3);
  if (!R.allFinite() || !t.allFinite()) return est;
  est.pose = Pose(Eigen::Quaterniond(R), t);
  const std::vector<double> r = absolute_pose_residuals(f, X_w, est.pose);
  for (std::size_t i = 0; i < r.size(); ++i)
    if (r[i] <= max_rad) est.inliers.push_back(static_cast<int>(i));
  est.success = static_cast<int>(est.inliers.size()) >= options.min_inliers;
  return est;
}

}  // namespace odgs::slam
