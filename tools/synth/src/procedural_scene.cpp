#include "procedural_scene.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

#include "odgs/capture/conventions.h"
#include "random.h"
#include "track.h"

namespace odgs::synth {
namespace {

constexpr double kEps = 1e-9;
constexpr double kInf = std::numeric_limits<double>::infinity();

// Room / corridor dimensions (documented in synth.h).
const Eigen::Vector3d kRoomSize(8.0, 6.0, 3.0);
const Eigen::Vector3d kCorridorBounds(14.0, 10.0, 3.0);
// The solid block that turns the corridor's bounding box into an L.
const Eigen::Vector3d kCorridorBlockMin(-1.0, 3.0, -1.0), kCorridorBlockMax(11.0, 11.0, 4.0);

Box make_axis_box(const Eigen::Vector3d& lo, const Eigen::Vector3d& hi, bool enclosure) {
  Box b;
  b.centre = 0.5 * (lo + hi);
  b.half = 0.5 * (hi - lo);
  b.enclosure = enclosure;
  return b;
}

// Light direction for the view-independent (Lambert-like) shading.
const Eigen::Vector3d kLight = Eigen::Vector3d(0.3, 0.5, 0.8).normalized();

}  // namespace

void Box::set_yaw(double y) {
  yaw = y;
  cos_yaw = std::cos(y);
  sin_yaw = std::sin(y);
}

Eigen::Vector3d Box::to_local(const Eigen::Vector3d& p) const {
  const Eigen::Vector3d d = p - centre;
  return {cos_yaw * d.x() + sin_yaw * d.y(), -sin_yaw * d.x() + cos_yaw * d.y(), d.z()};
}

Eigen::Vector3d Box::dir_to_local(const Eigen::Vector3d& d) const {
  return {cos_yaw * d.x() + sin_yaw * d.y(), -sin_yaw * d.x() + cos_yaw * d.y(), d.z()};
}

Eigen::Vector3d Box::dir_to_world(const Eigen::Vector3d& d) const {
  return {cos_yaw * d.x() - sin_yaw * d.y(), sin_yaw * d.x() + cos_yaw * d.y(), d.z()};
}

ProceduralScene::ProceduralScene(const std::string& kind, std::uint64_t seed) {
  Rng rng(hash_combine(seed, 0x5ce7eULL));
  // Distinct patterns on the four side walls (a seeded permutation), floor planks or
  // tiles, ceiling tiles or checker.
  std::array<Pattern, 4> walls = {Pattern::kChecker, Pattern::kBrick, Pattern::kTiles, Pattern::kPlanks};
  for (int i = 3; i > 0; --i) std::swap(walls[i], walls[rng.below(i + 1)]);
  const Pattern floor = rng.uniform() < 0.5 ? Pattern::kPlanks : Pattern::kTiles;
  const Pattern ceiling = rng.uniform() < 0.5 ? Pattern::kTiles : Pattern::kChecker;
  auto add_material = [&](Pattern p) {
    materials_.push_back(make_material(seed, static_cast<int>(materials_.size()), p));
    return static_cast<int>(materials_.size()) - 1;
  };

  Box enclosure;
  if (kind == "room") {
    enclosure = make_axis_box(Eigen::Vector3d::Zero(), kRoomSize, true);
  } else if (kind == "corridor") {
    enclosure = make_axis_box(Eigen::Vector3d::Zero(), kCorridorBounds, true);
  } else {
    throw std::invalid_argument("make_scene: unknown scene '" + kind + "'");
  }
  for (int f = 0; f < 4; ++f) enclosure.surface[f] = add_material(walls[f]);
  enclosure.surface[4] = add_material(floor);
  enclosure.surface[5] = add_material(ceiling);
  free_space_ = Eigen::AlignedBox3d(enclosure.centre - enclosure.half, enclosure.centre + enclosure.half);
  boxes_.push_back(enclosure);

  if (kind == "corridor") {
    Box block = make_axis_box(kCorridorBlockMin, kCorridorBlockMax, false);
    // Visible faces: -y (inner wall of the long leg, opposite the enclosure's -y wall) and
    // +x (inner wall of the short leg, opposite the enclosure's +x wall). Each gets a
    // pattern other than the wall it faces.
    const Pattern long_inner = walls[(2 + 1 + rng.below(3)) % 4];   // != walls[2]
    const Pattern short_inner = walls[(1 + 1 + rng.below(3)) % 4];  // != walls[1]
    for (int f = 0; f < 6; ++f) block.surface[f] = add_material(f == 2 ? long_inner : (f == 1 ? short_inner : walls[0]));
    boxes_.push_back(block);
  }
  place_boxes(kind, seed);
}

bool ProceduralScene::inside_free_region_2d(const Eigen::Vector2d& p) const {
  const Box& e = boxes_[0];
  const double margin = 0.02;
  if (std::fabs(p.x() - e.centre.x()) > e.half.x() - margin || std::fabs(p.y() - e.centre.y()) > e.half.y() - margin)
    return false;
  for (std::size_t i = 1; i < boxes_.size(); ++i) {
    const Box& b = boxes_[i];
    const Eigen::Vector3d q = b.to_local(Eigen::Vector3d(p.x(), p.y(), b.centre.z()));
    if (std::fabs(q.x()) < b.half.x() + margin && std::fabs(q.y()) < b.half.y() + margin) return false;
  }
  return true;
}

void ProceduralScene::place_boxes(const std::string& kind, std::uint64_t seed) {
  Rng rng(hash_combine(seed, 0xb0c5ULL));
  const Track track = plan_track(kind, seed);
  // Places the camera may visit (any trajectory): keep box footprints clear of them.
  std::vector<Eigen::Vector2d> reserved;
  for (std::size_t i = 0; i < track.points.size(); i += 4) reserved.push_back(track.points[i]);
  reserved.push_back(track.points.back());
  for (int k = 0; k < 90; ++k) {
    const double a = 2 * kPi<double> * k / 90;
    reserved.push_back(track.centre + track.ego_radius * Eigen::Vector2d(std::cos(a), std::sin(a)));
  }
  reserved.push_back(track.centre);
  const double keep_out = kMinClearance + 0.2;
  const int structural = static_cast<int>(boxes_.size());  // enclosure (+ corridor block)

  const bool room = kind == "room";
  const int wanted = room ? 7 + rng.below(4) : 10 + rng.below(4);
  const Eigen::AlignedBox3d bounds = free_space_;
  int placed = 0;
  for (int attempt = 0; attempt < 4000 && placed < wanted; ++attempt) {
    Box b;
    const double w = rng.uniform(0.3, 1.2);
    const double d = room ? rng.uniform(0.3, 1.0) : rng.uniform(0.25, 0.6);
    const double h = rng.uniform(0.3, room ? 2.4 : 2.5);
    b.half = Eigen::Vector3d(0.5 * w, 0.5 * d, 0.5 * h);
    b.set_yaw(rng.uniform() < 0.45 ? rng.uniform(-0.7, 0.7) : 0.0);
    b.centre = Eigen::Vector3d(rng.uniform(bounds.min().x(), bounds.max().x()),
                               rng.uniform(bounds.min().y(), bounds.max().y()), 0.5 * h);
    // Footprint corners inside the free region (walls and earlier boxes excluded).
    bool ok = true;
    for (int c = 0; c < 4 && ok; ++c) {
      const Eigen::Vector3d corner_local((c & 1 ? 1 : -1) * b.half.x(), (c & 2 ? 1 : -1) * b.half.y(), 0);
      const Eigen::Vector3d cw = b.centre + b.dir_to_world(corner_local);
      ok = inside_free_region_2d(cw.head<2>());
    }
    if (!ok) continue;
    for (std::size_t i = structural; i < boxes_.size() && ok; ++i) {
      const double r1 = b.half.head<2>().norm(), r2 = boxes_[i].half.head<2>().norm();
      ok = (b.centre.head<2>() - boxes_[i].centre.head<2>()).norm() > r1 + r2 + 0.05;
    }
    if (!ok) continue;
    for (const auto& p : reserved) {
      const Eigen::Vector3d q = b.to_local(Eigen::Vector3d(p.x(), p.y(), b.centre.z()));
      const double dx = std::max(std::fabs(q.x()) - b.half.x(), 0.0), dy = std::max(std::fabs(q.y()) - b.half.y(), 0.0);
      if (std::hypot(dx, dy) < keep_out) {
        ok = false;
        break;
      }
    }
    if (!ok) continue;
    for (int f = 0; f < 6; ++f) {
      materials_.push_back(make_material(seed, static_cast<int>(materials_.size()), static_cast<Pattern>(rng.below(4))));
      b.surface[f] = static_cast<int>(materials_.size()) - 1;
    }
    boxes_.push_back(b);
    ++placed;
    // Sometimes a smaller box stacked on top (inside the footprint, so still clear).
    if (rng.uniform() < 0.35 && h < 1.6) {
      Box top;
      const double s = rng.uniform(0.5, 0.8);
      top.half = Eigen::Vector3d(b.half.x() * s, b.half.y() * s, 0.5 * rng.uniform(0.2, 0.6));
      top.set_yaw(b.yaw + rng.uniform(-0.3, 0.3));
      top.centre = Eigen::Vector3d(b.centre.x(), b.centre.y(), h + top.half.z());
      for (int f = 0; f < 6; ++f) {
        materials_.push_back(make_material(seed, static_cast<int>(materials_.size()), static_cast<Pattern>(rng.below(4))));
        top.surface[f] = static_cast<int>(materials_.size()) - 1;
      }
      boxes_.push_back(top);
    }
  }
}

ProceduralScene::RayHit ProceduralScene::nearest(const Eigen::Vector3d& o, const Eigen::Vector3d& d) const {
  RayHit best;
  best.t = kInf;
  for (std::size_t bi = 0; bi < boxes_.size(); ++bi) {
    const Box& b = boxes_[bi];
    const Eigen::Vector3d ol = b.to_local(o), dl = b.dir_to_local(d);
    double tnear = -kInf, tfar = kInf;
    int near_axis = -1, far_axis = -1;
    bool miss = false;
    for (int a = 0; a < 3; ++a) {
      if (std::fabs(dl[a]) < 1e-15) {
        if (std::fabs(ol[a]) > b.half[a]) miss = true;
        continue;
      }
      const double inv = 1.0 / dl[a];
      double t1 = (-b.half[a] - ol[a]) * inv, t2 = (b.half[a] - ol[a]) * inv;
      if (t1 > t2) std::swap(t1, t2);
      if (t1 > tnear) {
        tnear = t1;
        near_axis = a;
      }
      if (t2 < tfar) {
        tfar = t2;
        far_axis = a;
      }
    }
    if (miss || tnear > tfar) continue;
    if (b.enclosure) {
      if (far_axis >= 0 && tfar > kEps && tfar < best.t) {
        best.t = tfar;
        best.box = static_cast<int>(bi);
        best.face = far_axis * 2 + (dl[far_axis] > 0 ? 1 : 0);
      }
    } else if (near_axis >= 0 && tnear > kEps && tnear < best.t) {
      best.t = tnear;
      best.box = static_cast<int>(bi);
      best.face = near_axis * 2 + (dl[near_axis] > 0 ? 0 : 1);
    }
  }
  return best;
}

Eigen::Vector3f ProceduralScene::surface_colour(int box, int face, const Eigen::Vector3d& p_world) const {
  const Box& b = boxes_[box];
  const Eigen::Vector3d q = b.to_local(p_world) + b.half;  // 0 .. 2 half
  const int axis = face / 2;
  double s, t;
  if (axis == 0) {
    s = q.y(); t = q.z();
  } else if (axis == 1) {
    s = q.x(); t = q.z();
  } else {
    s = q.x(); t = q.y();
  }
  Eigen::Vector3f c = shade_texture(materials_[b.surface[face]], s, t);
  Eigen::Vector3d n_local = Eigen::Vector3d::Zero();
  n_local[axis] = (face % 2) ? 1.0 : -1.0;
  if (b.enclosure) n_local = -n_local;  // visible side faces inwards
  const Eigen::Vector3d n = b.dir_to_world(n_local);
  double light = 0.72 + 0.28 * (0.5 + 0.5 * n.dot(kLight));
  // Contact darkening of vertical faces near the floor (view independent).
  if (std::fabs(n.z()) < 0.5) light *= 1.0 - 0.25 * std::exp(-std::max(p_world.z(), 0.0) / 0.2);
  return (c * float(light)).cwiseMin(1.0f);
}

Hit ProceduralScene::intersect(const Eigen::Vector3d& origin, const Eigen::Vector3d& unit_dir) const {
  Hit hit;
  const RayHit r = nearest(origin, unit_dir);
  if (r.box < 0) return hit;
  hit.hit = true;
  hit.range = r.t;
  const Box& b = boxes_[r.box];
  Eigen::Vector3d n_local = Eigen::Vector3d::Zero();
  n_local[r.face / 2] = (r.face % 2) ? 1.0 : -1.0;
  if (b.enclosure) n_local = -n_local;
  hit.normal = b.dir_to_world(n_local);
  hit.surface = b.surface[r.face];
  const Eigen::Vector3f c = surface_colour(r.box, r.face, origin + r.t * unit_dir);
  for (int k = 0; k < 3; ++k) hit.bgr[k] = c[k];
  return hit;
}

double ProceduralScene::trace_range(const Eigen::Vector3d& origin, const Eigen::Vector3d& unit_dir) const {
  const RayHit r = nearest(origin, unit_dir);
  return r.box < 0 ? 0.0 : r.t;
}

double ProceduralScene::clearance(const Eigen::Vector3d& p) const {
  double best = kInf;
  for (const Box& b : boxes_) {
    const Eigen::Vector3d q = b.to_local(p);
    const Eigen::Vector3d dv = q.cwiseAbs() - b.half;
    if (b.enclosure) {
      best = std::min(best, -dv.maxCoeff());  // inside: distance to the nearest wall
    } else {
      const double outside = dv.cwiseMax(0.0).norm();
      const double inside = std::min(dv.maxCoeff(), 0.0);
      best = std::min(best, outside + inside);
    }
  }
  return best;
}

void ProceduralScene::sample_surface(std::size_t count, std::uint64_t seed, std::vector<Eigen::Vector3d>* points,
                                     std::vector<Eigen::Vector3f>* rgb) const {
  struct FaceRef {
    int box, face;
  };
  std::vector<FaceRef> faces;
  std::vector<double> cumulative;
  double total = 0;
  for (std::size_t bi = 0; bi < boxes_.size(); ++bi) {
    const Eigen::Vector3d full = 2.0 * boxes_[bi].half;
    for (int f = 0; f < 6; ++f) {
      const int a = f / 2;
      total += full[(a + 1) % 3] * full[(a + 2) % 3];
      faces.push_back({static_cast<int>(bi), f});
      cumulative.push_back(total);
    }
  }
  Rng rng(hash_combine(seed, 0x5a3bULL));
  if (points) points->clear();
  if (rgb) rgb->clear();
  std::size_t got = 0;
  const std::size_t max_tries = 100 * count + 1000;
  for (std::size_t tries = 0; got < count && tries < max_tries; ++tries) {
    const double x = rng.uniform() * total;
    const std::size_t k = std::min<std::size_t>(
        static_cast<std::size_t>(std::upper_bound(cumulative.begin(), cumulative.end(), x) - cumulative.begin()),
        faces.size() - 1);
    const Box& b = boxes_[faces[k].box];
    const int face = faces[k].face, axis = face / 2;
    Eigen::Vector3d q;
    for (int a = 0; a < 3; ++a) q[a] = rng.uniform(-b.half[a], b.half[a]);
    q[axis] = (face % 2) ? b.half[axis] : -b.half[axis];
    Eigen::Vector3d n_local = Eigen::Vector3d::Zero();
    n_local[axis] = (face % 2) ? 1.0 : -1.0;
    if (b.enclosure) n_local = -n_local;
    const Eigen::Vector3d p = b.centre + b.dir_to_world(q);
    // Keep only exposed points: just off the surface must be free space.
    if (clearance(p + 0.01 * b.dir_to_world(n_local)) < 0.005) continue;
    if (points) points->push_back(p);
    if (rgb) {
      const Eigen::Vector3f c = surface_colour(faces[k].box, face, p);
      rgb->emplace_back(c[2], c[1], c[0]);
    }
    ++got;
  }
  if (got < count) throw std::runtime_error("sample_surface: could not find enough exposed surface points");
}

}  // namespace odgs::synth
