#pragma once
// The sparse map shared by tracking and mapping: keyframes, map points and the
// covisibility graph (keyframe pairs weighted by shared points), which is what a later
// loop closer needs (candidate search and pose-graph edges).
#include <cstdint>
#include <map>
#include <vector>

#include "odgs/capture/pose.h"
#include "odgs/slam/features.h"

namespace odgs::slam {

struct MapPoint {
  int id = -1;
  Eigen::Vector3d X_w = Eigen::Vector3d::Zero();
  Eigen::Vector3f rgb = Eigen::Vector3f::Zero();  // [0, 1]
  cv::Mat descriptor;                             // 1 x 32, from the first observation
  std::map<int, int> observations;                // keyframe id -> keypoint index
  int first_keyframe = -1;
  int visible = 0;  // times it projected into a tracked frame
  int found = 0;    // times it was matched there
  bool bad = false;
};

struct Keyframe {
  int id = -1;
  std::int64_t frame_index = 0;  // index in the input stream
  double timestamp = 0.0;
  Pose T_wc;
  FrameFeatures features;
  std::vector<int> point_ids;      // per keypoint: map point id or -1
  std::map<int, int> covisibility;  // other keyframe id -> shared map points
};

class Map {
 public:
  int add_keyframe(Keyframe kf);  // assigns and returns the id
  int add_point(const Eigen::Vector3d& X_w, const Eigen::Vector3f& rgb, const cv::Mat& descriptor);
  // Links keypoint `kp` of keyframe `kf` to point `point` (updates covisibility).
  void add_observation(int point, int kf, int kp);
  void erase_observation(int point, int kf);
  void set_bad(int point);  // drops all its observations

  Keyframe& keyframe(int id) { return keyframes_[id]; }
  const Keyframe& keyframe(int id) const { return keyframes_[id]; }
  MapPoint& point(int id) { return points_[id]; }
  const MapPoint& point(int id) const { return points_[id]; }
  const std::vector<Keyframe>& keyframes() const { return keyframes_; }
  const std::vector<MapPoint>& points() const { return points_; }
  int num_keyframes() const { return static_cast<int>(keyframes_.size()); }
  int num_good_points() const;

  // Up to `max` keyframes sharing the most points with `kf`, best first (excluding kf).
  std::vector<int> covisible_keyframes(int kf, int max, int min_shared = 1) const;

 private:
  void link(int a, int b, int delta);
  std::vector<Keyframe> keyframes_;
  std::vector<MapPoint> points_;
};

}  // namespace odgs::slam
