// The "spheres" scene: five checker-textured spheres on a checkerboard ground plane under
// a sky gradient, a re-creation of the scene OpenSplat's CPU timings were measured on
// (../shared/reference/peers.md §1.5; the peer generator itself is not available, so sizes,
// colours and placement are ours). Closed-form ray/sphere and ray/plane intersection.
#include <algorithm>
#include <array>
#include <cmath>
#include <limits>

#include "odgs/synth/synth.h"
#include "random.h"

namespace odgs::synth {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kGroundHalf = 12.0;   // ground plane is the square [-12, 12]^2 at z = 0
constexpr double kGroundCell = 0.5;    // checker cell, metres
constexpr double kSampleHalf = 6.0;    // sample_surface draws ground points from [-6, 6]^2

struct Sphere {
  Eigen::Vector3d centre;
  double radius;
  Eigen::Vector3f bgr_a, bgr_b;  // the two checker colours
};

class SpheresScene final : public Scene {
 public:
  explicit SpheresScene(std::uint64_t seed) {
    Rng rng(seed ^ 0x5F3E7Eull);
    // One sphere in the middle, four around it; radii and positions jittered by the seed.
    const std::array<Eigen::Vector3f, 5> hues = {Eigen::Vector3f(0.15f, 0.25f, 0.85f), Eigen::Vector3f(0.2f, 0.75f, 0.25f),
                                                 Eigen::Vector3f(0.85f, 0.35f, 0.15f), Eigen::Vector3f(0.1f, 0.75f, 0.85f),
                                                 Eigen::Vector3f(0.75f, 0.2f, 0.7f)};  // BGR
    for (int k = 0; k < 5; ++k) {
      Sphere s;
      s.radius = (k == 0 ? 0.8 : 0.45) + 0.15 * rng.uniform();
      const double az = 2.0 * kPi * (k - 1) / 4.0 + 0.3 * (rng.uniform() - 0.5);
      const double rr = k == 0 ? 0.0 : 1.7 + 0.3 * rng.uniform();
      s.centre = Eigen::Vector3d(rr * std::cos(az), rr * std::sin(az), s.radius);
      s.bgr_a = hues[k];
      s.bgr_b = Eigen::Vector3f::Constant(0.92f);
      spheres_.push_back(s);
    }
  }

  Hit intersect(const Eigen::Vector3d& o, const Eigen::Vector3d& d) const override {
    Hit h;
    int best = -2;  // -1 = ground, >= 0 = sphere
    double t_best = std::numeric_limits<double>::infinity();
    for (std::size_t k = 0; k < spheres_.size(); ++k) {
      const double t = sphere_t(spheres_[k], o, d);
      if (t > 0 && t < t_best) t_best = t, best = static_cast<int>(k);
    }
    const double tg = ground_t(o, d);
    if (tg > 0 && tg < t_best) t_best = tg, best = -1;
    if (best == -2) {
      // Sky: a gradient by elevation, horizon pale, zenith blue; below the horizon a haze.
      const float e = static_cast<float>(std::clamp(d.z(), -1.0, 1.0));
      const Eigen::Vector3f horizon(0.95f, 0.9f, 0.85f), zenith(0.85f, 0.55f, 0.3f);
      const Eigen::Vector3f c = e >= 0 ? Eigen::Vector3f(horizon + std::sqrt(e) * (zenith - horizon))
                                       : Eigen::Vector3f(horizon * (1.0f + 0.3f * e));
      for (int k = 0; k < 3; ++k) h.bgr[k] = c[k];
      return h;
    }
    const Eigen::Vector3d p = o + t_best * d;
    Eigen::Vector3f albedo;
    if (best == -1) {
      h.normal = Eigen::Vector3d::UnitZ() * (o.z() >= 0 ? 1.0 : -1.0);
      albedo = ground_albedo(p);
      h.surface = 0;
    } else {
      const Sphere& s = spheres_[best];
      h.normal = (p - s.centre) / s.radius;
      albedo = sphere_albedo(s, h.normal);
      h.surface = 1 + best;
    }
    const Eigen::Vector3d sun = Eigen::Vector3d(0.4, 0.3, 0.866).normalized();
    const float shade = static_cast<float>(0.45 + 0.55 * std::max(0.0, h.normal.dot(sun)));
    for (int k = 0; k < 3; ++k) h.bgr[k] = std::clamp(albedo[k] * shade, 0.0f, 1.0f);
    h.range = t_best;
    h.hit = true;
    return h;
  }

