#pragma once
// The planned camera track of a scene: the roam path (2D polyline with arc length) and the
// centre used by the ego / rotation trajectories. Computed from scene kind + seed only, so
// make_scene can keep boxes away from it and make_trajectory can follow it.
#include <Eigen/Core>
#include <cstdint>
#include <string>
#include <vector>

namespace odgs::synth {

struct Track {
  std::vector<Eigen::Vector2d> points;  // dense polyline (~2 cm spacing)
  std::vector<double> arc;              // cumulative arc length at each point
  bool closed = false;                  // loop (room) or open path (corridor)
  Eigen::Vector2d centre = Eigen::Vector2d::Zero();  // ego circle centre / rotation point
  double ego_radius = 0.5;
  double length() const { return arc.empty() ? 0.0 : arc.back(); }
  // Point and unit tangent at arc length s (wrapped for closed tracks, clamped otherwise).
  void at(double s, Eigen::Vector2d* p, Eigen::Vector2d* tangent) const;
};

Track plan_track(const std::string& scene, std::uint64_t seed);

}  // namespace odgs::synth
