// AVX2+FMA Adam update over a contiguous float range (plain arrays; called after a CPU
// check by optimizer.cpp). Same arithmetic as the scalar loop there.
#include <immintrin.h>

#include <cmath>

namespace odgs::splat::adam_avx2 {

void adam_range(float* param, const float* grad, float* m, float* v, long n, float lr, float b1, float b2, float bc1,
                float bc2_sqrt, float eps) {
  const float step_size = lr / bc1;
  const float inv_bc2 = 1.0f / bc2_sqrt;
  const __m256 vb1 = _mm256_set1_ps(b1), vb1c = _mm256_set1_ps(1.0f - b1);
  const __m256 vb2 = _mm256_set1_ps(b2), vb2c = _mm256_set1_ps(1.0f - b2);
  const __m256 vstep = _mm256_set1_ps(step_size), vinv = _mm256_set1_ps(inv_bc2), veps = _mm256_set1_ps(eps);
  long i = 0;
  for (; i + 8 <= n; i += 8) {
    const __m256 g = _mm256_loadu_ps(grad + i);
    const __m256 mm = _mm256_fmadd_ps(vb1, _mm256_loadu_ps(m + i), _mm256_mul_ps(vb1c, g));
    const __m256 vv = _mm256_fmadd_ps(vb2, _mm256_loadu_ps(v + i), _mm256_mul_ps(vb2c, _mm256_mul_ps(g, g)));
    _mm256_storeu_ps(m + i, mm);
    _mm256_storeu_ps(v + i, vv);
    const __m256 denom = _mm256_fmadd_ps(_mm256_sqrt_ps(vv), vinv, veps);
    _mm256_storeu_ps(param + i, _mm256_sub_ps(_mm256_loadu_ps(param + i), _mm256_div_ps(_mm256_mul_ps(vstep, mm), denom)));
  }
  for (; i < n; ++i) {
    const float g = grad[i];
    m[i] = b1 * m[i] + (1.0f - b1) * g;
    v[i] = b2 * v[i] + (1.0f - b2) * g * g;
    param[i] -= step_size * m[i] / (std::sqrt(v[i]) * inv_bc2 + eps);
  }
}

}  // namespace odgs::splat::adam_avx2
