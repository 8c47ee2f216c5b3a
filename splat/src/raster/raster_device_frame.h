#pragma once
// What every step of the CUDA backend's program reads and writes (raster_device_pipeline.h,
// raster_device_blend.h): the frame of executor pointers and scalars copied into every
// functor (and so into every kernel's parameters), its constants, and the atomics that are
// plain additions on the host.
#include <cstddef>
#include <cstdint>

#if defined(__CUDACC__)
#include <cooperative_groups.h>
#include <cooperative_groups/reduce.h>
#endif

#include "odgs/splat/projection.h"
#include "odgs/splat/raster_types.h"
#include "raster/raster_blend.h"
#include "raster/raster_tiles.h"

namespace odgs::splat::raster {

ODGS_HD inline void atomic_max(std::uint32_t* p, std::uint32_t v) {
#if defined(__CUDA_ARCH__)
  atomicMax(reinterpret_cast<unsigned*>(p), static_cast<unsigned>(v));
#else
  if (v > *p) *p = v;
#endif
}
ODGS_HD inline void atomic_add(float* p, float v) {
#if defined(__CUDA_ARCH__)
  atomicAdd(p, v);
#else
  *p += v;
#endif
}
// A statistics counter: every thread of a grid adds to the same few addresses, so on the
// device the active threads of a warp sum first and one of them adds (warp-aggregated).
ODGS_HD inline void count_add(unsigned long long* p, unsigned v) {
#if defined(__CUDA_ARCH__)
  namespace cg = cooperative_groups;
  const cg::coalesced_group g = cg::coalesced_threads();
  const unsigned long long sum = cg::reduce(g, static_cast<unsigned long long>(v), cg::plus<unsigned long long>());
  if (g.thread_rank() == 0) atomicAdd(p, sum);
#else
  *p += v;
#endif
}

// Per-Gaussian record read by the blend: u v A B C opacity r g b depth.
constexpr int kDevRecStride = 16;
constexpr int kPixelsPerTile = kTileSize * kTileSize;
constexpr int kBlendBatch = kPixelsPerTile;  // entries staged per batch: one per thread
// Fixed-order backward: entries per block reduction (the shared slot rows are
// kFixedOrderBatch x kNumGradSlots x 256 floats: 40 KB, inside the 48 KB of static shared memory).
constexpr int kFixedOrderBatch = 4;
constexpr int kFixedOrderRows = kFixedOrderBatch * kNumGradSlots;
enum DevStat : int { kStVisible = 0, kStNear, kStNonFinite, kStDegenerate, kStPole, kStCapped, kStPairs, kNumDevStats };

// Everything a step reads or writes: executor memory and scalars, copied by value into every
// functor (and so into every kernel's parameters).
struct DeviceFrame {
  std::size_t n = 0;
  GaussianSet<float> g;  // the model, in executor memory
  int sh_degree = 0;     // g.sh_degree clamped to [0, kMaxShDegree]
  CameraParams<float> cam;
  float near = 0.2f;
  int W = 0, H = 0, gx = 0, gy = 0, ntiles = 0;
  std::int64_t tile_cap = 1;
  float bg[3] = {0, 0, 0};
  // Per Gaussian.
  float* rec = nullptr;
  std::uint8_t *status = nullptr, *clamp_mask = nullptr, *visible = nullptr;
  TileRect* rect = nullptr;
  std::uint64_t *count = nullptr, *offset = nullptr;  // n + 1 each
  float *radius_px = nullptr, *radius_sphere_px = nullptr, *latitude = nullptr;
  unsigned long long* stats = nullptr;  // kNumDevStats
  // (tile, Gaussian) entries, sorted by key.
  // Emitted in Gaussian order (Gaussian i's entries at [offset[i], offset[i + 1]), tile rows
  // with the seam wrap), then sorted by key: sorted_pos[k] is the emission position of sorted
  // entry k, entry_gauss[k] its Gaussian; inv_pos[p] the sorted index of emitted entry p.
  std::uint64_t total = 0;
  std::uint64_t* keys = nullptr;
  std::uint32_t *sorted_pos = nullptr, *gauss_of_pos = nullptr, *entry_gauss = nullptr, *inv_pos = nullptr;
  std::uint32_t *tile_start = nullptr, *tile_end = nullptr;  // ntiles each
  std::uint32_t* tile_last = nullptr;  // ntiles: max over the tile's pixels of `last` (what backward replays)
  // Per pixel (row-major). depth / depth_sq / median may be null (not requested).
  float *rgb = nullptr, *alpha = nullptr, *depth = nullptr, *depth_sq = nullptr, *median = nullptr;
  std::int32_t *n_contrib = nullptr, *last = nullptr;
  float* final_T = nullptr;
  // Backward.
  const float *dL_drgb = nullptr, *dL_dalpha = nullptr, *dL_ddepth = nullptr, *dL_ddepth_sq = nullptr;
  float* acc = nullptr;         // n x kNumGradSlots
  float* entry_grad = nullptr;  // fixed order: total x kNumGradSlots, by sorted entry
  float *g_mean = nullptr, *g_log_scale = nullptr, *g_quat = nullptr, *g_opacity = nullptr, *g_sh = nullptr;
  float *g_mean2d = nullptr, *g_pose = nullptr;  // g_pose: per Gaussian dL/dmean (world) then dL/dphi
};

}  // namespace odgs::splat::raster
