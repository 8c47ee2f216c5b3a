// AVX-512 blend kernels (16 lanes = one tile row). Built with the AVX-512 F/BW/DQ/VL
// flags (cmake/OdgsLibrary.cmake); called only after __builtin_cpu_supports checks.
#define ODGS_VBYTES 64
#include "raster/raster_blend_simd.inl"

namespace odgs::splat::raster {
void blend_forward_avx512(const TileList<float>& L, TileForwardArgs<float>* a) {
  if (a->median_depth)
    forward_impl<true>(L, a);
  else
    forward_impl<false>(L, a);
}
void blend_backward_avx512(const TileList<float>& L, TileBackwardArgs<float>* a) { backward_impl(L, a); }
}  // namespace odgs::splat::raster
