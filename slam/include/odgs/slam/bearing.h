#pragma once
// Bearings: every observation in slam/ is a unit direction in the camera frame (OpenCV
// axes, conventions.h). Solvers never see pixels, so the seam and the poles are not special.
#include <Eigen/Core>
#include <vector>

#include "odgs/capture/pose.h"

namespace odgs::slam {

// Eigen::Vector3d needs no alignment, so a plain std::vector is safe to share.
using Bearings = std::vector<Eigen::Vector3d>;
using Points3d = std::vector<Eigen::Vector3d>;

// Angle (radians) between two directions of any non-zero length.
double angle_between(const Eigen::Vector3d& a, const Eigen::Vector3d& b);

// OpenGV's angular scores: 1 - cos(theta) for one view (absolute pose); the relative-pose
// problem adds the scores of both views, so its RANSAC threshold is twice that.
double one_minus_cos(double angle_rad);

// Radians of one "equatorial pixel" of an ERP image `width` pixels wide (2 pi / W).
inline double equatorial_pixel_rad(int width) { return 2.0 * 3.14159265358979323846 / width; }

}  // namespace odgs::slam
