// SSIM kernels (11-tap separable Gaussian window, zero padding), compiled twice: for the
// baseline ISA (loss.cpp) and with AVX2+FMA (loss_ssim_avx2.cpp). To keep the two builds
// apart at link time they use no inline library templates (no std::vector, std::max ...):
// plain arrays and scratch memory from the caller only. Include inside a namespace.

constexpr int kSsimWindow = 11;
constexpr int kSsimHalf = kSsimWindow / 2;
constexpr float kSsimC1 = 0.01f * 0.01f;
constexpr float kSsimC2 = 0.03f * 0.03f;

// out = G * in (separable). The filter is symmetric, so with zero padding it is its own
// adjoint (used by the backward pass). Each output is one 11-tap dot product over a
// zero-padded row (horizontal) or 11 row pointers (vertical; rows outside the image point
// at a zero row), with x innermost so that the loops vectorise.
// tmp: W * H + (W + 2 * kSsimHalf) floats.
inline void ssim_blur(const float* k, const float* in, float* out, int W, int H, float* tmp) {
  float* pad = tmp + static_cast<long>(W) * H;  // W + 10 floats, doubles as the zero row
  for (int t = 0; t < kSsimHalf; ++t) pad[t] = pad[W + kSsimHalf + t] = 0.0f;
  const float k0 = k[0], k1 = k[1], k2 = k[2], k3 = k[3], k4 = k[4], k5 = k[5];
  for (int y = 0; y < H; ++y) {
    const float* row = in + static_cast<long>(y) * W;
    float* dst = tmp + static_cast<long>(y) * W;
    for (int x = 0; x < W; ++x) pad[x + kSsimHalf] = row[x];
    for (int x = 0; x < W; ++x) {
      const float* p = pad + x;
      // Symmetric taps: k[t] == k[10 - t].
      dst[x] = k5 * p[5] + k4 * (p[4] + p[6]) + k3 * (p[3] + p[7]) + k2 * (p[2] + p[8]) + k1 * (p[1] + p[9]) +
               k0 * (p[0] + p[10]);
    }
  }
  for (int t = 0; t < W + 2 * kSsimHalf; ++t) pad[t] = 0.0f;
  for (int y = 0; y < H; ++y) {
    const float* r[kSsimWindow];
    for (int t = 0; t < kSsimWindow; ++t) {
      const int yy = y - kSsimHalf + t;
      r[t] = (yy < 0 || yy >= H) ? pad : tmp + static_cast<long>(yy) * W;
    }
    // Plain restrict-qualified row pointers (an indexed pointer array defeats vectorisation).
    const float* __restrict r0 = r[0];
    const float* __restrict r1 = r[1];
    const float* __restrict r2 = r[2];
    const float* __restrict r3 = r[3];
    const float* __restrict r4 = r[4];
    const float* __restrict r5 = r[5];
    const float* __restrict r6 = r[6];
    const float* __restrict r7 = r[7];
    const float* __restrict r8 = r[8];
    const float* __restrict r9 = r[9];
    const float* __restrict r10 = r[10];
    float* __restrict dst = out + static_cast<long>(y) * W;
#pragma GCC ivdep
    for (int x = 0; x < W; ++x)
      dst[x] = k5 * r5[x] + k4 * (r4[x] + r6[x]) + k3 * (r3[x] + r7[x]) + k2 * (r2[x] + r8[x]) +
               k1 * (r1[x] + r9[x]) + k0 * (r0[x] + r10[x]);
  }
}

// SSIM of colour channel c of interleaved RGB images x, y: returns sum_p w_p S_p and, when
// grad is non-null, writes d(norm * sum_p w_p S_p)/dx to grad[p * 3 + c].
// scratch: 11 * W * H + W + 10 floats.
inline double ssim_channel_kernel(const float* k, const float* x, const float* y, int c, int W, int H,
                                  const float* weights, float norm, float* grad, float* scratch) {
  const long n = static_cast<long>(W) * H;
  float* px = scratch;
  float* py = px + n;
  float* pxx = py + n;
  float* pyy = pxx + n;
  float* pxy = pyy + n;
  float* mx = pxy + n;
  float* my = mx + n;
  float* exx = my + n;
  float* eyy = exx + n;
  float* exy = eyy + n;
  float* tmp = exy + n;
  for (long i = 0; i < n; ++i) {
    const float a = x[i * 3 + c], b = y[i * 3 + c];
    px[i] = a, py[i] = b, pxx[i] = a * a, pyy[i] = b * b, pxy[i] = a * b;
  }
  ssim_blur(k, px, mx, W, H, tmp);
  ssim_blur(k, py, my, W, H, tmp);
  ssim_blur(k, pxx, exx, W, H, tmp);
  ssim_blur(k, pyy, eyy, W, H, tmp);
  ssim_blur(k, pxy, exy, W, H, tmp);
  // The gradient maps reuse the planes pxx, pyy, pxy (no longer needed) and the SSIM map
  // goes to eyy (read before written at the same index), so that this loop has no
  // reduction and vectorises.
  float* gm = pxx;
  float* gxx = pyy;
  float* gxy = pxy;
  float* smap = eyy;
  for (long i = 0; i < n; ++i) {
    const float m1 = mx[i], m2 = my[i];
    const float sxx = exx[i] - m1 * m1, syy = eyy[i] - m2 * m2, sxy = exy[i] - m1 * m2;
    const float A1 = 2 * m1 * m2 + kSsimC1, A2 = 2 * sxy + kSsimC2;
    const float B1 = m1 * m1 + m2 * m2 + kSsimC1, B2 = sxx + syy + kSsimC2;
    const float invD = 1.0f / (B1 * B2);
    const float S = A1 * A2 * invD;
    const float wp = weights ? weights[i] : 1.0f;
    smap[i] = wp * S;
    const float s = wp * norm;
    gm[i] = s * (2 * m2 * (A2 - A1) - 2 * m1 * S * (B2 - B1)) * invD;
    gxx[i] = -s * S / B2;
    gxy[i] = s * (2 * A1) * invD;
  }
  double sum = 0.0;
  for (long y = 0; y < H; ++y) {
    float row = 0.0f;  // float per row, double across rows: accurate enough and cheap
    const float* sm = smap + y * W;
    for (int x = 0; x < W; ++x) row += sm[x];
    sum += row;
  }
  if (grad) {
    ssim_blur(k, gm, mx, W, H, tmp);
    ssim_blur(k, gxx, exx, W, H, tmp);
    ssim_blur(k, gxy, exy, W, H, tmp);
    for (long i = 0; i < n; ++i) grad[i * 3 + c] = mx[i] + 2 * px[i] * exx[i] + py[i] * exy[i];
  }
  return sum;
}
