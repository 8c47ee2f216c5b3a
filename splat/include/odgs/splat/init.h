#pragma once
// Initial Gaussian models (3DGS): one Gaussian per point, isotropic scale from the mean
// distance to the k nearest neighbours (k-d tree), identity rotation, opacity 0.1,
// colour from the points (grey when they have none); or random points in a box.
#include <Eigen/Geometry>
#include <cstdint>
#include <vector>

#include "odgs/splat/gaussian_model.h"
#include "odgs/splat/ply.h"

namespace odgs::splat {

struct InitOptions {
  int knn = 3;                  // neighbours for the initial scale
  float initial_opacity = 0.1f;  // alpha, before the logit
  float min_scale = 1e-7f;      // floor of the initial scale (metres); 3DGS clamps at 1e-7 (squared distance)
  float max_scale = 0.0f;       // cap of the initial scale (0 = none), guards isolated points
  int max_sh_degree = kMaxShDegree;
  void check() const;
};

// Each point's RMS distance to its k nearest neighbours (k-d tree; the initial scale of
// init_from_points); -1 for a point without neighbours (a cloud of one point).
std::vector<float> neighbour_spacing(const std::vector<Eigen::Vector3f>& points, int k);

// Each point's surface normal from its k nearest neighbours (the direction of least spread,
// unit, either sign); zero where they do not lie on a plane (a line, a blob, too few).
std::vector<Eigen::Vector3f> neighbour_normals(const std::vector<Eigen::Vector3f>& points, int k);

// Throws InputError("<what>: empty point cloud") when `cloud` has no points.
GaussianModel init_from_points(const PointCloud& cloud, const InitOptions& options, const std::string& what = "points");

// `count` uniformly random points in `box` with random colours (deterministic for a seed).
PointCloud random_points(const Eigen::AlignedBox3f& box, std::size_t count, std::uint64_t seed);

}  // namespace odgs::splat
