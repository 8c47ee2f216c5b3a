#pragma once
// Helpers shared by the rasterizer tests (tests/splat/raster_*_test.cpp).
#include <cmath>
#include <cstdint>
#include <random>
#include <vector>

#include "odgs/capture/camera_model.h"
#include "odgs/capture/pose.h"
#include "odgs/splat/gaussian_model.h"
#include "odgs/splat/raster_engine.h"

namespace odgs::splat::testing {

// Raw parameters in any precision (same layout as GaussianModel).
template <typename T>
struct Params {
  std::vector<T> mean, log_scale, quat, opacity, sh;
  int sh_degree = 0;
  std::size_t size() const { return opacity.size(); }
  void resize(std::size_t n) {
    mean.assign(3 * n, 0), log_scale.assign(3 * n, 0), quat.assign(4 * n, 0), opacity.assign(n, 0);
    sh.assign(kShFloats * n, 0);
  }
  GaussianSet<T> view() const {
    GaussianSet<T> g;
    g.n = size();
    g.mean = mean.data(), g.log_scale = log_scale.data(), g.quat = quat.data(), g.opacity = opacity.data();
    g.sh = sh.data(), g.sh_degree = sh_degree;
    return g;
  }
  std::vector<T>& family(int f) {
    switch (f) {
      case 0: return mean;
      case 1: return log_scale;
      case 2: return quat;
      case 3: return opacity;
      default: return sh;
    }
  }
  template <typename U>
  Params<U> cast() const {
    Params<U> o;
    o.mean.assign(mean.begin(), mean.end()), o.log_scale.assign(log_scale.begin(), log_scale.end());
    o.quat.assign(quat.begin(), quat.end()), o.opacity.assign(opacity.begin(), opacity.end());
    o.sh.assign(sh.begin(), sh.end());
    o.sh_degree = sh_degree;
    return o;
  }
  GaussianModel to_model() const {
    GaussianModel m;
    m.mean.assign(mean.begin(), mean.end()), m.log_scale.assign(log_scale.begin(), log_scale.end());
    m.quat.assign(quat.begin(), quat.end()), m.opacity.assign(opacity.begin(), opacity.end());
    m.sh.assign(sh.begin(), sh.end());
    m.active_sh_degree = sh_degree;
    return m;
  }
};
inline const char* family_name(int f) {
  static const char* names[] = {"mean", "log_scale", "quat", "opacity", "sh"};
  return names[f];
}

// Sets Gaussian i at a camera-frame direction (lon, lat) and distance r of pose T_wc.
template <typename T>
void place(Params<T>* p, std::size_t i, const Pose& T_wc, double lon, double lat, double r) {
  const Eigen::Vector3d b(std::cos(lat) * std::sin(lon), -std::sin(lat), std::cos(lat) * std::cos(lon));
  const Eigen::Vector3d w = T_wc * (r * b);
  for (int k = 0; k < 3; ++k) p->mean[3 * i + k] = T(w[k]);
}

// A few random Gaussians in front of / around the camera with random shapes and colours.
template <typename T>
Params<T> random_params(std::size_t n, std::uint64_t seed, const Pose& T_wc, bool erp, int sh_degree) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> U(-1.0, 1.0);
  Params<T> p;
  p.resize(n);
  p.sh_degree = sh_degree;
  for (std::size_t i = 0; i < n; ++i) {
    const double lon = erp ? 3.0 * U(rng) : 0.35 * U(rng);
    const double lat = erp ? 1.1 * U(rng) : 0.35 * U(rng);
    place(&p, i, T_wc, lon, lat, 1.5 + 0.8 * U(rng));
    for (int k = 0; k < 3; ++k) p.log_scale[3 * i + k] = T(std::log(0.08 + 0.05 * U(rng)));
    for (int k = 0; k < 4; ++k) p.quat[4 * i + k] = T(U(rng) + (k == 0 ? 1.5 : 0.0));
    p.opacity[i] = T(0.3 * U(rng));
    const int nk = (sh_degree + 1) * (sh_degree + 1);
    for (int k = 0; k < nk * 3; ++k) p.sh[kShFloats * i + k] = T(k < 3 ? 0.8 * U(rng) : 0.25 * U(rng));
  }
  return p;
}

inline Pose random_pose(std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> U(-1.0, 1.0);
  Eigen::Quaterniond q(1.0 + U(rng), U(rng), U(rng), U(rng));
  return Pose(q.normalized(), Eigen::Vector3d(U(rng), U(rng), U(rng)));
}

}  // namespace odgs::splat::testing

namespace odgs::splat::testing {

// Gaussians on the walls, floor and ceiling of a box room [-3,3]x[-2,2]x[-1.4,1.6]
// around the origin (world z up), sized from the sampling density; random colours.
template <typename T>
Params<T> room_params(std::size_t n, std::uint64_t seed, int sh_degree = 0, double opacity_logit = 1.0) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> U(0.0, 1.0);
  const double lo[3] = {-3, -2, -1.4}, hi[3] = {3, 2, 1.6};
  double area = 0, faces[3];
  for (int a = 0; a < 3; ++a) {
    faces[a] = (hi[(a + 1) % 3] - lo[(a + 1) % 3]) * (hi[(a + 2) % 3] - lo[(a + 2) % 3]);
    area += 2 * faces[a];
  }
  const double spacing = std::sqrt(area / double(n));
  Params<T> p;
  p.resize(n);
  p.sh_degree = sh_degree;
  for (std::size_t i = 0; i < n; ++i) {
    double pick = U(rng) * area;
    int axis = 0;
    while (axis < 2 && pick > 2 * faces[axis]) pick -= 2 * faces[axis], ++axis;
    double m[3];
    for (int k = 0; k < 3; ++k) m[k] = lo[k] + (hi[k] - lo[k]) * U(rng);
    m[axis] = U(rng) < 0.5 ? lo[axis] : hi[axis];
    for (int k = 0; k < 3; ++k) {
      p.mean[3 * i + k] = T(m[k]);
      // Flat along the face normal.
      p.log_scale[3 * i + k] = T(std::log(spacing * (k == axis ? 0.1 : 0.6 + 0.4 * U(rng))));
    }
    for (int k = 0; k < 4; ++k) p.quat[4 * i + k] = T(k == 0 ? 1.0 : 0.1 * (U(rng) - 0.5));
    p.opacity[i] = T(opacity_logit + (U(rng) - 0.5));
    const int nk = (sh_degree + 1) * (sh_degree + 1);
    for (int k = 0; k < 3 * nk; ++k) p.sh[kShFloats * i + k] = T(k < 3 ? 1.2 * (U(rng) - 0.5) : 0.2 * (U(rng) - 0.5));
  }
  return p;
}

}  // namespace odgs::splat::testing
