#pragma once
#include <memory>

#include "odgs/slam/tracker.h"

namespace odgs::slam {

// Working state of the frame being tracked.
struct Tracker::FrameState {
  std::int64_t index = 0;
  double timestamp = 0;
  FrameFeatures f;
  std::unique_ptr<KeypointGrid> grid;
  bool has_pose = false;
  Pose T_wc;
  std::vector<int> point_of_kp;  // per keypoint: matched map point or -1
  std::vector<int> match_dist;   // Hamming distance of that match
  int num_tracked = 0;
  bool keyframe = false;
};

}  // namespace odgs::slam
