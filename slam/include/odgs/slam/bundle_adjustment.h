#pragma once
// Ceres refinement on the unit sphere: pose-only refinement and (sliding-window) bundle
// adjustment. Residual: the predicted direction projected on the tangent plane of the
// observed bearing, scaled to equatorial pixels (W / 2 pi per radian), so the Huber
// threshold and chi-square gates are in familiar pixel units, with no seam and no pole.
#include <vector>

#include "odgs/capture/pose.h"
#include "odgs/slam/bearing.h"

namespace odgs::slam {

struct BundleOptions {
  double pixels_per_radian = 512 / (2 * 3.14159265358979323846);  // W / 2 pi of the ERP input
  double huber_px = 2.447;          // sqrt(5.991): 95 % of a 2-D Gaussian with sigma 1 px
  double outlier_chi2 = 5.991;      // observations above this (px^2) are dropped after pass 1
  int max_iterations = 10;          // per pass
  bool two_pass = true;             // pass 1 robust, drop outliers, pass 2 on the rest
  double max_solver_time_s = 1e9;   // cap for real-time use
  int num_threads = 1;
  int dense_schur_max_cameras = 100;  // DENSE_SCHUR up to this many free cameras, SPARSE_SCHUR above
  void check() const;               // throws InputError naming the field
};

struct BundleObservation {
  int camera = 0;
  int point = 0;
  Eigen::Vector3d bearing = Eigen::Vector3d::UnitZ();  // unit, camera frame
};

struct BundleProblem {
  std::vector<Pose> T_wc;
  std::vector<bool> camera_fixed;  // same size as T_wc; hold >= 2 (monocular gauge)
  Points3d points;
  std::vector<bool> point_fixed;   // empty = all free
  std::vector<BundleObservation> observations;
};

struct BundleSummary {
  bool solved = false;
  double initial_rms_px = 0;  // RMS residual over all observations before
  double final_rms_px = 0;    // RMS over the inliers after
  int iterations = 0;
  std::vector<bool> inlier;   // per observation, after the last pass
  int num_inliers = 0;
};

// Tangent-plane residual (equatorial px) of one observation for a camera/point pair;
// the same formula the cost functor uses, for gating outside Ceres.
Eigen::Vector2d sphere_residual_px(const Pose& T_wc, const Eigen::Vector3d& X_w, const Eigen::Vector3d& bearing,
                                   double pixels_per_radian);
// Squared residual, but points behind the bearing (angle > 90 deg) count as huge.
double sphere_error_sq_px(const Pose& T_wc, const Eigen::Vector3d& X_w, const Eigen::Vector3d& bearing,
                          double pixels_per_radian);

// Refines poses and points in place. Throws InputError when sizes disagree.
BundleSummary solve_bundle(BundleProblem* problem, const BundleOptions& options);

// Refines one camera pose against fixed world points (pose-only BA).
BundleSummary refine_pose(Pose* T_wc, const Points3d& X_w, const Bearings& bearings, const BundleOptions& options);

}  // namespace odgs::slam
