#pragma once
// Tile footprint of a projected Gaussian (16x16 tiles; ERP columns wrap around the seam),
// its screen radii and its depth sort key. Host and device: the CPU engine and the CUDA
// backend bin Gaussians with the same code.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>

#include "odgs/splat/projection.h"
#include "odgs/splat/raster_types.h"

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

}  // namespace odgs::splat::raster
