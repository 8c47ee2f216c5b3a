#pragma once
// Metric scale of a monocular map from a known camera height above the floor.
//
// A monocular map has an arbitrary scale. A robot whose camera sits at a fixed, known
// height h above a floor gives it back: fit the floor plane to the map points below the
// cameras, take the median distance H of the keyframe centres to that plane (map units),
// and scale = h / H.
//
// Contracts (COLMAP style):
//   estimate_ground_plane(points, poses, options) -> plane + inliers (or ok = false + reason)
//   ground_plane_residuals(points, plane)          -> signed distance per point (map units)
//   estimate_metric_scale(points, poses, h, opts)  -> scale + the plane it used
// Degenerate input (no points, NaNs, no floor, only walls, ...) never throws: the result
// says ok = false and `reason` says why. Invalid options / a non-positive height throw
// InputError naming the field. Deterministic: RANSAC uses a fixed seed. Cost: O(points x
// keyframes) for the candidates, O(max_candidates^2) at most for the rest.
// ODGS_SLAM_DEBUG=1 in the environment prints the fit's intermediate counts.
#include <cstdint>
#include <string>
#include <vector>

#include "odgs/capture/pose.h"
#include "odgs/slam/bearing.h"

namespace odgs::slam {

// Oriented plane {x : normal . x + offset = 0}; `normal` is unit and points from the floor
// towards the cameras (world "up" when the plane is the floor).
struct Plane {
  Eigen::Vector3d normal = Eigen::Vector3d::UnitZ();
  double offset = 0.0;
  double signed_distance(const Eigen::Vector3d& x) const { return normal.dot(x) + offset; }
};

// The floor fit, in order (all lengths relative to the camera height, so any map scale):
//  1. candidates: finite points steeply enough below some keyframe (its +y axis), not too far;
//  2. lower envelope: points standing above nearby lower points are dropped (wall feet and
//     box sides seen from a camera close to them); the noise of the map along the up axis
//     (mean of the cameras' -y axes) is measured from horizontal nearest neighbours;
//  3. floor level: the lowest peak of the height density (kernel = that noise) with enough
//     density (box tops and tables are peaks above it, the noise tail below it is no peak);
//  4. RANSAC (3 points, MSAC, fixed seed) on the slab around that level, normals within
//     max_tilt_deg of the up axis (walls rejected), then least-squares refits. A level that
//     holds no such plane with min_inliers (a few points of a stair step below a landing)
//     is skipped for the next peak up.
// Limits: a lower level with enough points and density (stairs or a pit beside the path,
// a balcony's floor below) is taken for the floor; the floor must be textured somewhere
// between min_depression_deg and the feature extractor's latitude limit.
struct GroundPlaneOptions {
  // Candidate points: seen from some keyframe at least this far below its horizon (angle
  // between the direction to the point and the camera's horizontal plane, towards its +y
  // "down" axis). 35 deg keeps walls beyond ~1.4 camera heights out of the set.
  double min_depression_deg = 35.0;
  // ... and no farther from that keyframe than this many times the median candidate
  // distance (far points are the least accurately triangulated).
  double max_distance_factor = 3.0;
  int min_candidates = 30;
  // More candidates than this are thinned by a deterministic stride (the wall and noise
  // tests compare every pair of candidates).
  int max_candidates = 4000;
  // Smallest inlier band, as a share of the rough camera height (median depth of the
  // candidates below their camera); the measured map noise widens it where larger.
  double inlier_threshold = 0.04;
  int min_inliers = 20;
  // The floor normal must be within this angle of the mean camera down axis (rejects
  // walls and ramps; the cameras are assumed mounted roughly level).
  double max_tilt_deg = 20.0;
  // Cameras whose down axes average to a shorter vector than this are not level-mounted
  // (or the poses are garbage): no "below" can be defined.
  double min_down_agreement = 0.8;
  // Levels are the density peaks with at least this share of the highest peak's density;
  // the lowest one that holds a level plane is the floor (step 4).
  double lowest_plane_min_support = 0.3;
  int ransac_iterations = 1000;
  std::uint64_t seed = 0;
  int refine_iterations = 3;  // least-squares refits, re-selecting inliers each time
  void check() const;         // throws InputError naming the field
};

struct GroundPlaneEstimate {
  bool ok = false;
  std::string reason;               // why not ok (empty when ok)
  Plane plane;                      // valid when ok; normal points up (towards the cameras)
  double band = 0.0;                // inlier band (map units): max(threshold, measured noise)
  std::vector<int> candidates;      // indices into the input points below the cameras (step 1)
  std::vector<int> inliers;         // indices into the input points within `band` of the plane
  double tilt_deg = 0.0;            // angle between plane normal and -(mean camera down)
  Eigen::Vector3d mean_down = Eigen::Vector3d::Zero();  // unit mean of the cameras' +y axes (world)
};

// Fits the floor under the cameras. `points`: map points in world coordinates (non-finite
// ones are skipped); `T_wc`: keyframe camera-to-world poses, OpenCV axes (y down).
GroundPlaneEstimate estimate_ground_plane(const Points3d& points, const std::vector<Pose>& T_wc,
                                          const GroundPlaneOptions& options);

// Signed distance of every point to the plane (positive on the cameras' side).
std::vector<double> ground_plane_residuals(const Points3d& points, const Plane& plane);

// Unit mean of the cameras' down (+y) axes in world coordinates: a gravity direction for
// level-mounted cameras, without any map points. Zero when there is no finite pose or
// the axes cancel out.
Eigen::Vector3d mean_camera_down(const std::vector<Pose>& T_wc);

// Gravity direction (unit, world) from a floor plane: -plane.normal.
inline Eigen::Vector3d gravity_direction(const Plane& floor) { return -floor.normal; }

// Rotation R such that R * floor.normal = +z: applied to the map (world) it makes the
// floor horizontal with z up, as the world convention wants. Minimal rotation (no yaw).
Eigen::Quaterniond rotation_to_z_up(const Plane& floor);

struct MetricScaleOptions {
  GroundPlaneOptions ground;
  // Relative standard deviation of the keyframe heights above the plane above which the
  // estimate is refused: a fixed-height camera cannot show much, so a large spread means
  // the plane is not the floor the camera rides on (or the map is bent).
  double max_height_spread = 0.25;
  void check() const;  // throws InputError naming the field
};

struct MetricScaleEstimate {
  bool ok = false;
  std::string reason;              // why not ok (empty when ok)
  double scale = 1.0;              // multiply map lengths by this to get metres
  Plane plane;                     // the floor, map units (before scaling)
  int num_candidates = 0;
  int num_inliers = 0;
  int num_cameras = 0;             // keyframes with a finite pose
  double camera_height_map = 0.0;  // median keyframe height above the plane, map units
  double height_spread = 0.0;      // std-dev / median of those heights (unitless)
  double tilt_deg = 0.0;           // floor normal vs mean camera down axis
};

// scale = camera_height / (median distance of the keyframe centres to the floor plane).
// `points`: e.g. Tracker::map_points (>= 2 observations); `T_wc`: the keyframes' poses.
// `camera_height` (metres) must be finite and > 0 (InputError otherwise).
MetricScaleEstimate estimate_metric_scale(const Points3d& points, const std::vector<Pose>& T_wc,
                                          double camera_height, const MetricScaleOptions& options = {});

}  // namespace odgs::slam
