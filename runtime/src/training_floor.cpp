#include "training_floor.h"

#include <algorithm>
#include <cstdio>

#include "odgs/slam/metric_scale.h"

namespace odgs::runtime {

TrainingFloor fit_training_floor(const splat::PointCloud& cloud, const std::vector<splat::View>& views) {
  TrainingFloor f;
  slam::Points3d points;
  points.reserve(cloud.xyz.size());
  for (const Eigen::Vector3f& p : cloud.xyz) points.push_back(p.cast<double>());
  std::vector<Pose> poses;
  poses.reserve(views.size());
  for (const splat::View& v : views) poses.push_back(v.T_wc);
  const slam::GroundPlaneEstimate g = slam::estimate_ground_plane(points, poses, slam::GroundPlaneOptions());
  f.candidates = g.candidates.size(), f.inliers = g.inliers.size(), f.tilt_deg = g.tilt_deg;
  if (!g.ok) {
    f.reason = g.reason;
    return f;
  }
  const Eigen::Vector4d plane(g.plane.normal.x(), g.plane.normal.y(), g.plane.normal.z(), g.plane.offset);
  std::vector<double> heights;
  for (const Pose& T : poses) {
    const double h = g.plane.signed_distance(T.t);
    if (h > 0) heights.push_back(h);
  }
  if (heights.empty()) {
    f.reason = "no training camera above the fitted plane";
    return f;
  }
  std::nth_element(heights.begin(), heights.begin() + heights.size() / 2, heights.end());
  f.median_camera_height = heights[heights.size() / 2];
  f.plane = plane;
  return f;
}

std::string describe(const TrainingFloor& floor) {
  char buf[200];
  if (!floor.plane) {
    std::snprintf(buf, sizeof buf, "floor: none (%s)", floor.reason.c_str());
  } else {
    std::snprintf(buf, sizeof buf, "floor: %.2f m below the cameras (median; %zu of %zu points below them, tilt %.1f deg)",
                  floor.median_camera_height, floor.inliers, floor.candidates, floor.tilt_deg);
  }
  return buf;
}

}  // namespace odgs::runtime
