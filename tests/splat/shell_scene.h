// A shell of Gaussians on a sphere of range 2 around an ERP camera at the origin: the scene
// of the Trainer-level depth tests (its rendered range is known, samples can be put in front
// of it or behind it).
#pragma once

#include <cmath>
#include <functional>
#include <memory>
#include <vector>

#include "odgs/capture/camera_model.h"
#include "odgs/splat/init.h"
#include "odgs/splat/trainer.h"

namespace odgs::splat::testing {

constexpr float kShellRange = 2.0f;

// Unit directions spread evenly over the sphere (Fibonacci lattice).
inline std::vector<Eigen::Vector3f> sphere_directions(int n) {
  std::vector<Eigen::Vector3f> d;
  const double golden = M_PI * (3.0 - std::sqrt(5.0));
  for (int i = 0; i < n; ++i) {
    const double y = 1.0 - 2.0 * (i + 0.5) / n, r = std::sqrt(1.0 - y * y), phi = golden * i;
    d.emplace_back(float(r * std::cos(phi)), float(y), float(r * std::sin(phi)));
  }
  return d;
}

// A Trainer (CPU rasterizer, options `to`) whose model is `n` Gaussians of the given opacity
// on the shell, coloured by `colour(direction)` (grey by default), SH degree 0.
inline std::unique_ptr<Trainer> shell_trainer(
    const TrainerOptions& to, int n, float opacity,
    const std::function<Eigen::Vector3f(const Eigen::Vector3f&)>& colour = {}) {
  PointCloud cloud;
  for (const Eigen::Vector3f& d : sphere_directions(n)) {
    cloud.xyz.push_back(kShellRange * d);
    cloud.rgb.push_back(colour ? colour(d) : Eigen::Vector3f(0.5f, 0.5f, 0.5f));
  }
  InitOptions io;
  io.initial_opacity = opacity;
  io.max_sh_degree = 0;
  auto tr = std::make_unique<Trainer>(to, make_cpu_rasterizer());
  tr->set_model(init_from_points(cloud, io));
  return tr;
}

// A 64x32 ERP view at the origin; its image is the trainer's own render of the shell unless
// `rgb` is given (then no photometric pull toward any range, or one everywhere).
inline View shell_view(Trainer& tr, const char* name, std::vector<float> rgb = {}) {
  View v;
  v.name = name;
  v.camera = std::make_shared<odgs::Equirectangular>(64, 32);
  v.rgb = rgb.empty() ? tr.render_rgb(*v.camera, v.T_wc) : std::move(rgb);
  return v;
}

}  // namespace odgs::splat::testing
