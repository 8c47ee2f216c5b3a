#pragma once
// The CUDA backend's blend steps as tile programs (see below): forward, backward with
// atomics, backward in a fixed order, and the fixed order's per-Gaussian gather. The
// per-entry maths is raster_blend.h's (blend_entry_forward / blend_entry_backward), the
// code the CPU engine runs.
#include <cstddef>
#include <cstdint>

#include "raster/raster_blend.h"
#include "raster/raster_device_frame.h"

namespace odgs::splat::raster {

// A tile entry staged in shared memory: the record fields the blend reads (u v A B C opacity
// r g b depth) and its Gaussian.
struct StagedEntry {
  float f[10];
  std::uint32_t gauss;
};
ODGS_HD inline void stage_entry(const DeviceFrame& f, std::uint32_t k, StagedEntry* s) {
  const std::uint32_t g = f.entry_gauss[k];
  const float* r = f.rec + static_cast<std::size_t>(kDevRecStride) * g;
  for (int c = 0; c < 10; ++c) s->f[c] = r[c];
  s->gauss = g;
}
// raster_blend.h's entry reader over a staged batch.
struct StagedEntries {
  const StagedEntry* e;
  ODGS_HD float u(int a) const { return e[a].f[0]; }
  ODGS_HD float v(int a) const { return e[a].f[1]; }
  ODGS_HD float ca(int a) const { return e[a].f[2]; }
  ODGS_HD float cb(int a) const { return e[a].f[3]; }
  ODGS_HD float cc(int a) const { return e[a].f[4]; }
  ODGS_HD float op(int a) const { return e[a].f[5]; }
  ODGS_HD float col(int a, int c) const { return e[a].f[6 + c]; }
  ODGS_HD float depth(int a) const { return e[a].f[9]; }
};

// Pixel of thread t of tile `tile`; false past the image's right / bottom border.
ODGS_HD inline bool tile_pixel(const DeviceFrame& f, int tile, int t, int* x, int* y) {
  *x = (tile % f.gx) * kTileSize + t % kTileSize;
  *y = (tile / f.gx) * kTileSize + t / kTileSize;
  return *x < f.W && *y < f.H;
}

// ---------------------------------------------------------------------------------------
// Tile programs: one block of kPixelsPerTile threads per tile. Exec::for_each_tile runs, for
// every tile (in any order; `Thread` lives in registers, `Shared` in shared memory):
//   for t: begin(tile, t, th[t])
//   for b in [0, batches(tile)):
//     sync; for t: load(tile, b, t, sh); sync
//     active = number of t with run(tile, b, t, th[t], sh) true
//     if kReduceRows: sync; sh.rows[r][0] = fixed-tree sum over t of sh.rows[r][t] (every r);
//                     sync; for t: commit(tile, b, t, sh)
//     if active == 0: stop
//   for t: end(tile, t, th[t])
// so the same program runs serially on the host and as one kernel on the device.

// 4. Front-to-back blend of a tile, its entries staged a batch at a time; the block stops
// when all its pixels have.
struct BlendTileOp {
  DeviceFrame f;
  static constexpr int kReduceRows = 0;
  struct Shared {
    StagedEntry e[kBlendBatch];
  };
  struct Thread {
    PixelBlend<float> r;
    int x, y;
    bool inside, done;
  };
  ODGS_HD int entries(int tile) const { return static_cast<int>(f.tile_end[tile] - f.tile_start[tile]); }
  ODGS_HD int batches(int tile) const { return (entries(tile) + kBlendBatch - 1) / kBlendBatch; }
  ODGS_HD void begin(int tile, int t, Thread& th) const {
    th.r = PixelBlend<float>{};
    th.inside = tile_pixel(f, tile, t, &th.x, &th.y);
    th.done = !th.inside;
  }
  ODGS_HD void load(int tile, int b, int t, Shared& sh) const {
    const int a = b * kBlendBatch + t;
    if (a < entries(tile)) stage_entry(f, f.tile_start[tile] + a, &sh.e[t]);
  }
  ODGS_HD bool run(int tile, int b, int, Thread& th, Shared& sh) const {
    if (th.done) return false;
    const int base = b * kBlendBatch;
    const int m = entries(tile) - base < kBlendBatch ? entries(tile) - base : kBlendBatch;
    const StagedEntries e{sh.e};
    const float fx = float(th.x) + 0.5f, fy = float(th.y) + 0.5f, wrap = f.cam.erp ? float(f.W) : 0.0f;
    for (int a = 0; a < m; ++a)
      if (!blend_entry_forward(e, a, base + a, fx, fy, wrap, &th.r)) {
        th.r.evaluated = base + a + 1;
        th.done = true;
        return false;
      }
    return true;
  }
  ODGS_HD void commit(int, int, int, Shared&) const {}
  ODGS_HD void end(int tile, int, Thread& th) const {
    if (!th.inside) return;
    PixelBlend<float>& r = th.r;
    if (!th.done) r.evaluated = entries(tile);
    const std::size_t i = static_cast<std::size_t>(th.y) * f.W + th.x;
    for (int c = 0; c < 3; ++c) f.rgb[3 * i + c] = r.C[c] + r.Tr * f.bg[c];
    f.alpha[i] = 1.0f - r.Tr;
    if (f.depth) f.depth[i] = r.D;
    if (f.depth_sq) f.depth_sq[i] = r.D2;
    if (f.median) f.median[i] = r.M;
    f.n_contrib[i] = r.count;
    f.last[i] = r.last;
    f.final_T[i] = r.Tr;
    if (r.last > 0) atomic_max(f.tile_last + tile, static_cast<std::uint32_t>(r.last));
    count_add(f.stats + kStPairs, static_cast<unsigned>(r.evaluated));
  }
};

// The backward programs' shared part: a pixel's replay state and the batch bounds, batches
// taken from the tile's last blended entry down to its first.
struct ReplayThread {
  PixelReplay<float> s;
  int x, y, last;  // last: 1 + the pixel's last blended entry (0: nothing to replay)
};
ODGS_HD inline void begin_replay(const DeviceFrame& f, int tile, int t, ReplayThread* th) {
  th->last = 0;
  if (!tile_pixel(f, tile, t, &th->x, &th->y)) return;
  const std::size_t i = static_cast<std::size_t>(th->y) * f.W + th->x;
  th->last = f.last[i];
  if (th->last == 0) return;
  float dLc[3] = {0, 0, 0};
  if (f.dL_drgb)
    for (int c = 0; c < 3; ++c) dLc[c] = f.dL_drgb[3 * i + c];
  th->s = begin_pixel_replay(f.final_T[i], dLc, f.dL_dalpha ? f.dL_dalpha[i] : 0.0f, f.dL_ddepth ? f.dL_ddepth[i] : 0.0f,
                             f.dL_ddepth_sq ? f.dL_ddepth_sq[i] : 0.0f, f.bg);
}
// Tile-local entries [lo, top) of backward batch b of size `size`.
ODGS_HD inline void replay_batch(const DeviceFrame& f, int tile, int b, int size, int* lo, int* top) {
  *top = static_cast<int>(f.tile_last[tile]) - b * size;
  *lo = *top - size > 0 ? *top - size : 0;
}
// Replays the pixel's entries of [lo, top) (those in front of its last), back to front.
template <class Sink>
ODGS_HD inline void replay_pixel_batch(const DeviceFrame& f, ReplayThread& th, const StagedEntry* staged, int lo, int top,
                                       Sink& sink) {
  const StagedEntries e{staged};
  const float fx = float(th.x) + 0.5f, fy = float(th.y) + 0.5f, wrap = f.cam.erp ? float(f.W) : 0.0f;
  for (int j = (th.last < top ? th.last : top) - 1; j >= lo; --j) blend_entry_backward(e, j - lo, j, fx, fy, wrap, &th.s, sink);
}

// 5a. Backward with atomics: every pixel adds into its entries' Gaussians' accumulators.
struct AtomicSink {
  float* acc;
  const StagedEntry* staged;
  int lo;
  ODGS_HD void operator()(int j, int slot, float value) const {
    atomic_add(acc + static_cast<std::size_t>(kNumGradSlots) * staged[j - lo].gauss + slot, value);
  }
};
struct BlendBackwardTileOp {
  DeviceFrame f;
  static constexpr int kReduceRows = 0;
  struct Shared {
    StagedEntry e[kBlendBatch];
  };
  using Thread = ReplayThread;
  ODGS_HD int batches(int tile) const { return (static_cast<int>(f.tile_last[tile]) + kBlendBatch - 1) / kBlendBatch; }
  ODGS_HD void begin(int tile, int t, Thread& th) const { begin_replay(f, tile, t, &th); }
  ODGS_HD void load(int tile, int b, int t, Shared& sh) const {
    int lo, top;
    replay_batch(f, tile, b, kBlendBatch, &lo, &top);
    if (lo + t < top) stage_entry(f, f.tile_start[tile] + lo + t, &sh.e[t]);
  }
  ODGS_HD bool run(int tile, int b, int, Thread& th, Shared& sh) const {
    int lo, top;
    replay_batch(f, tile, b, kBlendBatch, &lo, &top);
    AtomicSink sink{f.acc, sh.e, lo};
    replay_pixel_batch(f, th, sh.e, lo, top, sink);
    return true;
  }
  ODGS_HD void commit(int, int, int, Shared&) const {}
  ODGS_HD void end(int, int, Thread&) const {}
};

// 5b. Backward in a fixed order: per batch every pixel writes its contributions into its
// column of the slot rows, the executor sums the columns by a fixed tree, and the sums go to
// the (tile, entry) rows of entry_grad (entries past the tile's last stay zero).
struct ColumnSink {
  float (*rows)[kPixelsPerTile];
  int lo, t;
  ODGS_HD void operator()(int j, int slot, float value) const { rows[(j - lo) * kNumGradSlots + slot][t] += value; }
};
struct BlendBackwardFixedOrderOp {
  DeviceFrame f;
  static constexpr int kReduceRows = kFixedOrderRows;
  struct Shared {
    StagedEntry e[kFixedOrderBatch];
    float rows[kFixedOrderRows][kPixelsPerTile];
  };
  using Thread = ReplayThread;
  ODGS_HD int batches(int tile) const {
    return (static_cast<int>(f.tile_last[tile]) + kFixedOrderBatch - 1) / kFixedOrderBatch;
  }
  ODGS_HD void begin(int tile, int t, Thread& th) const { begin_replay(f, tile, t, &th); }
  ODGS_HD void load(int tile, int b, int t, Shared& sh) const {
    int lo, top;
    replay_batch(f, tile, b, kFixedOrderBatch, &lo, &top);
    if (t < kFixedOrderBatch && lo + t < top) stage_entry(f, f.tile_start[tile] + lo + t, &sh.e[t]);
  }
  ODGS_HD bool run(int tile, int b, int t, Thread& th, Shared& sh) const {
    for (int r = 0; r < kFixedOrderRows; ++r) sh.rows[r][t] = 0.0f;
    int lo, top;
    replay_batch(f, tile, b, kFixedOrderBatch, &lo, &top);
    ColumnSink sink{sh.rows, lo, t};
    replay_pixel_batch(f, th, sh.e, lo, top, sink);
    return true;
  }
  ODGS_HD void commit(int tile, int b, int t, Shared& sh) const {
    if (t >= kFixedOrderRows) return;
    int lo, top;
    replay_batch(f, tile, b, kFixedOrderBatch, &lo, &top);
    const int j = lo + t / kNumGradSlots;
    if (j < top)
      f.entry_grad[(static_cast<std::size_t>(f.tile_start[tile]) + j) * kNumGradSlots + t % kNumGradSlots] = sh.rows[t][0];
  }
  ODGS_HD void end(int, int, Thread&) const {}
};

// The fixed tree both executors sum a tile program's slot rows by: pairwise halving, so
// rows[r][0] ends as the sum of rows[r][0 .. kPixelsPerTile) in the same order every run.
// Step s adds rows[r][c + s] into rows[r][c] for every row r and c < s; thread t of the block
// takes the pairs t, t + 256, ... of the nrows x s of them (which thread adds a pair changes
// no bits).
ODGS_HD inline void reduce_rows_step(float (*rows)[kPixelsPerTile], int nrows, int s, int t) {
  for (int p = t; p < nrows * s; p += kPixelsPerTile) {
    const int r = p / s, c = p % s;
    rows[r][c] += rows[r][c + s];
  }
}

// 5c. Fixed order, per Gaussian: its entries' rows summed in emission order.
struct GatherEntriesOp {
  DeviceFrame f;
  ODGS_HD void operator()(std::size_t i) const {
    float sum[kNumGradSlots];
    for (int s = 0; s < kNumGradSlots; ++s) sum[s] = 0.0f;
    for (std::uint64_t p = f.offset[i]; p < f.offset[i] + f.count[i]; ++p) {
      const float* row = f.entry_grad + static_cast<std::size_t>(f.inv_pos[p]) * kNumGradSlots;
      for (int s = 0; s < kNumGradSlots; ++s) sum[s] += row[s];
    }
    for (int s = 0; s < kNumGradSlots; ++s) f.acc[static_cast<std::size_t>(kNumGradSlots) * i + s] = sum[s];
  }
};

}  // namespace odgs::splat::raster
