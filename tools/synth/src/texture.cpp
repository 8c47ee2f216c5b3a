#include "texture.h"

#include <algorithm>
#include <cmath>

#include "odgs/capture/conventions.h"
#include "random.h"

namespace odgs::synth {
namespace {

Eigen::Vector3f hsv_to_bgr(double h, double s, double v) {
  h = h - std::floor(h);
  const double c = v * s;
  const double hp = h * 6.0;
  const double x = c * (1.0 - std::fabs(std::fmod(hp, 2.0) - 1.0));
  double r = 0, g = 0, b = 0;
  switch (static_cast<int>(hp) % 6) {
    case 0: r = c; g = x; break;
    case 1: r = x; g = c; break;
    case 2: g = c; b = x; break;
    case 3: g = x; b = c; break;
    case 4: r = x; b = c; break;
    default: r = c; b = x; break;
  }
  const double m = v - c;
  return Eigen::Vector3f(float(b + m), float(g + m), float(r + m));
}

double smooth(double x) { return x * x * (3.0 - 2.0 * x); }

// Value noise on the integer lattice, [0, 1).
double value_noise(std::uint64_t key, double x, double y) {
  const double fx = std::floor(x), fy = std::floor(y);
  const auto ix = static_cast<std::int64_t>(fx), iy = static_cast<std::int64_t>(fy);
  const double tx = smooth(x - fx), ty = smooth(y - fy);
  const double a = hash_unit(key, ix, iy), b = hash_unit(key, ix + 1, iy);
  const double c = hash_unit(key, ix, iy + 1), d = hash_unit(key, ix + 1, iy + 1);
  return (a + (b - a) * tx) * (1 - ty) + (c + (d - c) * tx) * ty;
}

double fbm(std::uint64_t key, double x, double y) {
  return 0.5 * value_noise(key, x, y) + 0.3 * value_noise(key + 1, 2.7 * x + 5.1, 2.7 * y - 3.3) +
         0.2 * value_noise(key + 2, 7.3 * x - 1.7, 7.3 * y + 9.2);
}

double frac(double x) { return x - std::floor(x); }

double segment_distance(double px, double py, double ax, double ay, double bx, double by) {
  const double dx = bx - ax, dy = by - ay;
  const double l2 = dx * dx + dy * dy;
  double u = l2 > 0 ? ((px - ax) * dx + (py - ay) * dy) / l2 : 0.0;
  u = std::clamp(u, 0.0, 1.0);
  const double ex = px - (ax + u * dx), ey = py - (ay + u * dy);
  return std::sqrt(ex * ex + ey * ey);
}

// Base pattern colour and a per-cell hash (for jitter).
Eigen::Vector3f pattern_colour(const Material& m, double s, double t) {
  const double cw = m.cell_w, ch = m.cell_h;
  switch (m.pattern) {
    case Pattern::kChecker: {
      const auto ix = static_cast<std::int64_t>(std::floor(s / cw));
      const auto iy = static_cast<std::int64_t>(std::floor(t / ch));
      const double h = hash_unit(m.key, ix, iy, 11);
      Eigen::Vector3f c = ((ix + iy) & 1) ? m.alt : m.base;
      return c * float(1.0 + m.jitter * (2 * h - 1));
    }
    case Pattern::kBrick: {
      const auto row = static_cast<std::int64_t>(std::floor(t / ch));
      // Row offsets are random (not the regular half brick) to break periodicity.
      const double off = hash_unit(m.key, row, 0, 12) * cw;
      const double ss = s + off;
      const auto col = static_cast<std::int64_t>(std::floor(ss / cw));
      const double fu = ss - col * cw, fv = t - row * ch;
      if (fu < m.line_w || fv < m.line_w) return m.line;
      const double h = hash_unit(m.key, col, row, 13);
      Eigen::Vector3f c = m.base + (m.alt - m.base) * float(h);
      return c * float(1.0 + m.jitter * (2 * hash_unit(m.key, col, row, 14) - 1));
    }
    case Pattern::kTiles: {
      const auto ix = static_cast<std::int64_t>(std::floor(s / cw));
      const auto iy = static_cast<std::int64_t>(std::floor(t / cw));
      const double fu = s - ix * cw, fv = t - iy * cw;
      if (fu < m.line_w || fv < m.line_w) return m.line;
      const double h = hash_unit(m.key, ix, iy, 15);
      Eigen::Vector3f c = h < 0.45 ? m.base : (h < 0.8 ? m.alt : Eigen::Vector3f(0.5f * (m.base + m.alt)));
      // A few tiles carry a diagonal split: extra corners.
      if (hash_unit(m.key, ix, iy, 16) < 0.25 && fu > fv) c = c * 0.7f;
      return c * float(1.0 + m.jitter * (2 * hash_unit(m.key, ix, iy, 17) - 1));
    }
    case Pattern::kPlanks: {
      const auto row = static_cast<std::int64_t>(std::floor(t / ch));
      const double len = 4.0 * cw;
      const double ss = s + hash_unit(m.key, row, 0, 18) * len;
      const auto col = static_cast<std::int64_t>(std::floor(ss / len));
      const double fu = ss - col * len, fv = t - row * ch;
      if (fu < m.line_w || fv < 0.5 * m.line_w) return m.line;
      const double h = hash_unit(m.key, col, row, 19);
      const double grain = value_noise(m.key + 7, ss * 2.0, t * 25.0);
      Eigen::Vector3f c = m.base + (m.alt - m.base) * float(0.6 * h);
      return c * float(0.85 + 0.3 * grain);
    }
  }
  return m.base;
}

}  // namespace

Material make_material(std::uint64_t seed, int surface_id, Pattern pattern) {
  Material m;
  m.key = hash_combine(seed * 0x9e37ULL + 17, static_cast<std::uint64_t>(surface_id) + 1000);
  Rng rng(m.key);
  m.pattern = pattern;
  // Golden-ratio hue spacing keeps neighbouring surface ids visually distinct.
  const double hue = frac(0.137 * double(seed % 1000) + 0.618034 * surface_id);
  const double sat = rng.uniform(0.35, 0.75), val = rng.uniform(0.45, 0.8);
  m.base = hsv_to_bgr(hue, sat, val);
  const double dh = rng.uniform(0.06, 0.45) * (rng.uniform() < 0.5 ? -1 : 1);
  const double val2 = std::clamp(val + (rng.uniform() < 0.5 ? -1 : 1) * rng.uniform(0.15, 0.3), 0.15, 0.95);
  m.alt = hsv_to_bgr(hue + dh, std::clamp(sat + rng.uniform(-0.2, 0.2), 0.1, 0.9), val2);
  const bool light_lines = rng.uniform() < 0.5;
  m.line = light_lines ? Eigen::Vector3f::Constant(float(rng.uniform(0.8, 0.95)))
                       : Eigen::Vector3f::Constant(float(rng.uniform(0.08, 0.2)));
  switch (pattern) {
    case Pattern::kChecker: m.cell_w = rng.uniform(0.35, 0.7); m.cell_h = m.cell_w * rng.uniform(0.7, 1.3); break;
    case Pattern::kBrick: m.cell_w = rng.uniform(0.35, 0.6); m.cell_h = rng.uniform(0.15, 0.28); break;
    case Pattern::kTiles: m.cell_w = rng.uniform(0.35, 0.6); m.cell_h = m.cell_w; break;
    case Pattern::kPlanks: m.cell_w = rng.uniform(0.3, 0.5); m.cell_h = rng.uniform(0.15, 0.25); break;
  }
  m.line_w = rng.uniform(0.02, 0.035);
  m.jitter = rng.uniform(0.08, 0.2);
  m.noise_amp = rng.uniform(0.1, 0.2);
  m.noise_scale = rng.uniform(0.4, 0.9);
  m.blob_cell = rng.uniform(0.7, 1.1);
  m.blob_prob = rng.uniform(0.45, 0.7);
  m.mark_cell = rng.uniform(0.5, 0.8);
  m.mark_prob = rng.uniform(0.4, 0.65);
  return m;
}

Eigen::Vector3f shade_texture(const Material& m, double s, double t) {
  Eigen::Vector3f c = pattern_colour(m, s, t);
  c *= float(1.0 + m.noise_amp * (2.0 * fbm(m.key + 3, s / m.noise_scale, t / m.noise_scale) - 1.0));

  // Blobs: at most one disk (or ring) per cell, kept inside its cell.
  {
    const double bc = m.blob_cell;
    const auto ix = static_cast<std::int64_t>(std::floor(s / bc));
    const auto iy = static_cast<std::int64_t>(std::floor(t / bc));
    if (hash_unit(m.key, ix, iy, 21) < m.blob_prob) {
      const double r = bc * (0.1 + 0.2 * hash_unit(m.key, ix, iy, 22));
      const double cx = ix * bc + r + hash_unit(m.key, ix, iy, 23) * (bc - 2 * r);
      const double cy = iy * bc + r + hash_unit(m.key, ix, iy, 24) * (bc - 2 * r);
      const double d = std::hypot(s - cx, t - cy);
      const bool ring = hash_unit(m.key, ix, iy, 25) < 0.3;
      if (d < r && (!ring || d > 0.55 * r)) {
        const double kind = hash_unit(m.key, ix, iy, 26);
        if (kind < 0.3) c = Eigen::Vector3f::Constant(0.06f);
        else if (kind < 0.5) c = Eigen::Vector3f::Constant(0.94f);
        else c = Eigen::Vector3f(1.0f, 1.0f, 1.0f) - m.base;  // complementary
      }
    }
  }
  // Marks: a segment, a cross or a rectangle outline per cell (high contrast).
  {
    const double mc = m.mark_cell;
    const double so = s + 0.37 * mc, to = t + 0.61 * mc;
    const auto ix = static_cast<std::int64_t>(std::floor(so / mc));
    const auto iy = static_cast<std::int64_t>(std::floor(to / mc));
    if (hash_unit(m.key, ix, iy, 31) < m.mark_prob) {
      const double px = so - ix * mc, py = to - iy * mc;  // in [0, mc)
      const double w = mc * (0.03 + 0.03 * hash_unit(m.key, ix, iy, 32));
      const double half = mc * (0.18 + 0.2 * hash_unit(m.key, ix, iy, 33));
      const double ang = kPi<double> * hash_unit(m.key, ix, iy, 34);
      const double ca = std::cos(ang) * half, sa = std::sin(ang) * half;
      const double cx = 0.5 * mc, cy = 0.5 * mc;
      const double shape = hash_unit(m.key, ix, iy, 35);
      bool on = false;
      if (shape < 0.35) {
        on = segment_distance(px, py, cx - ca, cy - sa, cx + ca, cy + sa) < w;
      } else if (shape < 0.65) {
        on = segment_distance(px, py, cx - ca, cy - sa, cx + ca, cy + sa) < w ||
             segment_distance(px, py, cx + sa, cy - ca, cx - sa, cy + ca) < w;
      } else {
        const double a = half, b = half * (0.5 + 0.5 * hash_unit(m.key, ix, iy, 36));
        const double e = std::max(std::fabs(px - cx) - a, std::fabs(py - cy) - b);
        on = std::fabs(e) < w;
      }
      if (on) c = hash_unit(m.key, ix, iy, 37) < 0.5 ? Eigen::Vector3f::Constant(0.03f) : Eigen::Vector3f::Constant(0.97f);
    }
  }
  return c.cwiseMax(0.0f).cwiseMin(1.0f);
}

}  // namespace odgs::synth
