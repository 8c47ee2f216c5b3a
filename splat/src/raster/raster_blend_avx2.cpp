// AVX2 + FMA blend kernels (8 lanes). Built with -mavx2 -mfma (cmake/OdgsLibrary.cmake);
// called only after __builtin_cpu_supports("avx2") and ("fma").
#define ODGS_VBYTES 32
#include "raster/raster_blend_simd.inl"

namespace odgs::splat::raster {
void blend_forward_avx2(const TileList<float>& L, TileForwardArgs<float>* a) {
  if (a->median_depth)
    forward_impl<true>(L, a);
  else
    forward_impl<false>(L, a);
}
void blend_backward_avx2(const TileList<float>& L, TileBackwardArgs<float>* a) { backward_impl(L, a); }
}  // namespace odgs::splat::raster
