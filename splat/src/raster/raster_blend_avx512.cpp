// AVX-512 blend kernels (16 lanes = one tile row). Built with the AVX-512 F/BW/DQ/VL
// flags (cmake/OdgsLibrary.cmake); called only after __builtin_cpu_supports checks.
#define ODGS_VBYTES 64
#include "raster/raster_blend_simd.inl"

namespace odgs::splat::raster {
void blend_forward_avx512(const TileList<float>& L, TileForwardArgs<float>* a) {
  const bool moment = a->depth_sq != nullptr;
  if (a->median_depth)
    moment ? forward_impl<true, true>(L, a) : forward_impl<true, false>(L, a);
  else
    moment ? forward_impl<false, true>(L, a) : forward_impl<false, false>(L, a);
}
void blend_backward_avx512(const TileList<float>& L, TileBackwardArgs<float>* a) {
  a->dL_ddepth_sq ? backward_impl<true>(L, a) : backward_impl<false>(L, a);
}
}  // namespace odgs::splat::raster
