#pragma once
// Tile footprint of a projected Gaussian (16x16 tiles; ERP columns wrap around the seam),
// its screen radii and its depth sort key. Host and device: the CPU engine and the CUDA
// backend bin Gaussians with the same code.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>

#include "odgs/splat/gaussian_model.h"
#include "odgs/splat/projection.h"
#include "odgs/splat/raster_types.h"
#include "raster/raster_blend.h"

namespace odgs::splat::raster {

// Tile rectangle of one Gaussian: rows [ty0, ty0 + nty), columns tx0 + k modulo gx for
// k in [0, ntx) (no wrap for pinhole).
struct TileRect {
  std::int32_t tx0 = 0, ntx = 0, ty0 = 0, nty = 0;
  ODGS_HD std::int64_t count() const { return static_cast<std::int64_t>(ntx) * nty; }
};

// floor / ceil without libm calls (the baseline x86-64 ISA has no roundsd); |x| < 2^62.
ODGS_HD inline double floor_fast(double x) {
  const double t = static_cast<double>(static_cast<std::int64_t>(x));
  return t > x ? t - 1.0 : t;
}
ODGS_HD inline double ceil_fast(double x) {
  const double t = static_cast<double>(static_cast<std::int64_t>(x));
  return t < x ? t + 1.0 : t;
}

ODGS_HD inline bool tile_rect(double u, double v, double ext_u, double ext_v, int W, int H, bool erp, TileRect* r) {
  const int gx = (W + kTileSize - 1) / kTileSize;
  ext_u = std::min(ext_u, 4.0 * W + 64.0);
  ext_v = std::min(ext_v, 4.0 * H + 64.0);
  // Pixel centres (i + 0.5) within [u - ext, u + ext].
  const double r0 = std::max(0.0, ceil_fast(v - ext_v - 0.5));
  const double r1 = std::min(double(H - 1), floor_fast(v + ext_v - 0.5));
  if (!(r0 <= r1)) return false;
  r->ty0 = static_cast<int>(r0) / kTileSize;
  r->nty = static_cast<int>(r1) / kTileSize - r->ty0 + 1;
  double c0 = ceil_fast(u - ext_u - 0.5), c1 = floor_fast(u + ext_u - 0.5);
  if (!erp) {
    c0 = std::max(0.0, c0);
    c1 = std::min(double(W - 1), c1);
    if (!(c0 <= c1)) return false;
    r->tx0 = static_cast<int>(c0) / kTileSize;
    r->ntx = static_cast<int>(c1) / kTileSize - r->tx0 + 1;
    return true;
  }
  if (!(c0 <= c1)) return false;
  if (c1 - c0 + 1 >= W) {  // wider than the image: one full lap
    r->tx0 = 0, r->ntx = gx;
    return true;
  }
  const std::int64_t span = static_cast<std::int64_t>(c1 - c0);
  std::int64_t c0w = static_cast<std::int64_t>(c0) % W;
  if (c0w < 0) c0w += W;
  const std::int64_t c1w = c0w + span;
  const int s = static_cast<int>(c0w / kTileSize);
  if (c1w < W) {
    r->tx0 = s, r->ntx = static_cast<int>(c1w / kTileSize) - s + 1;
    return true;
  }
  const int e = static_cast<int>((c1w - W) / kTileSize);  // last tile of the wrapped part
  if (e >= s) {
    r->tx0 = 0, r->ntx = gx;
  } else {
    r->tx0 = s, r->ntx = (gx - s) + e + 1;
  }
  return true;
}

// A tile rectangle clipped to the camera's tile window (CameraParams::win_*). An ERP rectangle
// that wraps over the seam into both ends of the window stays whole (a superset: the tiles it
// keeps outside the window render as they would in the whole image).
template <typename T>
ODGS_HD inline void clip_to_window(const CameraParams<T>& cam, TileRect* r) {
  if (cam.win_tx1 <= 0 || r->count() == 0) return;
  const int gx = (cam.width + kTileSize - 1) / kTileSize;
  const int y0 = r->ty0 > cam.win_ty0 ? r->ty0 : cam.win_ty0;
  const int y1 = r->ty0 + r->nty < cam.win_ty1 ? r->ty0 + r->nty : cam.win_ty1;
  // Columns: [a, b) unwrapped, b may pass gx (ERP); its pieces [a, min(b, gx)) and [0, b - gx).
  const int a = r->tx0, b = r->tx0 + r->ntx;
  const int p0 = a > cam.win_tx0 ? a : cam.win_tx0;
  const int p1 = (b < gx ? b : gx) < cam.win_tx1 ? (b < gx ? b : gx) : cam.win_tx1;
  const int q0 = cam.win_tx0;
  const int q1 = b - gx < cam.win_tx1 ? b - gx : cam.win_tx1;
  const bool first = p1 > p0, second = b > gx && q1 > q0;
  if (!(y1 > y0) || !(first || second)) {
    *r = TileRect{};
    return;
  }
  r->ty0 = y0, r->nty = y1 - y0;
  if (first && second) return;  // both ends of the seam: whole columns
  r->tx0 = first ? p0 : q0;
  r->ntx = first ? p1 - p0 : q1 - q0;
}

// kExtentSigma sigma of the largest axis of a 2D covariance with diagonal (a, d), determinant det.
ODGS_HD inline float footprint_radius_px(double a, double d, double det) {
  const double mid = 0.5 * (a + d);
  const double lmax = mid + std::sqrt(std::max(0.1, mid * mid - det));
  return static_cast<float>(raster::kExtentSigma * std::sqrt(lmax));
}

// The same for an ERP footprint with u's sec(lat) stretch divided out: Sigma_uu cos^2,
// Sigma_uv cos, Sigma_vv (cos clamped as in the projection's Jacobian).
template <typename T>
ODGS_HD inline float sphere_radius_px(const T* cov2d, double lat) {
  const double c = std::max(std::cos(lat), double(kMinCosLat));
  const double a = double(cov2d[0]) * c * c, b = double(cov2d[1]) * c, d = double(cov2d[2]);
  return footprint_radius_px(a, d, a * d - b * b);
}

ODGS_HD inline std::uint32_t depth_key(float d) {
#if defined(__CUDA_ARCH__)
  return __float_as_uint(d);  // d > 0: the bit pattern is monotonic
#else
  std::uint32_t k;
  std::memcpy(&k, &d, 4);
  return k;  // d > 0: the bit pattern is monotonic
#endif
}

// What preprocess_gaussian found; each backend counts and stores it its own way.
struct GaussianFootprint {
  ProjectStatus status = ProjectStatus::kOk;
  bool pole_clamped = false;
  bool capped = false;  // the tile count hit the cap (RenderOptions::max_tile_fraction)
  TileRect rect;        // count() == 0: not drawn
  float radius_px = 0, radius_sphere_px = 0, latitude = 0;
};

// The per-Gaussian step of every forward: projection, opacity, SH colour, footprint, tile
// rectangle (shrunk about the mean to `tile_cap` tiles). Writes the blend record `q`
// (u v A B C opacity r g b depth ex ey) and the SH clamp mask when the Gaussian can be drawn.
// ex, ey: half-extents (pixels) of the region where power >= kPowerMin.
template <typename T>
ODGS_HD inline GaussianFootprint preprocess_gaussian(const CameraParams<T>& cam, const GaussianSet<T>& g, std::size_t i,
                                                     int sh_degree, T near, std::int64_t tile_cap, T* q,
                                                     std::uint8_t* clamp_mask) {
  GaussianFootprint f;
  Projected<T> p;
  f.status = project_gaussian(cam, g.mean + 3 * i, g.log_scale + 3 * i, g.quat + 4 * i, near, &p);
  const T* sh = g.sh + static_cast<std::size_t>(kShFloats) * i;
  if (f.status == ProjectStatus::kOk &&
      (!std::isfinite(g.opacity[i]) || !all_finite(sh, 3 * (sh_degree + 1) * (sh_degree + 1))))
    f.status = ProjectStatus::kNonFinite;
  if (f.status != ProjectStatus::kOk) return f;
  f.pole_clamped = p.pole_clamped;
  const T o = T(1) / (T(1) + std::exp(-g.opacity[i]));
  if (!(o >= T(kAlphaMin))) return f;  // can never reach alpha >= 1/255: exact skip
  q[0] = p.u, q[1] = p.v, q[2] = p.conic[0], q[3] = p.conic[1], q[4] = p.conic[2], q[5] = o;
  q[9] = p.r;
  // Where power >= kPowerMin: |d| <= sqrt(-2 kPowerMin Sigma_axis) (plus rounding margin).
  const T sd_u = std::sqrt(p.cov2d[0]), sd_v = std::sqrt(p.cov2d[2]);  // per-axis sigma (pixels)
  const T k_pmin = T(3.0 * 1.001);  // sqrt(-2 kPowerMin) with a rounding margin
  q[10] = k_pmin * sd_u + T(0.01);
  q[11] = k_pmin * sd_v + T(0.01);
  T dir[3];
  for (int k = 0; k < 3; ++k) dir[k] = (g.mean[3 * i + k] - cam.centre[k]) / p.r;
  sh_to_color<T>(sh_degree, sh, dir, q + 6, clamp_mask);
  // Tiles: the bounding box of the footprint ellipse (kPowerMin), plus rounding.
  double ext_u = kExtentSigma * double(sd_u) + 0.01, ext_v = kExtentSigma * double(sd_v) + 0.01;
  TileRect r;
  if (!tile_rect(double(p.u), double(p.v), ext_u, ext_v, cam.width, cam.height, cam.erp, &r)) return f;
  if (r.count() > tile_cap) {
    f.capped = true;
    for (int it = 0; it < 64 && r.count() > tile_cap; ++it) {
      const double shrink = std::min(0.95, std::sqrt(double(tile_cap) / double(r.count())));
      ext_u *= shrink, ext_v *= shrink;
      if (!tile_rect(double(p.u), double(p.v), ext_u, ext_v, cam.width, cam.height, cam.erp, &r)) break;
    }
    if (r.count() > tile_cap || r.count() == 0) return f;
  }
  clip_to_window(cam, &r);
  if (r.count() == 0) return f;
  f.rect = r;
  f.radius_px = footprint_radius_px(double(p.cov2d[0]), double(p.cov2d[2]), double(p.det));
  f.radius_sphere_px = cam.erp ? sphere_radius_px(p.cov2d, double(p.lat)) : f.radius_px;
  f.latitude = static_cast<float>(p.lat);
  return f;
}

}  // namespace odgs::splat::raster
