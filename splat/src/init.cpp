#include "odgs/splat/init.h"

#include <nanoflann.hpp>

#include <Eigen/Eigenvalues>

#include <algorithm>
#include <cmath>
#include <random>

#include "odgs/capture/error.h"

namespace odgs::splat {

namespace {

struct CloudAdaptor {
  const std::vector<Eigen::Vector3f>& pts;
  std::size_t kdtree_get_point_count() const { return pts.size(); }
  float kdtree_get_pt(std::size_t i, std::size_t dim) const { return pts[i][static_cast<int>(dim)]; }
  template <class Box>
  bool kdtree_get_bbox(Box&) const { return false; }
};

using KdTree = nanoflann::KDTreeSingleIndexAdaptor<nanoflann::L2_Simple_Adaptor<float, CloudAdaptor>, CloudAdaptor, 3>;

// Calls visit(i, idx, d2, found) for every point with its k nearest points (itself included,
// so k + 1 are asked for), nearest first; one k-d tree for all the queries.
template <class Visit>
void for_each_neighbourhood(const std::vector<Eigen::Vector3f>& points, int k, Visit&& visit) {
  const std::size_t n = points.size();
  CloudAdaptor adaptor{points};
  KdTree tree(3, adaptor, nanoflann::KDTreeSingleIndexAdaptorParams(10));
  tree.buildIndex();
  const std::size_t kq = std::min<std::size_t>(static_cast<std::size_t>(k) + 1, n);
  std::vector<std::size_t> idx(kq);
  std::vector<float> d2(kq);
  for (std::size_t i = 0; i < n; ++i) {
    nanoflann::KNNResultSet<float, std::size_t> result(kq);
    result.init(idx.data(), d2.data());
    tree.findNeighbors(result, points[i].data(), nanoflann::SearchParams());
    visit(i, idx, d2, result.size());
  }
}

}  // namespace

std::vector<float> neighbour_spacing(const std::vector<Eigen::Vector3f>& points, int k) {
  std::vector<float> spacing(points.size(), -1.0f);
  if (points.size() < 2 || k < 1) return spacing;
  for_each_neighbourhood(points, k, [&](std::size_t i, const std::vector<std::size_t>& idx, const std::vector<float>& d2,
                                        std::size_t found) {
    double sum = 0.0;
    int count = 0;
    for (std::size_t j = 0; j < found; ++j) {
      if (idx[j] == i) continue;
      sum += d2[j];
      if (++count == k) break;
    }
    if (count > 0) spacing[i] = static_cast<float>(std::sqrt(sum / count));
  });
  return spacing;
}

std::vector<Eigen::Vector3f> neighbour_normals(const std::vector<Eigen::Vector3f>& points, int k) {
  std::vector<Eigen::Vector3f> normal(points.size(), Eigen::Vector3f::Zero());
  if (points.size() < 3 || k < 2) return normal;
  for_each_neighbourhood(points, k, [&](std::size_t i, const std::vector<std::size_t>& idx, const std::vector<float>&,
                                        std::size_t found) {
    if (found < 3) return;
    Eigen::Vector3d mean = Eigen::Vector3d::Zero();
    for (std::size_t j = 0; j < found; ++j) mean += points[idx[j]].cast<double>();
    mean /= static_cast<double>(found);
    Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
    for (std::size_t j = 0; j < found; ++j) {
      const Eigen::Vector3d d = points[idx[j]].cast<double>() - mean;
      cov += d * d.transpose();
    }
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(cov);
    // A plane only where the spread across it is well below the spread along it (not a line
    // or a blob): the smallest eigenvalue under a quarter of the middle one.
    if (es.info() != Eigen::Success || !(es.eigenvalues()(0) < 0.25 * es.eigenvalues()(1))) return;
    normal[i] = es.eigenvectors().col(0).cast<float>();
  });
  return normal;
}

void InitOptions::check() const {
  // The k-d tree query is O(n k log n) and every query keeps k neighbours: beyond a few
  // dozen the mean distance says nothing more about the local spacing.
  if (knn < 1 || knn > 64) throw InputError("train.init.knn must be in 1..64, got " + std::to_string(knn));
  if (!(initial_opacity > 0.0f && initial_opacity < 1.0f)) throw InputError("train.init.opacity must be in (0, 1)");
  if (!(min_scale > 0.0f)) throw InputError("train.init.min_scale must be > 0");
  if (max_scale < 0.0f) throw InputError("train.init.max_scale must be >= 0");
  if (max_sh_degree < 0 || max_sh_degree > kMaxShDegree) throw InputError("train.sh_degree (the initial model's SH degree) must be in 0..3");
}

GaussianModel init_from_points(const PointCloud& cloud, const InitOptions& options, const std::string& what) {
  options.check();
  if (cloud.xyz.empty()) throw InputError(what + ": empty point cloud (no points to initialise Gaussians from)");
  const std::size_t n = cloud.xyz.size();
  GaussianModel m;
  m.max_sh_degree = options.max_sh_degree;
  m.active_sh_degree = 0;
  m.resize(n);
  const std::vector<float> spacing = neighbour_spacing(cloud.xyz, options.knn);
  const float opacity_logit = inverse_sigmoid(options.initial_opacity);
  for (std::size_t i = 0; i < n; ++i) {
    const Eigen::Vector3f& p = cloud.xyz[i];
    // 3DGS: scale = sqrt(mean squared distance to the 3 nearest neighbours).
    float s = spacing[i] >= 0.0f ? spacing[i] : 0.01f;  // no neighbour: 1 cm
    s = std::max(s, options.min_scale);
    if (options.max_scale > 0.0f) s = std::min(s, options.max_scale);
    for (int a = 0; a < 3; ++a) {
      m.mean[i * 3 + a] = p[a];
      m.log_scale[i * 3 + a] = std::log(s);
    }
    m.quat[i * 4 + 0] = 1.0f;
    m.opacity[i] = opacity_logit;
    const Eigen::Vector3f c = cloud.has_color() ? cloud.rgb[i] : Eigen::Vector3f(0.5f, 0.5f, 0.5f);
    m.set_rgb(i, c.x(), c.y(), c.z());
  }
  return m;
}

PointCloud random_points(const Eigen::AlignedBox3f& box, std::size_t count, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<float> u01(0.0f, 1.0f);
  PointCloud pc;
  pc.xyz.reserve(count);
  pc.rgb.reserve(count);
  const Eigen::Vector3f lo = box.min(), size = box.sizes();
  for (std::size_t i = 0; i < count; ++i) {
    const float a = u01(rng), b = u01(rng), c = u01(rng);
    pc.xyz.emplace_back(lo.x() + a * size.x(), lo.y() + b * size.y(), lo.z() + c * size.z());
    const float r = u01(rng), g = u01(rng), bl = u01(rng);
    pc.rgb.emplace_back(r, g, bl);
  }
  return pc;
}

}  // namespace odgs::splat
