#include "track.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "odgs/capture/conventions.h"
#include "random.h"

namespace odgs::synth {
namespace {

void finish_arc(Track* t) {
  t->arc.assign(t->points.size(), 0.0);
  for (std::size_t i = 1; i < t->points.size(); ++i)
    t->arc[i] = t->arc[i - 1] + (t->points[i] - t->points[i - 1]).norm();
}

}  // namespace

void Track::at(double s, Eigen::Vector2d* p, Eigen::Vector2d* tangent) const {
  const double L = length();
  if (closed) {
    s = std::fmod(s, L);
    if (s < 0) s += L;
  } else {
    s = std::clamp(s, 0.0, L);
  }
  auto it = std::upper_bound(arc.begin(), arc.end(), s);
  std::size_t i = it == arc.begin() ? 0 : static_cast<std::size_t>(it - arc.begin()) - 1;
  if (i + 1 >= points.size()) i = points.size() - 2;
  const double seg = arc[i + 1] - arc[i];
  const double u = seg > 0 ? (s - arc[i]) / seg : 0.0;
  *p = points[i] + u * (points[i + 1] - points[i]);
  // Tangent from a wider central difference: smooth across polyline vertices.
  const std::size_t a = i >= 3 ? i - 3 : (closed ? i + points.size() - 1 - 3 : 0);
  const std::size_t b = i + 4 < points.size() ? i + 4 : (closed ? i + 4 - (points.size() - 1) : points.size() - 1);
  Eigen::Vector2d d = points[b] - points[a];
  if (d.norm() < 1e-9) d = points[i + 1] - points[i];
  *tangent = d.normalized();
}

Track plan_track(const std::string& scene, std::uint64_t seed) {
  Rng rng(hash_combine(seed, 0x7a11ULL));
  Track t;
  if (scene == "room") {
    // Modulated ellipse around the room centre; >= 1.06 m from every wall.
    t.closed = true;
    t.centre = Eigen::Vector2d(4.0, 3.0);
    const double a = 2.6, b = 1.6;
    const double p1 = rng.uniform(0, 2 * kPi<double>), p2 = rng.uniform(0, 2 * kPi<double>);
    const bool ccw = rng.uniform() < 0.5;
    const int n = 800;
    for (int k = 0; k <= n; ++k) {
      const double th = (ccw ? 1.0 : -1.0) * 2 * kPi<double> * k / n;
      const double r = 1.0 + 0.08 * std::sin(2 * th + p1) + 0.05 * std::sin(3 * th + p2);
      t.points.emplace_back(t.centre.x() + a * r * std::cos(th), t.centre.y() + b * r * std::sin(th));
    }
    t.points.back() = t.points.front();
  } else if (scene == "corridor") {
    // Centre line of the L: along y = 1.5, a quarter circle of radius 1.5 around the inner
    // corner (11, 3), then along x = 12.5; plus a gentle lateral sway of <= 0.25 m.
    t.closed = false;
    t.centre = Eigen::Vector2d(5.0, 1.5);
    std::vector<Eigen::Vector2d> base;
    for (double x = 1.5; x < 11.0; x += 0.02) base.emplace_back(x, 1.5);
    for (int k = 0; k <= 118; ++k) {
      const double ang = -0.5 * kPi<double> + 0.5 * kPi<double> * k / 118.0;
      base.emplace_back(11.0 + 1.5 * std::cos(ang), 3.0 + 1.5 * std::sin(ang));
    }
    for (double y = 3.02; y <= 8.5 + 1e-9; y += 0.02) base.emplace_back(12.5, y);
    const double amp = rng.uniform(0.1, 0.25), wl = rng.uniform(4.0, 7.0), ph = rng.uniform(0, 2 * kPi<double>);
    double base_length = 0;
    for (std::size_t i = 1; i < base.size(); ++i) base_length += (base[i] - base[i - 1]).norm();
    double s = 0;
    for (std::size_t i = 0; i < base.size(); ++i) {
      if (i > 0) s += (base[i] - base[i - 1]).norm();
      const Eigen::Vector2d d = base[std::min(i + 1, base.size() - 1)] - base[i > 0 ? i - 1 : 0];
      const Eigen::Vector2d normal(-d.y(), d.x());
      // Sway fades in/out at the ends so the path starts and ends on the centre line.
      const double fade = std::min({1.0, s, base_length - s});  // over the first / last metre
      t.points.push_back(base[i] + std::max(fade, 0.0) * amp * std::sin(2 * kPi<double> * s / wl + ph) * normal.normalized());
    }
  } else {
    throw std::invalid_argument("plan_track: unknown scene '" + scene + "'");
  }
  finish_arc(&t);
  return t;
}

}  // namespace odgs::synth
