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

namespace {

void check_problem(const BundleProblem& p) {
  const std::size_t nc = p.T_wc.size(), np = p.points.size();
  if (p.camera_fixed.size() != nc) throw InputError("BundleProblem", 0, "camera_fixed size differs from T_wc");
  if (!p.point_fixed.empty() && p.point_fixed.size() != np)
    throw InputError("BundleProblem", 0, "point_fixed size differs from points");
  for (const auto& o : p.observations)
    if (o.camera < 0 || o.camera >= static_cast<int>(nc) || o.point < 0 || o.point >= static_cast<int>(np))
      throw InputError("BundleProblem", 0, "observation index out of range");
}

// RMS of the tangent error (px) over the observations marked in `use` (all when null),
// each clamped at 1e8 px^2 when `clamp`; *count = how many.
double rms_px(const BundleProblem& p, const BundleOptions& options, const std::vector<bool>* use, bool clamp,
              int* count) {
  double sq = 0;
  int n = 0;
  for (std::size_t i = 0; i < p.observations.size(); ++i) {
    if (use && !(*use)[i]) continue;
    const auto& o = p.observations[i];
    const double e = sphere_error_sq_px(p.T_wc[o.camera], p.points[o.point], o.bearing, options.pixels_per_radian);
    sq += clamp ? std::min(1e8, e) : e;
    ++n;
  }
  if (count) *count = n;
  return n ? std::sqrt(sq / n) : 0;
}

// Ceres works on T_cw: the residual is then a direct function of the parameters.
struct CameraBlocks {
  std::vector<std::array<double, 4>> q;
  std::vector<std::array<double, 3>> t;
};

// One pass's problem over the inlier observations; the free cameras and points it has.
void add_pass_residuals(BundleProblem& p, const BundleOptions& options, const std::vector<bool>& inlier,
                        CameraBlocks& cams, ceres::Problem* cp, int* free_cams, int* free_points) {
  const std::size_t nc = p.T_wc.size(), np = p.points.size();
  std::vector<bool> cam_used(nc, false), point_used(np, false);
  for (std::size_t i = 0; i < p.observations.size(); ++i) {
    if (!inlier[i]) continue;
    const auto& o = p.observations[i];
    const bool fixed_point = !p.point_fixed.empty() && p.point_fixed[o.point];
    if (fixed_point) {
      cp->AddResidualBlock(SphereTangentPoseResidual::create(o.bearing, p.points[o.point], options.pixels_per_radian),
                           new ceres::HuberLoss(options.huber_px), cams.q[o.camera].data(), cams.t[o.camera].data());
    } else {
      cp->AddResidualBlock(SphereTangentResidual::create(o.bearing, options.pixels_per_radian),
                           new ceres::HuberLoss(options.huber_px), cams.q[o.camera].data(), cams.t[o.camera].data(),
                           p.points[o.point].data());
      point_used[o.point] = true;
    }
    cam_used[o.camera] = true;
  }
  *free_cams = 0, *free_points = 0;
  for (std::size_t c = 0; c < nc; ++c) {
    if (!cam_used[c]) continue;
    cp->SetManifold(cams.q[c].data(), new ceres::EigenQuaternionManifold);
    if (p.camera_fixed[c]) {
      cp->SetParameterBlockConstant(cams.q[c].data());
      cp->SetParameterBlockConstant(cams.t[c].data());
    } else {
      ++*free_cams;
    }
  }
  for (std::size_t j = 0; j < np; ++j) *free_points += point_used[j];  // fixed points enter their functor as constants
}

ceres::Solver::Options solver_options(const BundleOptions& options, int free_cams, int free_points) {
  ceres::Solver::Options so;
  so.linear_solver_type = free_points == 0                                 ? ceres::DENSE_QR
                          : free_cams <= options.dense_schur_max_cameras ? ceres::DENSE_SCHUR
                                                                          : ceres::SPARSE_SCHUR;
  so.max_num_iterations = options.max_iterations;
  so.max_solver_time_in_seconds = options.max_solver_time_s;
  so.num_threads = options.num_threads;
  so.logging_type = ceres::SILENT;
  so.minimizer_progress_to_stdout = false;
  return so;
}

}  // namespace

BundleSummary solve_bundle(BundleProblem* problem, const BundleOptions& options) {
  options.check();
  BundleProblem& p = *problem;
  check_problem(p);
  const std::size_t nc = p.T_wc.size();
  CameraBlocks cams;
  cams.q.resize(nc), cams.t.resize(nc);
  for (std::size_t c = 0; c < nc; ++c) {
    const Pose T_cw = p.T_wc[c].inverse();
    Eigen::Map<Eigen::Vector4d>(cams.q[c].data()) = T_cw.q.coeffs();
    Eigen::Map<Eigen::Vector3d>(cams.t[c].data()) = T_cw.t;
  }
  BundleSummary summary;
  summary.inlier.assign(p.observations.size(), true);
  summary.initial_rms_px = rms_px(p, options, nullptr, true, nullptr);

  const int passes = options.two_pass ? 2 : 1;
  for (int pass = 0; pass < passes; ++pass) {
    ceres::Problem::Options po;
    ceres::Problem cp(po);
    int free_cams = 0, free_points = 0;
    add_pass_residuals(p, options, summary.inlier, cams, &cp, &free_cams, &free_points);
    if (cp.NumResidualBlocks() == 0 || (free_cams == 0 && free_points == 0)) break;
    ceres::Solver::Summary s;
    ceres::Solve(solver_options(options, free_cams, free_points), &cp, &s);
    summary.iterations += static_cast<int>(s.iterations.size());
    summary.solved = s.IsSolutionUsable();
    for (std::size_t c = 0; c < nc; ++c) {
      const Eigen::Quaterniond qc(Eigen::Map<const Eigen::Vector4d>(cams.q[c].data()));
      p.T_wc[c] = Pose(qc.normalized(), Eigen::Map<const Eigen::Vector3d>(cams.t[c].data())).inverse();
    }
    for (std::size_t i = 0; i < p.observations.size(); ++i) {
      const auto& o = p.observations[i];
      summary.inlier[i] = sphere_error_sq_px(p.T_wc[o.camera], p.points[o.point], o.bearing,
                                             options.pixels_per_radian) <= options.outlier_chi2;
    }
  }
  summary.final_rms_px = rms_px(p, options, &summary.inlier, false, &summary.num_inliers);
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
