#pragma once
// Per-tile blend kernels (forward: front-to-back compositing; backward: back-to-front
// replay, 3DGS). Plain arrays only: the same interface serves the scalar template (float
// and double) and the AVX2 / AVX-512 float kernels in raster_blend_avx2.cpp /
// raster_blend_avx512.cpp (no Eigen across this boundary, see the SIMD policy).
//
// Blending constants (3DGS): alpha = min(0.99, o exp(power)); entries with power > 0 or
// alpha < 1/255 are skipped; a pixel stops before the entry that would bring its
// transmittance below 1e-4. ERP: dx = u - px is wrapped into [-W/2, W/2) per pixel.
#include <cmath>
#include <cstddef>
#include <cstdint>

#include "odgs/splat/projection.h"  // ODGS_HD

namespace odgs::splat::raster {

constexpr double kAlphaMax = 0.99;
constexpr double kAlphaMin = 1.0 / 255.0;
constexpr double kTransmittanceMin = 1e-4;
// Median depth: the depth of the entry whose blend takes the transmittance from >= this
// to below it (alpha crosses 0.5 there), 0 where it never does.
constexpr double kMedianTransmittance = 0.5;
// Footprint of a Gaussian: the ellipse of Mahalanobis radius 3 (power >= -4.5), whose
// bounding box is exactly the 3-sigma tile box, so what a pixel blends never depends on
// where tile edges fall (with only the 1/255 alpha cut, opaque Gaussians reach 3.33 sigma
// and the 3-sigma tile box cut that ring at tile edges: the render jumped there). Entries
// with power below it are skipped before the exp (and its denormals).
constexpr double kPowerMin = -4.5;

// Scratch ints per list entry the SIMD forward kernels need (one list per row block).
constexpr int kBlendScratchPerEntry = 32;

// Gradient slots per (tile, Gaussian) entry.
enum GradSlot : int { kGu = 0, kGv, kGa, kGb, kGc, kGop, kGr, kGg, kGbl, kGdepth, kNumGradSlots };

// One tile's Gaussians, front to back, structure of arrays (n entries each).
// Entries are records of kEntryStride scalars (one 64-byte line for float): field f of
// entry j is L.f[kEntryStride * j], the pointers being the field offsets in the first record.
// ex, ey: conservative half-extents (pixels) of the region where power >= kPowerMin,
// i.e. the footprint ellipse; the SIMD kernels skip row blocks
// outside it (exact: such entries are skipped by the alpha test anyway).
constexpr int kEntryStride = 16;
template <typename T>
struct TileList {
  int n = 0;
  const T *u, *v, *ca, *cb, *cc, *op, *cr, *cg, *cbl, *depth, *ex, *ey;
};

template <typename T>
struct TileForwardArgs {
  int x0, y0, tw, th;  // first pixel and size of the tile (partial at the borders)
  int stride;          // image width
  T wrap_w;            // W for ERP (dx wrapped), 0 for pinhole
  T bg[3];
  // Outputs at pixel (x, y): index y * stride + x. depth, depth_sq and median_depth may be
  // null (depth_sq = sum_i w_i r_i^2, the second depth moment, only with depth).
  T *rgb, *alpha, *depth, *depth_sq, *median_depth;
  std::int32_t *n_contrib, *last;  // blended count; 1 + list index of the last blended entry
  T* final_T;
  std::int32_t* scratch;  // >= kBlendScratchPerEntry * n ints, for the SIMD kernels' row-block lists
  std::uint64_t pairs;    // out: Gaussian-pixel evaluations performed
};

template <typename T>
struct TileBackwardArgs {
  int x0, y0, tw, th, stride;
  T wrap_w;
  T bg[3];
  const T *dL_drgb, *dL_dalpha, *dL_ddepth, *dL_ddepth_sq;  // may be null
  const std::int32_t* last;
  const T* final_T;
  T* grad[kNumGradSlots];  // out: per list entry (n each), overwritten
  std::uint64_t pairs;     // out: Gaussian-pixel evaluations performed
};

// ---------------------------------------------------------------------------------------
// One pixel's blend, forward and backward, over the entries of its tile front to back.
// Host and device: the scalar kernels below and the CUDA backend (raster_device_pipeline.h)
// run these same functions. `E` reads entry j's fields: u(j) v(j) ca(j) cb(j) cc(j) op(j)
// col(j, c) depth(j).
template <typename T>
ODGS_HD inline T wrap_dx(T dx, T w) {
  if (w > T(0)) {
    const T half = T(0.5) * w;
    if (dx >= half)
      dx -= w;
    else if (dx < -half)
      dx += w;
  }
  return dx;
}

template <typename T>
struct PixelBlend {
  T C[3] = {0, 0, 0}, D = 0, D2 = 0, M = 0;  // colour, depth moments, median depth (no background)
  T Tr = 1;                                   // final transmittance
  std::int32_t last = 0, count = 0;           // 1 + index of the last blended entry; entries blended
  std::int32_t evaluated = 0;                 // entries looked at (the pairs statistic)
};

// One entry j of a pixel's front-to-back blend, read from `e` at index `at` (the same as j
// except where a tile's entries are staged in batches, as in the CUDA tile program). Returns
// false when the pixel stops at this entry (it would take the transmittance below 1e-4): the
// pixel's blend ends there. r->Tr is the running transmittance (1 at the start).
template <typename T, class E>
ODGS_HD inline bool blend_entry_forward(const E& e, int at, int j, T fx, T fy, T wrap_w, PixelBlend<T>* r) {
  const T dx = wrap_dx(e.u(at) - fx, wrap_w), dy = e.v(at) - fy;
  const T power = T(-0.5) * (e.ca(at) * dx * dx + e.cc(at) * dy * dy) - e.cb(at) * dx * dy;
  if (power > T(0) || power < T(kPowerMin)) return true;
  const T araw = e.op(at) * std::exp(power);
  const T alpha = araw < T(kAlphaMax) ? araw : T(kAlphaMax);
  if (alpha < T(kAlphaMin)) return true;
  const T Tr = r->Tr;
  const T test = Tr * (T(1) - alpha);
  if (test < T(kTransmittanceMin)) return false;
  const T w = alpha * Tr;
  for (int c = 0; c < 3; ++c) r->C[c] += w * e.col(at, c);
  const T z = e.depth(at);
  r->D += w * z;
  r->D2 += w * z * z;
  if (Tr >= T(kMedianTransmittance) && test < T(kMedianTransmittance)) r->M = z;
  r->Tr = test;
  r->last = j + 1;
  ++r->count;
  return true;
}

template <typename T, class E>
ODGS_HD inline void blend_pixel_forward(const E& e, int n, T fx, T fy, T wrap_w, PixelBlend<T>* r) {
  int j = 0;
  for (; j < n; ++j)
    if (!blend_entry_forward(e, j, j, fx, fy, wrap_w, r)) {
      ++j;
      break;
    }
  r->evaluated = j;
}

// A pixel's back-to-front replay state (3DGS): its output gradients and what lies behind the
// entry being replayed.
template <typename T>
struct PixelReplay {
  T dLc[3], dLA, dLD, dLD2;  // dL/d(pixel colour), of its alpha, expected depth, second depth moment
  T kk;                      // T_final (dLA - bg . dLc): the background's and the alpha image's share
  T Tr;                      // transmittance in front of the entry last replayed (T_final at the start)
  T acc[3] = {0, 0, 0}, accD = 0, accD2 = 0;  // colour and depth moments blended behind it
};

template <typename T>
ODGS_HD inline PixelReplay<T> begin_pixel_replay(T T_final, const T* dLc, T dLA, T dLD, T dLD2, const T* bg) {
  PixelReplay<T> s;
  for (int c = 0; c < 3; ++c) s.dLc[c] = dLc[c];
  s.dLA = dLA, s.dLD = dLD, s.dLD2 = dLD2;
  // Background and alpha image: dC/dalpha_j = -T_final bg / (1 - alpha_j),
  // dA/dalpha_j = T_final / (1 - alpha_j).
  s.kk = T_final * (dLA - (bg[0] * dLc[0] + bg[1] * dLc[1] + bg[2] * dLc[2]));
  s.Tr = T_final;
  return s;
}

// Replay of entry j (read from `e` at `at`, see blend_entry_forward): calls sink(j, slot, value)
// for every gradient slot (GradSlot) of entry j the pixel contributes to.
template <typename T, class E, class Sink>
ODGS_HD inline void blend_entry_backward(const E& e, int at, int j, T fx, T fy, T wrap_w, PixelReplay<T>* s, Sink& sink) {
  const T dx = wrap_dx(e.u(at) - fx, wrap_w), dy = e.v(at) - fy;
  const T ca = e.ca(at), cb = e.cb(at), cc = e.cc(at);
  const T power = T(-0.5) * (ca * dx * dx + cc * dy * dy) - cb * dx * dy;
  if (power > T(0) || power < T(kPowerMin)) return;
  const T G = std::exp(power);
  const T araw = e.op(at) * G;
  const T alpha = araw < T(kAlphaMax) ? araw : T(kAlphaMax);
  if (alpha < T(kAlphaMin)) return;
  const T om = T(1) - alpha, inv_om = T(1) / om;
  const T Tj = s->Tr * inv_om;
  const T w = alpha * Tj;
  const T* dLc = s->dLc;
  const T col[3] = {e.col(at, 0), e.col(at, 1), e.col(at, 2)};
  sink(j, kGr, w * dLc[0]), sink(j, kGg, w * dLc[1]), sink(j, kGbl, w * dLc[2]);
  const T z = e.depth(at);
  sink(j, kGdepth, w * (s->dLD + T(2) * z * s->dLD2));
  T dal = (col[0] - s->acc[0]) * dLc[0] + (col[1] - s->acc[1]) * dLc[1] + (col[2] - s->acc[2]) * dLc[2] +
          (z - s->accD) * s->dLD + (z * z - s->accD2) * s->dLD2;
  dal = dal * Tj + s->kk * inv_om;
  for (int c = 0; c < 3; ++c) s->acc[c] = alpha * col[c] + om * s->acc[c];
  s->accD = alpha * z + om * s->accD;
  s->accD2 = alpha * z * z + om * s->accD2;
  s->Tr = Tj;
  if (araw < T(kAlphaMax)) {
    const T dpow = alpha * dal;
    sink(j, kGop, G * dal);
    sink(j, kGu, dpow * -(ca * dx + cb * dy));
    sink(j, kGv, dpow * -(cc * dy + cb * dx));
    sink(j, kGa, dpow * T(-0.5) * dx * dx);
    sink(j, kGb, dpow * -(dx * dy));
    sink(j, kGc, dpow * T(-0.5) * dy * dy);
  }
}

// Back-to-front replay of one pixel over its entries [0, last).
template <typename T, class E, class Sink>
ODGS_HD inline void blend_pixel_backward(const E& e, int last, T fx, T fy, T wrap_w, T T_final, const T* dLc, T dLA,
                                         T dLD, T dLD2, const T* bg, Sink& sink) {
  PixelReplay<T> s = begin_pixel_replay(T_final, dLc, dLA, dLD, dLD2, bg);
  for (int j = last - 1; j >= 0; --j) blend_entry_backward(e, j, j, fx, fy, wrap_w, &s, sink);
}

// ---------------------------------------------------------------------------------------
// Scalar reference kernels (also the double-precision path): the per-pixel functions over
// a tile's records.
template <typename T>
struct TileListEntries {
  const TileList<T>& L;
  T u(int j) const { return L.u[kEntryStride * j]; }
  T v(int j) const { return L.v[kEntryStride * j]; }
  T ca(int j) const { return L.ca[kEntryStride * j]; }
  T cb(int j) const { return L.cb[kEntryStride * j]; }
  T cc(int j) const { return L.cc[kEntryStride * j]; }
  T op(int j) const { return L.op[kEntryStride * j]; }
  T col(int j, int c) const { return (c == 0 ? L.cr : c == 1 ? L.cg : L.cbl)[kEntryStride * j]; }
  T depth(int j) const { return L.depth[kEntryStride * j]; }
};

template <typename T>
void blend_forward_scalar(const TileList<T>& L, TileForwardArgs<T>* a) {
  const TileListEntries<T> e{L};
  std::uint64_t pairs = 0;
  for (int py = 0; py < a->th; ++py) {
    for (int px = 0; px < a->tw; ++px) {
      const int x = a->x0 + px, y = a->y0 + py;
      PixelBlend<T> r;
      blend_pixel_forward(e, L.n, T(x) + T(0.5), T(y) + T(0.5), a->wrap_w, &r);
      pairs += static_cast<std::uint64_t>(r.evaluated);
      const std::size_t i = static_cast<std::size_t>(y) * a->stride + x;
      for (int c = 0; c < 3; ++c) a->rgb[3 * i + c] = r.C[c] + r.Tr * a->bg[c];
      a->alpha[i] = T(1) - r.Tr;
      if (a->depth) a->depth[i] = r.D;
      if (a->depth_sq) a->depth_sq[i] = r.D2;
      if (a->median_depth) a->median_depth[i] = r.M;
      a->n_contrib[i] = r.count;
      a->last[i] = r.last;
      a->final_T[i] = r.Tr;
    }
  }
  a->pairs = pairs;
}

template <typename T>
void blend_backward_scalar(const TileList<T>& L, TileBackwardArgs<T>* a) {
  for (int k = 0; k < kNumGradSlots; ++k)
    for (int j = 0; j < L.n; ++j) a->grad[k][j] = 0;
  T* const* g = a->grad;
  auto sink = [g](int j, int slot, T value) { g[slot][j] += value; };
  const TileListEntries<T> e{L};
  std::uint64_t pairs = 0;
  for (int py = 0; py < a->th; ++py) {
    for (int px = 0; px < a->tw; ++px) {
      const int x = a->x0 + px, y = a->y0 + py;
      const std::size_t i = static_cast<std::size_t>(y) * a->stride + x;
      const int last = a->last[i];
      if (last == 0) continue;
      T dLc[3] = {0, 0, 0};
      if (a->dL_drgb)
        for (int c = 0; c < 3; ++c) dLc[c] = a->dL_drgb[3 * i + c];
      const T dLA = a->dL_dalpha ? a->dL_dalpha[i] : T(0);
      const T dLD = a->dL_ddepth ? a->dL_ddepth[i] : T(0);
      const T dLD2 = a->dL_ddepth_sq ? a->dL_ddepth_sq[i] : T(0);
      pairs += static_cast<std::uint64_t>(last);
      blend_pixel_backward(e, last, T(x) + T(0.5), T(y) + T(0.5), a->wrap_w, a->final_T[i], dLc, dLA, dLD, dLD2, a->bg,
                           sink);
    }
  }
  a->pairs = pairs;
}

// SIMD float kernels (defined only in the ISA-specific translation units; call only
// after checking the CPU).
void blend_forward_avx2(const TileList<float>& L, TileForwardArgs<float>* a);
void blend_backward_avx2(const TileList<float>& L, TileBackwardArgs<float>* a);
void blend_forward_avx512(const TileList<float>& L, TileForwardArgs<float>* a);
void blend_backward_avx512(const TileList<float>& L, TileBackwardArgs<float>* a);

}  // namespace odgs::splat::raster
