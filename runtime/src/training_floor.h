#pragma once
// The floor of an `odgs train` run: the floor plane fitted to the initial point cloud under
// the training cameras (slam::estimate_ground_plane, the same fit the mapping node runs on
// the front end's points), handed to the trainer's floor bound (splat/floor_bound.h).
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "odgs/splat/dataset.h"
#include "odgs/splat/ply.h"

namespace odgs::runtime {

struct TrainingFloor {
  std::optional<Eigen::Vector4d> plane;  // (n, d), n unit and up; empty when the fit failed
  std::string reason;                    // why not (empty when fitted)
  std::size_t candidates = 0, inliers = 0;
  double median_camera_height = 0.0;     // of the training views above the plane (map units)
  double tilt_deg = 0.0;                 // plane normal vs the cameras' mean up axis
};

// Fits the floor to `cloud` seen from the views' camera centres and axes.
TrainingFloor fit_training_floor(const splat::PointCloud& cloud, const std::vector<splat::View>& views);

// One line for the console and the summary: "floor: 1.40 m below the cameras (412 of 530
// points, tilt 0.3 deg)" or "floor: none (reason)".
std::string describe(const TrainingFloor& floor);

}  // namespace odgs::runtime
