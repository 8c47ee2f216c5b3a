// Vectorised blend kernels, written once with GCC vector extensions and compiled per
// ISA: raster_blend_avx2.cpp (8 lanes) and raster_blend_avx512.cpp (16 lanes) include
// this file with ODGS_VBYTES / ODGS_KERNEL_SUFFIX set. Plain arrays in and out only.
//
// Forward: lanes = pixels of one tile row, the tile's Gaussians in the inner loop
// (state in registers, per-row early exit). Backward: the tile's Gaussians back to front
// in the outer loop, row blocks inside (per-pixel state in a small L1 array), so every
// Gaussian's 10 gradient sums are accumulated in registers and reduced once per tile
// in a fixed lane order: deterministic, no atomics. exp is a Cephes-style polynomial
// (max rel. error ~2e-7), so these kernels differ from the scalar one at that level.
#include <immintrin.h>

#include <cmath>
#include <cstdint>
#include <cstring>

#include "raster/raster_blend.h"

#ifndef ODGS_VBYTES
#error "define ODGS_VBYTES before including raster_blend_simd.inl"
#endif

namespace odgs::splat::raster {
namespace {

typedef float vf __attribute__((vector_size(ODGS_VBYTES)));
typedef std::int32_t vi __attribute__((vector_size(ODGS_VBYTES)));
constexpr int VL = ODGS_VBYTES / 4;

// Broadcasts and lane indices (vector-scalar arithmetic broadcasts the scalar).
inline vf splat(float x) { return vf{} + x; }
inline vi splati(std::int32_t x) { return vi{} + x; }
#if ODGS_VBYTES == 64
inline vi iotai() { return vi{0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15}; }
#else
inline vi iotai() { return vi{0, 1, 2, 3, 4, 5, 6, 7}; }
#endif
inline vf iota() { return __builtin_convertvector(iotai(), vf); }

#if ODGS_VBYTES == 64
inline bool any(vi m) { return _mm512_test_epi32_mask((__m512i)m, (__m512i)m) != 0; }
inline vf fmadd(vf a, vf b, vf c) { return (vf)_mm512_fmadd_ps((__m512)a, (__m512)b, (__m512)c); }
#else
inline bool any(vi m) { return !_mm256_testz_si256((__m256i)m, (__m256i)m); }
inline vf fmadd(vf a, vf b, vf c) { return (vf)_mm256_fmadd_ps((__m256)a, (__m256)b, (__m256)c); }
#endif

inline float hsum(vf v) {
  float s = 0.0f;
  for (int k = 0; k < VL; ++k) s += v[k];
  return s;
}

// e^x for x <= 0. Inputs below -20 return e^-20: far under the 1/255 alpha threshold
// (opacity <= 1), so results are unchanged, and it keeps every intermediate normal
// (denormal products cost ~100 cycles each on this CPU).
inline vf vexp(vf x) {
  const vf lo = splat(-20.0f);
  x = x < lo ? lo : x;
  const vf t = fmadd(x, splat(1.44269504088896341f), splat(12582912.0f));  // round to nearest
  const vf n = t - splat(12582912.0f);
  vf r = fmadd(n, splat(-0.693359375f), x);
  r = fmadd(n, splat(2.12194440e-4f), r);
  vf p = fmadd(splat(1.9875691500e-4f), r, splat(1.3981999507e-3f));
  p = fmadd(p, r, splat(8.3334519073e-3f));
  p = fmadd(p, r, splat(4.1665795894e-2f));
  p = fmadd(p, r, splat(1.6666665459e-1f));
  p = fmadd(p, r, splat(5.0000001201e-1f));
  p = fmadd(p, r * r, r) + splat(1.0f);
  const vi ni = __builtin_convertvector(n, vi);
  const vi bits = (ni + splati(127)) << 23;
  vf scale;
  std::memcpy(&scale, &bits, sizeof(scale));
  return p * scale;
}

// The pixel-x vector of a row block and the Gaussian exponent: one definition shared
// by forward and backward so both see bit-identical alphas.
inline vf pixel_x(int x) { return iota() + splat(float(x) + 0.5f); }
inline vf wrap(vf dx, float w) {
  const vf W = splat(w), half = splat(0.5f * w), nhalf = splat(-0.5f * w);
  dx = dx >= half ? dx - W : dx;
  return dx < nhalf ? dx + W : dx;
}
inline vf eval_power(vf dx, float dy, float A, float B, float C) {
  const vf q = fmadd(splat(A) * dx, dx, splat(C * dy * dy));
  return fmadd(splat(-0.5f), q, splat(-B * dy) * dx);
}

inline float wrap1(float d, float w) { return d >= 0.5f * w ? d - w : (d < -0.5f * w ? d + w : d); }
// Tile-local row range [*r0, *r1] of pixel centres within v +- e (clamped to the tile).
inline void row_range(float v, float e, int y0, int th, int* r0, int* r1) {
  float lo = std::ceil(v - e - 0.5f) - float(y0), hi = std::floor(v + e - 0.5f) - float(y0);
  lo = lo < 0.0f ? 0.0f : lo;
  hi = hi > float(th - 1) ? float(th - 1) : hi;
  *r0 = lo > float(th) ? th : int(lo);
  *r1 = hi < -1.0f ? -1 : int(hi);
}

constexpr int kMaxBlocks = (16 * 16 + VL - 1) / VL;

// kMedian: also track the median depth, kMoment the second depth moment (template
// parameters so renders without them keep their register allocation).
template <bool kMedian, bool kMoment>
void forward_impl(const TileList<float>& L, TileForwardArgs<float>* a) {
  const int n = L.n;
  const bool wrapping = a->wrap_w > 0.0f;
  const float W = a->wrap_w;
  const vf zero = splat(0.0f), one = splat(1.0f), amax = splat(float(kAlphaMax)), amin = splat(float(kAlphaMin));
  const vf pmin = splat(float(kPowerMin));
  (void)pmin;  // the AVX-512 path compares with its own register copy
  // (No "all lanes below kPowerMin" early-out here: that branch is unpredictable and costs
  // more than the exp it saves.)
  const vf tmin = splat(float(kTransmittanceMin));
  const vi lanes = iotai();
  std::uint64_t pairs = 0;
  // Bucket the entries (in list order) by the row blocks their alpha >= 1/255 region
  // meets: block b = row * bpr + column block, its list at scratch + b * n.
  const int bpr = (a->tw + VL - 1) / VL;
  int count[kMaxBlocks] = {};
  for (int j = 0; j < n; ++j) {
    int r0, r1;
    row_range(L.v[kEntryStride * j], L.ey[kEntryStride * j], a->y0, a->th, &r0, &r1);
    if (r0 > r1) continue;
    for (int cb = 0; cb < bpr; ++cb) {
      const int bx = cb * VL, nvalid = a->tw - bx < VL ? a->tw - bx : VL;
      float dxc = L.u[kEntryStride * j] - (float(a->x0 + bx) + 0.5f * float(nvalid));
      if (wrapping) dxc = wrap1(dxc, W);
      if (std::fabs(dxc) > L.ex[kEntryStride * j] + 0.5f * float(nvalid)) continue;
      for (int r = r0; r <= r1; ++r) {
        const int b = r * bpr + cb;
        a->scratch[static_cast<std::size_t>(b) * n + count[b]++] = j;
      }
    }
  }
  for (int py = 0; py < a->th; ++py) {
    const int y = a->y0 + py;
    const float fy = float(y) + 0.5f;
    for (int bx = 0; bx < a->tw; bx += VL) {
      const int nvalid = a->tw - bx < VL ? a->tw - bx : VL;
      const vf fx = pixel_x(a->x0 + bx);
      vi active = lanes < splati(nvalid);
      vf Tr = one, Cr = zero, Cg = zero, Cb = zero, D = zero, D2 = zero, M = zero;
      vi last = splati(0), cnt = splati(0);
      const int b = py * bpr + bx / VL;
      const std::int32_t* idx = a->scratch + static_cast<std::size_t>(b) * n;
      const int m = count[b];
      int t = 0;
#if ODGS_VBYTES == 64
      // AVX-512: the same arithmetic with k-register masks (no mask <-> vector moves).
      {
        __m512 Tr5 = (__m512)Tr, Cr5 = (__m512)Cr, Cg5 = (__m512)Cg, Cb5 = (__m512)Cb, D5 = (__m512)D, M5 = (__m512)M;
        __m512 D25 = (__m512)D2;
        const __m512 tmed5 = _mm512_set1_ps(float(kMedianTransmittance));
        __m512i last5 = (__m512i)last, cnt5 = (__m512i)cnt;
        const __m512i one_i = _mm512_set1_epi32(1);
        const __m512 amax5 = (__m512)amax, amin5 = (__m512)amin, tmin5 = (__m512)tmin, one5 = (__m512)one;
        const __m512 pmin5 = _mm512_set1_ps(float(kPowerMin));
        const __m512 W5 = _mm512_set1_ps(W), half5 = _mm512_set1_ps(0.5f * W), nhalf5 = _mm512_set1_ps(-0.5f * W);
        __mmask16 act = static_cast<__mmask16>((1u << nvalid) - 1u);
        for (; t < m; ++t) {
          const int j = idx[t];
          __m512 dx5 = _mm512_sub_ps(_mm512_set1_ps(L.u[kEntryStride * j]), (__m512)fx);
          if (wrapping) {
            dx5 = _mm512_mask_sub_ps(dx5, _mm512_cmp_ps_mask(dx5, half5, _CMP_GE_OQ), dx5, W5);
            dx5 = _mm512_mask_add_ps(dx5, _mm512_cmp_ps_mask(dx5, nhalf5, _CMP_LT_OQ), dx5, W5);
          }
          const float dy = L.v[kEntryStride * j] - fy;
          const __m512 power = (__m512)eval_power((vf)dx5, dy, L.ca[kEntryStride * j], L.cb[kEntryStride * j], L.cc[kEntryStride * j]);
          const __m512 araw = _mm512_mul_ps(_mm512_set1_ps(L.op[kEntryStride * j]), (__m512)vexp((vf)power));
          const __m512 al = _mm512_mask_mov_ps(amax5, _mm512_cmp_ps_mask(araw, amax5, _CMP_LT_OQ), araw);
          __mmask16 ok = act & _mm512_cmp_ps_mask(power, _mm512_setzero_ps(), _CMP_LE_OQ) &
                         _mm512_cmp_ps_mask(power, pmin5, _CMP_GE_OQ) & _mm512_cmp_ps_mask(al, amin5, _CMP_GE_OQ);
          const __m512 test = _mm512_mul_ps(Tr5, _mm512_sub_ps(one5, al));
          const __mmask16 stop = ok & _mm512_cmp_ps_mask(test, tmin5, _CMP_LT_OQ);
          act &= static_cast<__mmask16>(~stop);
          ok &= static_cast<__mmask16>(~stop);
          const __m512 w = _mm512_maskz_mul_ps(ok, al, Tr5);
          Cr5 = _mm512_fmadd_ps(w, _mm512_set1_ps(L.cr[kEntryStride * j]), Cr5);
          Cg5 = _mm512_fmadd_ps(w, _mm512_set1_ps(L.cg[kEntryStride * j]), Cg5);
          Cb5 = _mm512_fmadd_ps(w, _mm512_set1_ps(L.cbl[kEntryStride * j]), Cb5);
          D5 = _mm512_fmadd_ps(w, _mm512_set1_ps(L.depth[kEntryStride * j]), D5);
          if constexpr (kMoment) {
            const float z = L.depth[kEntryStride * j];
            D25 = _mm512_fmadd_ps(w, _mm512_set1_ps(z * z), D25);
          }
          if constexpr (kMedian) {
            const __mmask16 cross = ok & _mm512_cmp_ps_mask(Tr5, tmed5, _CMP_GE_OQ) & _mm512_cmp_ps_mask(test, tmed5, _CMP_LT_OQ);
            M5 = _mm512_mask_mov_ps(M5, cross, _mm512_set1_ps(L.depth[kEntryStride * j]));
          }
          Tr5 = _mm512_mask_mov_ps(Tr5, ok, test);
          last5 = _mm512_mask_mov_epi32(last5, ok, _mm512_set1_epi32(j + 1));
          cnt5 = _mm512_mask_add_epi32(cnt5, ok, cnt5, one_i);
          if (!act) {
            ++t;
            break;
          }
        }
        Tr = (vf)Tr5, Cr = (vf)Cr5, Cg = (vf)Cg5, Cb = (vf)Cb5, D = (vf)D5, M = (vf)M5, last = (vi)last5, cnt = (vi)cnt5;
        D2 = (vf)D25;
        (void)active;
      }
#else
      for (; t < m; ++t) {
        const int j = idx[t];
        vf dx = splat(L.u[kEntryStride * j]) - fx;
        if (wrapping) dx = wrap(dx, W);
        const float dy = L.v[kEntryStride * j] - fy;
        const vf power = eval_power(dx, dy, L.ca[kEntryStride * j], L.cb[kEntryStride * j], L.cc[kEntryStride * j]);
        const vf araw = splat(L.op[kEntryStride * j]) * vexp(power);
        const vf al = araw < amax ? araw : amax;
        vi ok = active & (power <= zero) & (power >= pmin) & (al >= amin);
        const vf test = Tr * (one - al);
        const vi stop = ok & (test < tmin);
        active &= ~stop;
        ok &= ~stop;
        const vf w = ok ? al * Tr : zero;
        Cr = fmadd(w, splat(L.cr[kEntryStride * j]), Cr);
        Cg = fmadd(w, splat(L.cg[kEntryStride * j]), Cg);
        Cb = fmadd(w, splat(L.cbl[kEntryStride * j]), Cb);
        D = fmadd(w, splat(L.depth[kEntryStride * j]), D);
        if constexpr (kMoment) {
          const float z = L.depth[kEntryStride * j];
          D2 = fmadd(w, splat(z * z), D2);
        }
        if constexpr (kMedian) {
          const vf tmed = splat(float(kMedianTransmittance));
          const vi cross = ok & (Tr >= tmed) & (test < tmed);
          M = cross ? splat(L.depth[kEntryStride * j]) : M;
        }
        Tr = ok ? test : Tr;
        last = ok ? splati(j + 1) : last;
        cnt -= ok;
        if (!any(active)) {
          ++t;
          break;
        }
      }
#endif
      (void)M;
      (void)D2;
      pairs += static_cast<std::uint64_t>(t) * nvalid;
      const std::size_t i0 = static_cast<std::size_t>(y) * a->stride + a->x0 + bx;
      for (int k = 0; k < nvalid; ++k) {
        const std::size_t i = i0 + k;
        a->rgb[3 * i] = Cr[k] + Tr[k] * a->bg[0];
        a->rgb[3 * i + 1] = Cg[k] + Tr[k] * a->bg[1];
        a->rgb[3 * i + 2] = Cb[k] + Tr[k] * a->bg[2];
        a->alpha[i] = 1.0f - Tr[k];
        if (a->depth) a->depth[i] = D[k];
        if constexpr (kMoment) a->depth_sq[i] = D2[k];
        if constexpr (kMedian) a->median_depth[i] = M[k];
        a->n_contrib[i] = cnt[k];
        a->last[i] = last[k];
        a->final_T[i] = Tr[k];
      }
    }
  }
  a->pairs = pairs;
}

struct alignas(64) PixelBlock {
  vf Tr, aR, aG, aB, aD, aD2, dR, dG, dB, dD, dD2, kk, fx;
  vi last;
  float fy, xc, hw;  // row centre, block centre x, half width
};

// kMoment: a loss on the second depth moment (dL_ddepth_sq) too.
template <bool kMoment>
void backward_impl(const TileList<float>& L, TileBackwardArgs<float>* a) {
  const int n = L.n;
  for (int k = 0; k < kNumGradSlots; ++k) std::memset(a->grad[k], 0, sizeof(float) * n);
  const bool wrapping = a->wrap_w > 0.0f;
  const float W = a->wrap_w;
  const vf zero = splat(0.0f), one = splat(1.0f), amax = splat(float(kAlphaMax)), amin = splat(float(kAlphaMin));
  const vf pmin = splat(float(kPowerMin));
  PixelBlock blk[kMaxBlocks];
  int bmax[kMaxBlocks];
  int nb = 0, jmax = 0;
  const int bpr = (a->tw + VL - 1) / VL;  // row blocks per row
  for (int py = 0; py < a->th; ++py) {
    const int y = a->y0 + py;
    for (int bx = 0; bx < a->tw; bx += VL) {
      const int nvalid = a->tw - bx < VL ? a->tw - bx : VL;
      PixelBlock& b = blk[nb];
      b.fx = pixel_x(a->x0 + bx);
      b.fy = float(y) + 0.5f;
      b.xc = float(a->x0 + bx) + 0.5f * float(nvalid), b.hw = 0.5f * float(nvalid);
      int mx = 0;
      const std::size_t i0 = static_cast<std::size_t>(y) * a->stride + a->x0 + bx;
      for (int k = 0; k < VL; ++k) {
        const bool valid = k < nvalid;
        const std::size_t i = i0 + k;
        const int last = valid ? a->last[i] : 0;
        const float tf = valid ? a->final_T[i] : 0.0f;
        const float dr = valid && a->dL_drgb ? a->dL_drgb[3 * i] : 0.0f;
        const float dg = valid && a->dL_drgb ? a->dL_drgb[3 * i + 1] : 0.0f;
        const float db = valid && a->dL_drgb ? a->dL_drgb[3 * i + 2] : 0.0f;
        const float dA = valid && a->dL_dalpha ? a->dL_dalpha[i] : 0.0f;
        const float dD = valid && a->dL_ddepth ? a->dL_ddepth[i] : 0.0f;
        const float dD2 = kMoment && valid ? a->dL_ddepth_sq[i] : 0.0f;
        b.last[k] = last;
        b.Tr[k] = tf;
        b.dR[k] = dr, b.dG[k] = dg, b.dB[k] = db, b.dD[k] = dD, b.dD2[k] = dD2;
        b.kk[k] = tf * (dA - (a->bg[0] * dr + a->bg[1] * dg + a->bg[2] * db));
        b.aR[k] = b.aG[k] = b.aB[k] = b.aD[k] = b.aD2[k] = 0.0f;
        mx = last > mx ? last : mx;
      }
      bmax[nb] = mx;
      jmax = mx > jmax ? mx : jmax;
      ++nb;
    }
  }
  std::uint64_t pairs = 0;
  for (int j = jmax - 1; j >= 0; --j) {
    const float u = L.u[kEntryStride * j], v = L.v[kEntryStride * j], A = L.ca[kEntryStride * j], B = L.cb[kEntryStride * j], C = L.cc[kEntryStride * j];
    const vf op = splat(L.op[kEntryStride * j]), cr = splat(L.cr[kEntryStride * j]), cg = splat(L.cg[kEntryStride * j]), cb = splat(L.cbl[kEntryStride * j]);
    const vf dep = splat(L.depth[kEntryStride * j]);
    const vf dep2 = dep * dep, two_dep = dep + dep;
    const vi jv = splati(j);
    vf gu = zero, gv = zero, gA = zero, gB = zero, gC = zero, gop = zero, gR = zero, gG = zero, gBl = zero,
       gD = zero;
    // Rows (and row blocks) where this entry can reach alpha >= 1/255.
    const float ex = L.ex[kEntryStride * j];
    int py0, py1;
    row_range(v, L.ey[kEntryStride * j], a->y0, a->th, &py0, &py1);
    for (int ib = py0 * bpr; ib < (py1 + 1) * bpr; ++ib) {
      if (bmax[ib] <= j) continue;
      PixelBlock& b = blk[ib];
      float dxc = u - b.xc;
      if (wrapping) dxc = wrap1(dxc, W);
      if (std::fabs(dxc) > ex + b.hw) continue;
      vf dx = splat(u) - b.fx;
      if (wrapping) dx = wrap(dx, W);
      const float dy = v - b.fy;
      const vf power = eval_power(dx, dy, A, B, C);
      pairs += VL;
      const vf G = vexp(power);
      const vf araw = op * G;
      const vf al = araw < amax ? araw : amax;
      const vi ok = (jv < b.last) & (power <= zero) & (power >= pmin) & (al >= amin);
      // (no "if (!any(ok)) continue": unpredictable, costs more than it saves)
      const vf om = one - al, inv = one / om;
      const vf Tj = b.Tr * inv;
      const vf w = ok ? al * Tj : zero;
      gR = fmadd(w, b.dR, gR);
      gG = fmadd(w, b.dG, gG);
      gBl = fmadd(w, b.dB, gBl);
      vf dal = (cr - b.aR) * b.dR + (cg - b.aG) * b.dG + (cb - b.aB) * b.dB + (dep - b.aD) * b.dD;
      if constexpr (kMoment) {
        gD = fmadd(w, fmadd(two_dep, b.dD2, b.dD), gD);
        dal = fmadd(dep2 - b.aD2, b.dD2, dal);
        b.aD2 = ok ? al * dep2 + om * b.aD2 : b.aD2;
      } else {
        gD = fmadd(w, b.dD, gD);
      }
      dal = dal * Tj + b.kk * inv;
      b.aR = ok ? al * cr + om * b.aR : b.aR;
      b.aG = ok ? al * cg + om * b.aG : b.aG;
      b.aB = ok ? al * cb + om * b.aB : b.aB;
      b.aD = ok ? al * dep + om * b.aD : b.aD;
      b.Tr = ok ? Tj : b.Tr;
      const vi unc = ok & (araw < amax);
      const vf dpow = unc ? al * dal : zero;
      gop += unc ? G * dal : zero;
      const vf sdy = splat(dy);
      gu -= dpow * (splat(A) * dx + splat(B) * sdy);
      gv -= dpow * (splat(C) * sdy + splat(B) * dx);
      gA -= splat(0.5f) * dpow * dx * dx;
      gB -= dpow * dx * sdy;
      gC -= splat(0.5f * dy * dy) * dpow;
    }
    a->grad[kGu][j] = hsum(gu), a->grad[kGv][j] = hsum(gv);
    a->grad[kGa][j] = hsum(gA), a->grad[kGb][j] = hsum(gB), a->grad[kGc][j] = hsum(gC);
    a->grad[kGop][j] = hsum(gop);
    a->grad[kGr][j] = hsum(gR), a->grad[kGg][j] = hsum(gG), a->grad[kGbl][j] = hsum(gBl);
    a->grad[kGdepth][j] = hsum(gD);
  }
  a->pairs = pairs;
}

}  // namespace
}  // namespace odgs::splat::raster
