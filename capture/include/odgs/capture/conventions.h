#pragma once
// The project's geometric conventions, in one place (docs/conventions.md explains them).
//
//  * Camera frame: x right, y down, z forward (OpenCV).
//  * World frame: z up, metres.
//  * Poses are camera-to-world, T_wc: p_world = R_wc * p_cam + t_wc.
//  * Quaternions are Hamilton, stored x y z w in files unless a reader is told otherwise.
//  * Pixel coordinates are continuous; pixel (i, j) covers [i, i+1) x [j, j+1) and its
//    centre is (i + 0.5, j + 0.5). This holds for ERP and pinhole (u = fx x/z + cx).
//  * ERP (equirectangular), for a camera-frame bearing b = (x, y, z):
//        lon = atan2(x, z)          in (-pi, pi]   (0 = forward, +pi/2 = right)
//        lat = -asin(y / |b|)       in [-pi/2, pi/2] (+ = up)
//        u = W (0.5 + lon / 2pi),   v = H (0.5 - lat / pi),   W = 2H.
//    Image centre = forward (+z); u = 3W/4 = right (+x); row 0 = up (-y); the left and
//    right borders = backward (-z) and are the same meridian (the seam).
// These functions are header-only and templated so the rasterizer (float) and the
// tests (double) share them.
#include <cmath>

namespace odgs {

template <typename T>
constexpr T kPi = T(3.14159265358979323846264338327950288);

// Longitude/latitude of a (not necessarily unit) camera-frame direction.
template <typename T>
inline void bearing_to_lonlat(T x, T y, T z, T* lon, T* lat) {
  using std::atan2;
  using std::sqrt;
  *lon = atan2(x, z);
  // atan2 form of -asin(y/|b|): exact near the poles where asin loses precision.
  *lat = atan2(-y, sqrt(x * x + z * z));
}

// Unit bearing of a longitude/latitude.
template <typename T>
inline void lonlat_to_bearing(T lon, T lat, T* x, T* y, T* z) {
  using std::cos;
  using std::sin;
  const T c = cos(lat);
  *x = c * sin(lon);
  *y = -sin(lat);
  *z = c * cos(lon);
}

template <typename T>
inline void lonlat_to_erp_pixel(T lon, T lat, int width, int height, T* u, T* v) {
  *u = T(width) * (T(0.5) + lon / (T(2) * kPi<T>));
  *v = T(height) * (T(0.5) - lat / kPi<T>);
}

template <typename T>
inline void erp_pixel_to_lonlat(T u, T v, int width, int height, T* lon, T* lat) {
  *lon = (u / T(width) - T(0.5)) * (T(2) * kPi<T>);
  *lat = (T(0.5) - v / T(height)) * kPi<T>;
}

// Wraps a horizontal pixel offset into [-W/2, W/2): the ERP image is periodic in u.
template <typename T>
inline T wrap_erp_dx(T dx, int width) {
  const T w = T(width);
  const T half = T(0.5) * w;
  dx = std::fmod(dx + half, w);
  if (dx < T(0)) dx += w;
  if (dx >= w) dx -= w;  // a tiny negative fmod result + w can round up to w
  return dx - half;
}

// Wraps u into [0, W).
template <typename T>
inline T wrap_erp_u(T u, int width) {
  const T w = T(width);
  u = std::fmod(u, w);
  if (u < T(0)) u += w;
  if (u >= w) u -= w;  // fmod of a tiny negative can round up to w
  return u;
}

}  // namespace odgs
