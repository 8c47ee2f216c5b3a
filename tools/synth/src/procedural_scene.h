#pragma once
// The procedural scene: one enclosure (the room's or corridor's bounding box, seen from
// inside) plus solid boxes (optionally yawed about world z) seen from outside. An L
// corridor is the enclosure minus one big solid block. Brute force over the few dozen
// primitives is fast enough at these sizes (no BVH).
#include <array>
#include <vector>

#include "odgs/synth/synth.h"
#include "texture.h"

namespace odgs::synth {

struct Box {
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();
  Eigen::Vector3d half = Eigen::Vector3d::Ones();  // half extents in the box frame
  double yaw = 0.0;                                // rotation about world z
  double cos_yaw = 1.0, sin_yaw = 0.0;
  bool enclosure = false;                          // seen from inside
  std::array<int, 6> surface{};                    // material index per face: -x +x -y +y -z +z
  void set_yaw(double y);
  Eigen::Vector3d to_local(const Eigen::Vector3d& p_world) const;    // point
  Eigen::Vector3d dir_to_local(const Eigen::Vector3d& d_world) const;
  Eigen::Vector3d dir_to_world(const Eigen::Vector3d& d_local) const;
};

class ProceduralScene final : public Scene {
 public:
  ProceduralScene(const std::string& kind, std::uint64_t seed);
  Hit intersect(const Eigen::Vector3d& origin, const Eigen::Vector3d& unit_dir) const override;
  double trace_range(const Eigen::Vector3d& origin, const Eigen::Vector3d& unit_dir) const override;
  double clearance(const Eigen::Vector3d& p) const override;
  Eigen::AlignedBox3d free_space() const override { return free_space_; }
  void sample_surface(std::size_t count, std::uint64_t seed, std::vector<Eigen::Vector3d>* points,
                      std::vector<Eigen::Vector3f>* rgb) const override;

  const std::vector<Box>& boxes() const { return boxes_; }

 private:
  struct RayHit {
    double t = 0;
    int box = -1;
    int face = -1;  // 0..5: -x +x -y +y -z +z in the box frame
  };
  RayHit nearest(const Eigen::Vector3d& o, const Eigen::Vector3d& d) const;
  // Shaded colour (BGR) of a point on face `face` of box `box`.
  Eigen::Vector3f surface_colour(int box, int face, const Eigen::Vector3d& p_world) const;
  void place_boxes(const std::string& kind, std::uint64_t seed);
  bool inside_free_region_2d(const Eigen::Vector2d& p) const;

  std::vector<Box> boxes_;  // boxes_[0] is the enclosure
  std::vector<Material> materials_;
  Eigen::AlignedBox3d free_space_;
};

}  // namespace odgs::synth
