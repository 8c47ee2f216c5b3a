#include "odgs/slam/bundle_adjustment.h"

#include <ceres/ceres.h>
#include <ceres/manifold.h>

#include <array>
#include <cmath>
#include <string>

#include "odgs/capture/error.h"
#include "sphere_residual.h"

namespace odgs::slam {

void BundleOptions::check() const {
  if (!(pixels_per_radian > 0)) throw InputError("BundleOptions", 0, "pixels_per_radian must be > 0");
  if (!(huber_px > 0)) throw InputError("BundleOptions", 0, "huber_px must be > 0");
  if (!(outlier_chi2 > 0)) throw InputError("BundleOptions", 0, "outlier_chi2 must be > 0");
  if (max_iterations < 1) throw InputError("BundleOptions", 0, "max_iterations must be >= 1");
  if (num_threads < 1) throw InputError("BundleOptions", 0, "num_threads must be >= 1");
  if (!(max_solver_time_s > 0)) throw InputError("BundleOptions", 0, "max_solver_time_s must be > 0");
}

Eigen::Vector2d sphere_residual_px(const Pose& T_wc, const Eigen::Vector3d& X_w, const Eigen::Vector3d& bearing,
                                   double pixels_per_radian) {
  const Pose T_cw = T_wc.inverse();
  const SphereTangentResidual functor(bearing, pixels_per_radian);
  Eigen::Vector2d r;
  const Eigen::Vector4d q = T_cw.q.coeffs();
  if (!functor(q.data(), T_cw.t.data(), X_w.data(), r.data())) r.setConstant(1e6);
  return r;
}

double sphere_error_sq_px(const Pose& T_wc, const Eigen::Vector3d& X_w, const Eigen::Vector3d& bearing,
                          double pixels_per_radian) {
  const Eigen::Vector3d Xc = T_wc.q.conjugate() * (X_w - T_wc.t);
  // The tangent residual is small again near the antipode: reject points behind the ray.
  if (Xc.dot(bearing) <= 0) return 1e12;
  return sphere_residual_px(T_wc, X_w, bearing, pixels_per_radian).squaredNorm();
}

BundleSummary solve_bundle(BundleProblem* problem, const BundleOptions& options) {
  options.check();
  BundleProblem& p = *problem;
  const std::size_t nc = p.T_wc.size(), np = p.points.size();
  if (p.camera_fixed.size() != nc) throw InputError("BundleProblem", 0, "camera_fixed size differs from T_wc");
  if (!p.point_fixed.empty() && p.point_fixed.size() != np)
    throw InputError("BundleProblem", 0, "point_fixed size differs from points");
  for (const auto& o : p.observations)
    if (o.camera < 0 || o.camera >= static_cast<int>(nc) || o.point < 0 || o.point >= static_cast<int>(np))
      throw InputError("BundleProblem", 0, "observation index out of range");

  // Ceres works on T_cw: the residual is then a direct function of the parameters.
  std::vector<std::array<double, 4>> q(nc);
  std::vector<std::array<double, 3>> t(nc);
  for (std::size_t c = 0; c < nc; ++c) {
    const Pose T_cw = p.T_wc[c].inverse();
    Eigen::Map<Eigen::Vector4d>(q[c].data()) = T_cw.q.coeffs();
    Eigen::Map<Eigen::Vector3d>(t[c].data()) = T_cw.t;
  }
  BundleSummary summary;
  summary.inlier.assign(p.observations.size(), true);
  double sq = 0;
  for (const auto& o : p.observations)
    sq += std::min(1e8, sphere_error_sq_px(p.T_wc[o.camera], p.points[o.point], o.bearing, options.pixels_per_radian));
  summary.initial_rms_px = p.observations.empty() ? 0 : std::sqrt(sq / p.observations.size());

  const int passes = options.two_pass ? 2 : 1;
  for (int pass = 0; pass < passes; ++pass) {
    ceres::Problem::Options po;
    ceres::Problem cp(po);
    std::vector<bool> cam_used(nc, false), point_used(np, false);
    for (std::size_t i = 0; i < p.observations.size(); ++i) {
      if (!summary.inlier[i]) continue;
      const auto& o = p.observations[i];
      const bool fixed_point = !p.point_fixed.empty() && p.point_fixed[o.point];
      if (fixed_point) {
        cp.AddResidualBlock(SphereTangentPoseResidual::create(o.bearing, p.points[o.point], options.pixels_per_radian),
                            new ceres::HuberLoss(options.huber_px), q[o.camera].data(), t[o.camera].data());
      } else {
        cp.AddResidualBlock(SphereTangentResidual::create(o.bearing, options.pixels_per_radian),
                            new ceres::HuberLoss(options.huber_px), q[o.camera].data(), t[o.camera].data(),
                            p.points[o.point].data());
        point_used[o.point] = true;
      }
      cam_used[o.camera] = true;
    }
    int free_cams = 0, free_points = 0;
    for (std::size_t c = 0; c < nc; ++c) {
      if (!cam_used[c]) continue;
      cp.SetManifold(q[c].data(), new ceres::EigenQuaternionManifold);
      if (p.camera_fixed[c]) {
        cp.SetParameterBlockConstant(q[c].data());
        cp.SetParameterBlockConstant(t[c].data());
      } else {
        ++free_cams;
      }
    }
    for (std::size_t j = 0; j < np; ++j) {
      if (!point_used[j]) continue;
      ++free_points;  // fixed points enter their functor as constants
    }
    if (cp.NumResidualBlocks() == 0 || (free_cams == 0 && free_points == 0)) break;
    ceres::Solver::Options so;
    so.linear_solver_type = free_points == 0                                 ? ceres::DENSE_QR
                            : free_cams <= options.dense_schur_max_cameras ? ceres::DENSE_SCHUR
                                                                            : ceres::SPARSE_SCHUR;
    so.max_num_iterations = options.max_iterations;
    so.max_solver_time_in_seconds = options.max_solver_time_s;
    so.num_threads = options.num_threads;
    so.logging_type = ceres::SILENT;
    so.minimizer_progress_to_stdout = false;
    ceres::Solver::Summary s;
    ceres::Solve(so, &cp, &s);
    summary.iterations += static_cast<int>(s.iterations.size());
    summary.solved = s.IsSolutionUsable();
    for (std::size_t c = 0; c < nc; ++c) {
      const Eigen::Quaterniond qc(Eigen::Map<const Eigen::Vector4d>(q[c].data()));
      p.T_wc[c] = Pose(qc.normalized(), Eigen::Map<const Eigen::Vector3d>(t[c].data())).inverse();
    }
    for (std::size_t i = 0; i < p.observations.size(); ++i) {
      const auto& o = p.observations[i];
      summary.inlier[i] = sphere_error_sq_px(p.T_wc[o.camera], p.points[o.point], o.bearing,
                                             options.pixels_per_radian) <= options.outlier_chi2;
    }
  }
  sq = 0;
  summary.num_inliers = 0;
  for (std::size_t i = 0; i < p.observations.size(); ++i) {
    if (!summary.inlier[i]) continue;
    const auto& o = p.observations[i];
    sq += sphere_error_sq_px(p.T_wc[o.camera], p.points[o.point], o.bearing, options.pixels_per_radian);
    ++summary.num_inliers;
  }
  summary.final_rms_px = summary.num_inliers ? std::sqrt(sq / summary.num_inliers) : 0;
  return summary;
}

BundleSummary refine_pose(Pose* T_wc, const Points3d& X_w, const Bearings& bearings, const BundleOptions& options) {
  if (X_w.size() != bearings.size()) throw InputError("refine_pose", 0, "points and bearings differ in size");
  BundleProblem p;
  p.T_wc = {*T_wc};
  p.camera_fixed = {false};
  p.points = X_w;
  p.point_fixed.assign(X_w.size(), true);
  p.observations.resize(X_w.size());
  for (std::size_t i = 0; i < X_w.size(); ++i) p.observations[i] = {0, static_cast<int>(i), bearings[i]};
  BundleSummary s = solve_bundle(&p, options);
  *T_wc = p.T_wc[0];
  return s;
}

}  // namespace odgs::slam
