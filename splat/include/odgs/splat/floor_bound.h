#pragma once
// The floor rules of a map whose floor plane is known (the mapping node: fitted to the
// front end's points at every keyframe; `odgs train`: fitted once to the initial cloud).
// A textureless floor gives the photometric loss nothing to place its Gaussians by, and
// densification grows them behind it; these rules keep them on the robot's side of it,
// but only where the floor is known to be: within `reach` x a view's height of that view's
// centre, measured along the floor (farther out it may step down: a lower room, a pit).
#include <cstddef>
#include <vector>

#include <Eigen/Core>

#include "odgs/splat/gaussian_model.h"

namespace odgs::splat {

// Floor plane n . x + d = 0 as (n, d), n unit and pointing up (towards the cameras).
using FloorPlane = Eigen::Vector4d;

// Whether `floor` is a finite plane with a unit normal.
bool valid_floor_plane(const FloorPlane& floor);

// Whether the floor point y lies within reach x h_c of some centre c (h_c its height above
// the floor, measured along the floor); always true when reach <= 0. `extra_centre` counts
// too when non-null.
bool floor_within_reach(const FloorPlane& floor, const std::vector<Eigen::Vector3d>& centres, double reach,
                        const Eigen::Vector3d& y, const Eigen::Vector3d* extra_centre = nullptr);

// Gaussians under the floor by more than tolerance x the nearest centre's height are moved
// onto it along the ray from that centre, their size scaled with the range (they keep
// their footprint in the views near that centre), where the floor is within reach.
// Returns how many moved.
std::size_t move_gaussians_above_floor(GaussianModel* model, const FloorPlane& floor,
                                       const std::vector<Eigen::Vector3d>& centres, double tolerance, double reach);

}  // namespace odgs::splat
