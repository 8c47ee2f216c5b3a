#pragma once
// Minimal-solver RANSAC on bearings (OpenGV) and two-view triangulation.
//
// Contracts (COLMAP style): estimate_* returns a model plus its inlier set; *_residuals
// returns one angular residual (radians) per correspondence for a given model, so callers
// can re-select inliers after refinement with the same definition RANSAC used.
#include <vector>

#include "odgs/capture/pose.h"
#include "odgs/slam/bearing.h"

namespace odgs::slam {

struct RansacOptions {
  double max_error_deg = 0.5;  // inlier angle (per view); OpenGV threshold derived from it
  int max_iterations = 500;
  double probability = 0.999;
  bool random_seed = false;  // false: OpenGV's fixed seed (deterministic)
  int min_inliers = 15;      // below this the estimate is reported as failed
  bool refine = true;        // optimize_nonlinear on the inliers, then re-select inliers
  void check() const;        // throws InputError naming the field
};

enum class RelativePoseSolver { kNister, kStewenius };

struct RelativePoseOptions {
  RansacOptions ransac;
  RelativePoseSolver solver = RelativePoseSolver::kNister;
  void check() const;
};

struct PoseEstimate {
  bool success = false;
  // Relative pose: T_12, view 2 in view 1 (p1 = R p2 + t), |t| = 1.
  // Absolute pose: T_wc (camera to world).
  Pose pose;
  std::vector<int> inliers;  // indices into the input correspondences
  int iterations = 0;
};

// Relative pose from bearing correspondences f1[i] <-> f2[i] (same size, >= 8).
PoseEstimate estimate_relative_pose(const Bearings& f1, const Bearings& f2, const RelativePoseOptions& options);
// Per correspondence: the larger of the two angles between each bearing and the epipolar
// plane of T_12 (radians).
std::vector<double> relative_pose_residuals(const Bearings& f1, const Bearings& f2, const Pose& T_12);

// Absolute pose (Kneip P3P in RANSAC) from camera bearings and world points (>= 4).
PoseEstimate estimate_absolute_pose(const Bearings& f, const Points3d& X_w, const RansacOptions& options);
// Per correspondence: angle between the bearing and the direction to the point (radians).
std::vector<double> absolute_pose_residuals(const Bearings& f, const Points3d& X_w, const Pose& T_wc);

// Rotation only (f1[i] = R_12 f2[i]): 2-point RANSAC with Kabsch refits. Used to follow a
// camera that turns without translating while initialisation waits for parallax, and to
// tell such motion from a real baseline. pose.t is zero.
PoseEstimate estimate_rotation(const Bearings& f1, const Bearings& f2, const RansacOptions& options);

struct TriangulationOptions {
  double min_parallax_deg = 1.0;    // angle between the two rays at the point
  double max_error_deg = 0.5;       // angle between each bearing and the reprojected point
  void check() const;
};

// Midpoint triangulation of one correspondence seen from two camera poses (T_wc). Fails
// (returns false) when the parallax is too small, when the point is not in front along
// BOTH bearings (no z > 0 test: on a sphere "front" is the ray direction), or when
// either angular error is too large.
bool triangulate_point(const Pose& T_w1, const Eigen::Vector3d& f1, const Pose& T_w2, const Eigen::Vector3d& f2,
                       const TriangulationOptions& options, Eigen::Vector3d* X_w);
// The parallax angle (radians) of a world point between two camera centres.
double parallax_angle(const Pose& T_w1, const Pose& T_w2, const Eigen::Vector3d& X_w);

}  // namespace odgs::slam