  Eigen::AlignedBox3d free_space() const override {
    return Eigen::AlignedBox3d(Eigen::Vector3d(-kGroundHalf, -kGroundHalf, 0.05), Eigen::Vector3d(kGroundHalf, kGroundHalf, 10.0));
  }

  double clearance(const Eigen::Vector3d& p) const override {
    double c = p.z();
    for (const Sphere& s : spheres_) c = std::min(c, (p - s.centre).norm() - s.radius);
    return c;
  }

  void sample_surface(std::size_t count, std::uint64_t seed, std::vector<Eigen::Vector3d>* points,
                      std::vector<Eigen::Vector3f>* rgb) const override {
    Rng rng(seed ^ 0xA11CEull);
    // Area-proportional over the spheres and the central ground square.
    std::vector<double> area;
    area.push_back(4.0 * kSampleHalf * kSampleHalf);
    for (const Sphere& s : spheres_) area.push_back(4.0 * kPi * s.radius * s.radius);
    double total = 0;
    for (double a : area) total += a;
    points->clear(), rgb->clear();
    while (points->size() < count) {
      double pick = rng.uniform() * total;
      std::size_t k = 0;
      while (k + 1 < area.size() && pick >= area[k]) pick -= area[k++];
      Eigen::Vector3d p, n;
      Eigen::Vector3f bgr;
      if (k == 0) {
        p = Eigen::Vector3d((2 * rng.uniform() - 1) * kSampleHalf, (2 * rng.uniform() - 1) * kSampleHalf, 0.0);
        n = Eigen::Vector3d::UnitZ();
        bgr = ground_albedo(p);
      } else {
        const Sphere& s = spheres_[k - 1];
        const double z = 2 * rng.uniform() - 1, phi = 2 * kPi * rng.uniform(), r = std::sqrt(std::max(0.0, 1 - z * z));
        n = Eigen::Vector3d(r * std::cos(phi), r * std::sin(phi), z);
        if (s.centre.z() + s.radius * n.z() < 0) continue;  // below the ground: never visible
        p = s.centre + s.radius * n;
        bgr = sphere_albedo(s, n);
      }
      points->push_back(p);
      rgb->push_back(Eigen::Vector3f(bgr[2], bgr[1], bgr[0]));
    }
  }

 private:
  static double sphere_t(const Sphere& s, const Eigen::Vector3d& o, const Eigen::Vector3d& d) {
    const Eigen::Vector3d oc = o - s.centre;
    const double b = oc.dot(d), c = oc.squaredNorm() - s.radius * s.radius;
    const double disc = b * b - c;
    if (disc < 0) return -1;
    const double q = std::sqrt(disc);
    const double t0 = -b - q;
    return t0 > 1e-9 ? t0 : (-b + q > 1e-9 ? -b + q : -1);
  }
  static double ground_t(const Eigen::Vector3d& o, const Eigen::Vector3d& d) {
    if (std::abs(d.z()) < 1e-12) return -1;
    const double t = -o.z() / d.z();
    if (t <= 1e-9) return -1;
    const Eigen::Vector3d p = o + t * d;
    return std::abs(p.x()) <= kGroundHalf && std::abs(p.y()) <= kGroundHalf ? t : -1;
  }
  static Eigen::Vector3f ground_albedo(const Eigen::Vector3d& p) {
    const long ix = static_cast<long>(std::floor(p.x() / kGroundCell)), iy = static_cast<long>(std::floor(p.y() / kGroundCell));
    return ((ix + iy) & 1) ? Eigen::Vector3f(0.82f, 0.85f, 0.88f) : Eigen::Vector3f(0.22f, 0.2f, 0.18f);
  }
  static Eigen::Vector3f sphere_albedo(const Sphere& s, const Eigen::Vector3d& n) {
    // 12 x 6 checker in (longitude, latitude) of the sphere's own frame.
    const double lon = std::atan2(n.y(), n.x()), lat = std::asin(std::clamp(n.z(), -1.0, 1.0));
    const long a = static_cast<long>(std::floor((lon + kPi) / (2 * kPi) * 12)), b = static_cast<long>(std::floor((lat + kPi / 2) / kPi * 6));
    return ((a + b) & 1) ? s.bgr_a : s.bgr_b;
  }

  std::vector<Sphere> spheres_;
};

}  // namespace

std::unique_ptr<Scene> make_spheres_scene(std::uint64_t seed) { return std::make_unique<SpheresScene>(seed); }

}  // namespace odgs::synth
