#pragma once
// Range samples of a view from a point cloud (an SfM result, or the log's points3d.ply): the
// cloud's points the view plausibly sees, in the view's camera frame, for the sparse range
// term of the loss (LossOptions::depth_weight, View::depth_points). A sparse cloud says
// nothing certain about what lies between its points, so visibility is decided two ways:
//  - against the cloud itself: each point stands for a disc of its neighbour spacing on its
//    neighbours' plane (a surfel), drawn into a z-buffer of the view as a circle of the
//    disc's radius x the cosine of its incidence (a floor seen at a grazing angle covers
//    little of the view); a point further than (1 + occlusion_margin) x the far edge of the
//    nearest disc over its pixel is hidden (the next room seen through a textured wall).
//    Cheap and map-free;
//  - against the map (filter_by_rendered_range): a point further than (1 + map_margin) x the
//    map's rendered median range at its pixel lies behind a surface the map already holds.
#include <vector>

#include <Eigen/Core>

#include "odgs/capture/camera_model.h"
#include "odgs/capture/pose.h"

namespace odgs::splat {

struct RangeSampleOptions {
  double surfel_scale = 1.0;       // disc radius = this x the point's neighbour spacing
  double max_surfel_deg = 10.0;    // ... at most this angle as seen from the view
  double occlusion_margin = 0.1;   // relative range margin behind a disc's far edge
  double map_margin = 0.25;        // relative margin over the map's rendered median range
  double min_range = 0.2;          // nearer points are not samples (map units)
  // Trainer: at this iteration (of reference_iterations, scaled like the other schedules)
  // every view's samples are checked against the map (filter_by_rendered_range); 0 = never.
  long long map_check_iteration = 0;
  void check() const;              // throws InputError naming the field
};

// The points of `world` (world frame) that project into the camera at pose T_wc and are not
// hidden by the others' discs, in the camera frame, in the cloud's order. spacing[i] is the
// neighbour spacing of point i (init.h neighbour_spacing; < 0 = none: a one-pixel disc),
// normal[i] its world-frame surface normal (neighbour_normals; zero = unknown: the disc
// faces the view). Throws std::invalid_argument when the sizes differ.
std::vector<Eigen::Vector3f> visible_range_samples(const std::vector<Eigen::Vector3f>& world,
                                                   const std::vector<float>& spacing,
                                                   const std::vector<Eigen::Vector3f>& normal, const CameraModel& camera,
                                                   const Pose& T_wc, const RangeSampleOptions& options);

// Keeps the samples (camera frame) whose range is at most (1 + map_margin) x the rendered
// median range at their pixel (median_range: H*W of the camera, <= 0 = none there). A sample
// where the map has no surface is kept: nothing occludes it yet.
std::vector<Eigen::Vector3f> filter_by_rendered_range(const std::vector<Eigen::Vector3f>& samples,
                                                      const CameraModel& camera, const float* median_range,
                                                      const RangeSampleOptions& options);

}  // namespace odgs::splat
