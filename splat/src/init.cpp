#include "odgs/splat/init.h"

#include <nanoflann.hpp>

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

}  // namespace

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
  CloudAdaptor adaptor{cloud.xyz};
  KdTree tree(3, adaptor, nanoflann::KDTreeSingleIndexAdaptorParams(10));
  tree.buildIndex();
  const std::size_t k = std::min<std::size_t>(options.knn + 1, n);  // +1: the query point itself
  std::vector<std::size_t> idx(k);
  std::vector<float> d2(k);
  const float opacity_logit = inverse_sigmoid(options.initial_opacity);
  for (std::size_t i = 0; i < n; ++i) {
    const Eigen::Vector3f& p = cloud.xyz[i];
    nanoflann::KNNResultSet<float, std::size_t> result(k);
    result.init(idx.data(), d2.data());
    tree.findNeighbors(result, p.data(), nanoflann::SearchParams());
    double sum = 0.0;
    int count = 0;
    for (std::size_t j = 0; j < result.size(); ++j) {
      if (idx[j] == i) continue;
      sum += d2[j];
      if (++count == options.knn) break;
    }
    // 3DGS: scale = sqrt(mean squared distance to the 3 nearest neighbours).
    float s = count > 0 ? static_cast<float>(std::sqrt(sum / count)) : 0.01f;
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
