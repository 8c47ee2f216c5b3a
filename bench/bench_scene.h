#pragma once
// The benchmarks' scene: Gaussians initialised on the surfaces of the synthetic room
// (odgs::synth::make_scene("room")->sample_surface) and a camera inside it.
// Gaussians: isotropic, scale = 0.7 x surface spacing (sqrt(area / N)), opacity logit
// uniform in [0, 2] (alpha 0.5-0.88, as surface Gaussians of a trained model), SH degree 3
// with small view-dependent terms.
#include <cmath>
#include <map>
#include <random>

#include "odgs/capture/pose.h"
#include "odgs/splat/gaussian_model.h"
#include "odgs/synth/synth.h"

namespace odgs::bench {

using odgs::splat::GaussianModel;
using odgs::splat::kShFloats;

inline const GaussianModel& room_model(std::size_t n) {
  static std::map<std::size_t, GaussianModel> cache;
  auto it = cache.find(n);
  if (it != cache.end()) return it->second;
  synth::SynthOptions so;
  so.scene = "room";
  const auto scene = synth::make_scene(so);
  std::vector<Eigen::Vector3d> pts;
  std::vector<Eigen::Vector3f> rgb;
  scene->sample_surface(n, 1234, &pts, &rgb);
  // Room interior 8 x 6 x 3 m plus box faces: about 230 m^2 of surface.
  const double spacing = std::sqrt(230.0 / double(n));
  GaussianModel m;
  m.resize(n);
  m.active_sh_degree = 3;
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<float> U(0.0f, 1.0f);
  for (std::size_t i = 0; i < n; ++i) {
    for (int k = 0; k < 3; ++k) {
      m.mean[3 * i + k] = float(pts[i][k]);
      m.log_scale[3 * i + k] = float(std::log(0.7 * spacing));
    }
    m.quat[4 * i] = 1.0f;
    m.opacity[i] = 2.0f * U(rng);
    m.set_rgb(i, rgb[i][2], rgb[i][1], rgb[i][0]);  // sample colours are BGR
    for (int k = 3; k < kShFloats; ++k) m.sh[kShFloats * i + k] = 0.05f * (U(rng) - 0.5f);
  }
  return cache.emplace(n, std::move(m)).first->second;
}

// Camera in the middle of the room, level, looking along +x (world z up).
inline Pose room_pose() {
  Eigen::Matrix3d R;
  R.col(0) = Eigen::Vector3d(0, -1, 0);  // camera x (right)
  R.col(1) = Eigen::Vector3d(0, 0, -1);  // camera y (down)
  R.col(2) = Eigen::Vector3d(1, 0, 0);   // camera z (forward)
  return Pose(Eigen::Quaterniond(R), Eigen::Vector3d(4.0, 3.0, 1.2));
}

}  // namespace odgs::bench
