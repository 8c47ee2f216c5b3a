#include <cmath>
#include <cstdio>
#include <stdexcept>

#include "odgs/capture/conventions.h"
#include "odgs/synth/synth.h"
#include "random.h"
#include "track.h"

namespace odgs::synth {
namespace {

// Camera-to-world rotation of a camera with heading `yaw` (world z-up, 0 = +x), then
// pitched about its own x axis and rolled about its own z (forward) axis.
Eigen::Quaterniond camera_rotation(double yaw, double pitch, double roll) {
  Eigen::Matrix3d level;
  level.col(0) = Eigen::Vector3d(std::sin(yaw), -std::cos(yaw), 0.0);  // camera x (right)
  level.col(1) = Eigen::Vector3d(0.0, 0.0, -1.0);                      // camera y (down)
  level.col(2) = Eigen::Vector3d(std::cos(yaw), std::sin(yaw), 0.0);   // camera z (forward)
  const Eigen::Matrix3d R = level * Eigen::AngleAxisd(pitch, Eigen::Vector3d::UnitX()).toRotationMatrix() *
                            Eigen::AngleAxisd(roll, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  return Eigen::Quaterniond(R).normalized();
}

}  // namespace

std::vector<Pose> make_trajectory(const SynthOptions& options, const Scene& scene) {
  options.check();
  const Track track = plan_track(options.scene, options.seed);
  Rng rng(hash_combine(options.seed, 0x7ea1ULL));
  const int N = options.num_frames;
  std::vector<Pose> poses;
  poses.reserve(N);
  const double two_pi = 2 * kPi<double>;
  if (options.trajectory == "roam") {
    const double L = track.length();
    double step = 1.0 / options.fps;  // walking speed 1 m/s: 0.1 m per frame at 10 fps
    double s0;
    if (track.closed) {
      s0 = rng.uniform(0.0, L);
    } else {
      if (N > 1 && (N - 1) * step > L) step = L / (N - 1);
      s0 = rng.uniform(0.0, L - (N - 1) * step);
    }
    const double ph[5] = {rng.uniform(0, two_pi), rng.uniform(0, two_pi), rng.uniform(0, two_pi),
                          rng.uniform(0, two_pi), rng.uniform(0, two_pi)};
    for (int k = 0; k < N; ++k) {
      const double s = s0 + k * step;
      Eigen::Vector2d p, tangent;
      track.at(s, &p, &tangent);
      const double yaw = std::atan2(tangent.y(), tangent.x()) + 0.07 * std::sin(two_pi * s / 3.1 + ph[0]);
      const double pitch = 0.05 * std::sin(two_pi * s / 2.3 + ph[1]);
      const double roll = 0.035 * std::sin(two_pi * s / 1.7 + ph[2]);
      const double z = 1.0 + 0.12 * std::sin(two_pi * s / 4.3 + ph[3]);
      poses.emplace_back(camera_rotation(yaw, pitch, roll), Eigen::Vector3d(p.x(), p.y(), z));
    }
  } else {
    const double dir = rng.uniform() < 0.5 ? 1.0 : -1.0;
    const double a0 = rng.uniform(0.0, two_pi);
    const double da = dir * std::min(two_pi / N, 0.15);
    for (int k = 0; k < N; ++k) {
      const double a = a0 + k * da;
      if (options.trajectory == "ego") {
        const Eigen::Vector2d p = track.centre + track.ego_radius * Eigen::Vector2d(std::cos(a), std::sin(a));
        poses.emplace_back(camera_rotation(a, 0.0, 0.0), Eigen::Vector3d(p.x(), p.y(), 1.0));
      } else {  // rotation
        poses.emplace_back(camera_rotation(a, 0.0, 0.0), Eigen::Vector3d(track.centre.x(), track.centre.y(), 1.0));
      }
    }
  }
  for (int k = 0; k < N; ++k) {
    const double c = scene.clearance(poses[k].t);
    if (!(c >= kMinClearance)) {
      char buf[200];
      std::snprintf(buf, sizeof buf, "make_trajectory: frame %d at (%.3f, %.3f, %.3f) is %.3f m from a surface (< %.1f m)",
                    k, poses[k].t.x(), poses[k].t.y(), poses[k].t.z(), c, kMinClearance);
      throw std::logic_error(buf);
    }
  }
  return poses;
}

}  // namespace odgs::synth
