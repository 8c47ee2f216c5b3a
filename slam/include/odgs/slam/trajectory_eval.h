#pragma once
// Trajectory accuracy: Sim(3) Umeyama alignment (monocular scale), ATE and RPE.
#include <limits>
#include <string>
#include <vector>

#include "odgs/capture/trajectory_io.h"

namespace odgs::slam {

struct Sim3 {
  double scale = 1.0;
  Eigen::Matrix3d R = Eigen::Matrix3d::Identity();
  Eigen::Vector3d t = Eigen::Vector3d::Zero();
  Eigen::Vector3d operator*(const Eigen::Vector3d& p) const { return scale * (R * p) + t; }
};

// Least-squares similarity taking `src` onto `dst` (Umeyama 1991). Needs >= 3 points
// that are not collinear for a unique rotation; throws InputError on size mismatch or < 2.
Sim3 umeyama_sim3(const std::vector<Eigen::Vector3d>& src, const std::vector<Eigen::Vector3d>& dst,
                  bool with_scale = true);

struct EvalOptions {
  double max_time_diff_s = 0.005;  // association tolerance for timestamps
  bool with_scale = true;          // Sim(3) (monocular) or SE(3)
  int rpe_delta = 1;               // RPE over pairs this many associated poses apart
  void check() const;
};

struct TrajectoryErrors {
  int num_estimated = 0;
  int num_ground_truth = 0;
  int num_associated = 0;
  double fraction_with_pose = 0;  // associated / ground-truth poses
  double path_length_m = 0;       // of the ground truth (all poses)
  double ate_rmse_m = 0, ate_mean_m = 0, ate_median_m = 0, ate_max_m = 0;
  double ate_rmse_percent = 0;    // of path_length_m
  // After scale alignment; NaN when no associated pair is rpe_delta apart (a log shorter
  // than the delta): "not measured", never a perfect 0.
  double rpe_trans_rmse_m = std::numeric_limits<double>::quiet_NaN();
  double rpe_rot_rmse_deg = std::numeric_limits<double>::quiet_NaN();
  int rpe_pairs = 0;
  Sim3 alignment;                 // estimate -> ground truth
};

TrajectoryErrors evaluate_trajectory(const std::vector<StampedPose>& estimate,
                                     const std::vector<StampedPose>& ground_truth, const EvalOptions& options);

// Reads TUM (8 columns) or a 360VO gt.txt (9 columns: timestamp frame_id tx ty tz qx qy qz qw):
// odgs::read_trajectory (capture/trajectory_io.h).
std::vector<StampedPose> read_trajectory_any(const std::string& path);

}  // namespace odgs::slam
