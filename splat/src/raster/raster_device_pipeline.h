#pragma once
// The CUDA backend's program (issue 15), written once over an executor `Exec`:
//   HostExec (raster_device_host.cpp) runs every step serially on the CPU: the backend
//     "cuda-emulated", with which the tests check this program against the CPU engine on
//     machines without a GPU;
//   CudaExec (raster_cuda.cu) launches every step as a kernel over the same functors.
// The per-Gaussian maths is projection.h's, the per-pixel blend raster_blend.h's and the tile
// binning raster_tiles.h's: the code the CPU engine runs and the finite-difference tests check.
//
// Forward: per-Gaussian preprocessing (projection, SH colour, tile rectangle with the seam
// wrap and the tile cap) -> exclusive scan of the tile counts -> one (tile << 32 | depth)
// key per (tile, Gaussian) -> stable radix sort (ties keep index order, as on the CPU) ->
// tile ranges -> per-tile front-to-back blend: a tile program (below), one block of 256
// threads = one 16x16 tile, stages its entries in shared memory a batch of 256 at a time and
// stops when every pixel of the tile has (early termination).
// Backward: per-tile back-to-front replay, batches staged from the tile's last blended entry
// down, in one of two modes (RenderOptions::deterministic_backward):
//   atomics (default): every pixel adds its entries' gradient slots into per-Gaussian
//     accumulators with atomicAdd: the order of the additions, and so the last bits, vary
//     from run to run on the device;
//   fixed order: per batch of kFixedOrderBatch entries the block sums its 256 pixels'
//     contributions by a fixed tree in shared memory into one slot row per (tile, entry),
//     then every Gaussian sums its entries in emission order (tile rows, seam wrap): the
//     same bits every run, for more synchronisation and total x kNumGradSlots floats.
// HostExec runs both serially (deterministic either way). Then the per-Gaussian chain
// (projection, SH, opacity) and per-Gaussian pose terms, summed by the host in index order
// in double.
#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <stdexcept>
#include <string>
#include <vector>

#include "odgs/splat/gaussian_model.h"
#include "odgs/splat/projection.h"
#include "odgs/splat/raster_types.h"
#include "raster/raster_device.h"
#include "raster/raster_device_blend.h"
#include "raster/raster_device_frame.h"
#include "raster/raster_tiles.h"

namespace odgs::splat::raster {

// 1. Projection, colour, tile rectangle (raster_tiles.h preprocess_gaussian, as RasterEngine's
// step 1, without its pinhole early cull, which changes no pixel).
struct PreprocessOp {
  DeviceFrame f;
  ODGS_HD void operator()(std::size_t i) const {
    const GaussianFootprint fp = preprocess_gaussian(f.cam, f.g, i, f.sh_degree, f.near, f.tile_cap,
                                                     f.rec + static_cast<std::size_t>(kDevRecStride) * i, &f.clamp_mask[i]);
    f.status[i] = static_cast<std::uint8_t>(fp.status);
    if (fp.status == ProjectStatus::kNonFinite) count_add(f.stats + kStNonFinite, 1u);
    if (fp.status == ProjectStatus::kNear) count_add(f.stats + kStNear, 1u);
    if (fp.status == ProjectStatus::kDegenerate) count_add(f.stats + kStDegenerate, 1u);
    if (fp.pole_clamped) count_add(f.stats + kStPole, 1u);
    if (fp.capped) count_add(f.stats + kStCapped, 1u);
    f.rect[i] = fp.rect;
    f.count[i] = static_cast<std::uint64_t>(fp.rect.count());
    f.visible[i] = fp.rect.count() > 0 ? 1 : 0;
    if (f.visible[i]) count_add(f.stats + kStVisible, 1u);
    f.radius_px[i] = fp.radius_px, f.radius_sphere_px[i] = fp.radius_sphere_px, f.latitude[i] = fp.latitude;
  }
};

// 2. One key per (tile, Gaussian): tile in the high word, the depth's bits in the low one.
struct EmitOp {
  DeviceFrame f;
  ODGS_HD void operator()(std::size_t i) const {
    if (f.count[i] == 0) return;
    const TileRect r = f.rect[i];
    const std::uint64_t key_depth = depth_key(f.rec[static_cast<std::size_t>(kDevRecStride) * i + 9]);
    std::uint64_t pos = f.offset[i];
    for (int ty = r.ty0; ty < r.ty0 + r.nty; ++ty)
      for (int k = 0, tx = r.tx0; k < r.ntx; ++k, tx = tx + 1 == f.gx ? 0 : tx + 1, ++pos) {
        f.keys[pos] = (static_cast<std::uint64_t>(ty * f.gx + tx) << 32) | key_depth;
        f.sorted_pos[pos] = static_cast<std::uint32_t>(pos);
        f.gauss_of_pos[pos] = static_cast<std::uint32_t>(i);
      }
  }
};

// 2b. After the sort: each sorted entry's Gaussian, and each emitted entry's sorted index.
struct SortedIndexOp {
  DeviceFrame f;
  ODGS_HD void operator()(std::size_t k) const {
    const std::uint32_t p = f.sorted_pos[k];
    f.entry_gauss[k] = f.gauss_of_pos[p];
    f.inv_pos[p] = static_cast<std::uint32_t>(k);
  }
};

// 3. Each tile's range in the sorted entries (tiles without entries keep start = end = 0).
struct RangesOp {
  DeviceFrame f;
  ODGS_HD void operator()(std::size_t k) const {
    const std::uint64_t tile = f.keys[k] >> 32;
    if (k == 0 || (f.keys[k - 1] >> 32) != tile) f.tile_start[tile] = static_cast<std::uint32_t>(k);
    if (k + 1 == f.total || (f.keys[k + 1] >> 32) != tile) f.tile_end[tile] = static_cast<std::uint32_t>(k + 1);
  }
};

// 4, 5: the blend forward and backward, raster_device_blend.h.

// 6. Per Gaussian: the projection / SH / opacity chain of its accumulated slots.
struct GaussianBackwardOp {
  DeviceFrame f;
  ODGS_HD void operator()(std::size_t i) const {
    float* gsh = f.g_sh + static_cast<std::size_t>(kShFloats) * i;
    float* dm = f.g_mean + 3 * i;
    float* gp = f.g_pose + 6 * i;
    for (int k = 0; k < 3; ++k) dm[k] = 0.0f;
    for (int k = 0; k < 6; ++k) gp[k] = 0.0f;
    if (f.count[i] == 0) {
      for (int k = 0; k < 3; ++k) f.g_log_scale[3 * i + k] = 0.0f;
      for (int k = 0; k < 4; ++k) f.g_quat[4 * i + k] = 0.0f;
      f.g_opacity[i] = 0.0f, f.g_mean2d[2 * i] = 0.0f, f.g_mean2d[2 * i + 1] = 0.0f;
      for (int k = 0; k < kShFloats; ++k) gsh[k] = 0.0f;
      return;
    }
    for (int k = 3 * (f.sh_degree + 1) * (f.sh_degree + 1); k < kShFloats; ++k) gsh[k] = 0.0f;
    const float* a = f.acc + static_cast<std::size_t>(kNumGradSlots) * i;
    Projected<float> p;
    project_gaussian(f.cam, f.g.mean + 3 * i, f.g.log_scale + 3 * i, f.g.quat + 4 * i, f.near, &p, false);
    const float dL_duv[2] = {a[kGu], a[kGv]};
    const float dL_dconic[3] = {a[kGa], a[kGb], a[kGc]};
    f.g_mean2d[2 * i] = dL_duv[0], f.g_mean2d[2 * i + 1] = dL_duv[1];
    float dL_dphi[3];
    project_gaussian_vjp(f.cam, p, dL_duv, dL_dconic, a[kGdepth], dm, f.g_log_scale + 3 * i, f.g_quat + 4 * i, dL_dphi);
    const float o = f.rec[static_cast<std::size_t>(kDevRecStride) * i + 5];
    f.g_opacity[i] = a[kGop] * o * (1.0f - o);
    float dir[3];
    for (int k = 0; k < 3; ++k) dir[k] = (f.g.mean[3 * i + k] - f.cam.centre[k]) / p.r;
    const float dL_drgb[3] = {a[kGr], a[kGg], a[kGbl]};
    sh_to_color_vjp<float>(f.sh_degree, f.g.sh + static_cast<std::size_t>(kShFloats) * i, dir, p.r, f.clamp_mask[i], dL_drgb,
                           gsh, dm);
    for (int k = 0; k < 3; ++k) gp[k] = dm[k], gp[3 + k] = dL_dphi[k];
  }
};

// The program over an executor. Exec provides:
//   template <class T> Buffer (resize(n): grow-only, contents undefined; data())
//   for_each(n, op)             op(i) for i in [0, n), in any order
//   for_each_tile(ntiles, op)   a tile program (above) for every tile
//   exclusive_scan(in, out, n)  uint64
//   sort_pairs(keys, vals, n, end_bit)  stable, by the key's bits [0, end_bit)
//   upload(dst, src, bytes), download(dst, src, bytes), zero(dst, bytes)
template <class Exec>
class DevicePipeline {
 public:
  Exec& exec() { return x_; }

  void forward(const GaussianSet<float>& g, const CameraParams<float>& cam, const RenderOptions& o, RasterOutputT<float>* out,
               bool reuse_model);
  void backward(const GaussianSet<float>& g, const float* dL_drgb, const float* dL_dalpha, const float* dL_ddepth,
                const float* dL_ddepth_sq, RasterGradsT<float>* grads);

 private:
  template <class T>
  using Buf = typename Exec::template Buffer<T>;
  template <class T>
  T* upload(Buf<T>* b, const T* src, std::size_t n) {
    b->resize(std::max<std::size_t>(n, 1));
    if (n) x_.upload(b->data(), src, n * sizeof(T));
    return b->data();
  }
  template <class T>
  void download(std::vector<T>* dst, const T* src, std::size_t n) {
    dst->resize(n);
    if (n) x_.download(dst->data(), src, n * sizeof(T));
  }
  template <class T>
  T* sized(Buf<T>* b, std::size_t n) {
    b->resize(std::max<std::size_t>(n, 1));
    return b->data();
  }

  Exec x_;
  DeviceFrame f_;
  Buf<float> mean_, log_scale_, quat_, opacity_, sh_, rec_, radius_, radius_sphere_, lat_;
  Buf<std::uint8_t> status_, clamp_, visible_;
  Buf<TileRect> rect_;
  Buf<std::uint64_t> count_, offset_, keys_;
  Buf<std::uint32_t> sorted_pos_, gauss_of_pos_, entry_gauss_, inv_pos_, tile_start_, tile_end_, tile_last_;
  Buf<unsigned long long> stats_;
  Buf<float> rgb_, alpha_, depth_, depth_sq_, median_, final_T_;
  Buf<std::int32_t> n_contrib_, last_;
  Buf<float> dL_drgb_, dL_dalpha_, dL_ddepth_, dL_ddepth_sq_, acc_, entry_grad_;
  bool deterministic_backward_ = false;  // the last forward's RenderOptions::deterministic_backward
  std::size_t uploaded_n_ = 0;           // size of the model in mean_ ... sh_
  Buf<float> g_mean_, g_log_scale_, g_quat_, g_opacity_, g_sh_, g_mean2d_, g_pose_;
};

template <class Exec>
void DevicePipeline<Exec>::forward(const GaussianSet<float>& g, const CameraParams<float>& cam, const RenderOptions& o,
                                   RasterOutputT<float>* out, bool reuse_model) {
  if (cam.width <= 0 || cam.height <= 0) throw std::invalid_argument("rasterizer: camera has an empty image");
  DeviceFrame& f = f_;
  f = DeviceFrame{};
  f.n = g.n;
  f.cam = cam;
  f.near = o.near;
  f.W = cam.width, f.H = cam.height;
  f.gx = (f.W + kTileSize - 1) / kTileSize, f.gy = (f.H + kTileSize - 1) / kTileSize;
  f.ntiles = f.gx * f.gy;
  f.tile_cap = std::max<std::int64_t>(1, static_cast<std::int64_t>(o.max_tile_fraction * f.ntiles));
  f.sh_degree = std::min(std::max(g.sh_degree, 0), kMaxShDegree);
  for (int c = 0; c < 3; ++c) f.bg[c] = o.background[c];
  deterministic_backward_ = o.deterministic_backward;
  const std::size_t n = g.n;
  f.g.n = n, f.g.sh_degree = g.sh_degree;
  if (reuse_model && uploaded_n_ == n && n > 0) {
    f.g.mean = mean_.data(), f.g.log_scale = log_scale_.data(), f.g.quat = quat_.data();
    f.g.opacity = opacity_.data(), f.g.sh = sh_.data();
  } else {
    f.g.mean = upload(&mean_, g.mean, 3 * n), f.g.log_scale = upload(&log_scale_, g.log_scale, 3 * n);
    f.g.quat = upload(&quat_, g.quat, 4 * n), f.g.opacity = upload(&opacity_, g.opacity, n);
    f.g.sh = upload(&sh_, g.sh, static_cast<std::size_t>(kShFloats) * n);
    uploaded_n_ = n;
  }
  f.rec = sized(&rec_, static_cast<std::size_t>(kDevRecStride) * n);
  f.status = sized(&status_, n), f.clamp_mask = sized(&clamp_, n), f.visible = sized(&visible_, n);
  f.rect = sized(&rect_, n);
  f.count = sized(&count_, n + 1), f.offset = sized(&offset_, n + 1);
  f.radius_px = sized(&radius_, n), f.radius_sphere_px = sized(&radius_sphere_, n), f.latitude = sized(&lat_, n);
  f.stats = sized(&stats_, kNumDevStats);
  x_.zero(f.stats, sizeof(unsigned long long) * kNumDevStats);

  x_.for_each(n, PreprocessOp{f});
  x_.zero(f.count + n, sizeof(std::uint64_t));
  x_.exclusive_scan(f.count, f.offset, n + 1);
  x_.download(&f.total, f.offset + n, sizeof(std::uint64_t));
  // CUB's sort and scan count items in int: the same limit on both executors.
  if (f.total > static_cast<std::uint64_t>(std::numeric_limits<std::int32_t>::max()))
    throw std::runtime_error("rasterizer: more than 2^31 tile entries; reduce the model or image size");
  f.keys = sized(&keys_, f.total), f.sorted_pos = sized(&sorted_pos_, f.total);
  f.gauss_of_pos = sized(&gauss_of_pos_, f.total), f.entry_gauss = sized(&entry_gauss_, f.total);
  f.inv_pos = sized(&inv_pos_, f.total);
  x_.for_each(n, EmitOp{f});
  int tile_bits = 1;
  while ((1ll << tile_bits) < f.ntiles) ++tile_bits;
  x_.sort_pairs(f.keys, f.sorted_pos, f.total, 32 + tile_bits);
  x_.for_each(f.total, SortedIndexOp{f});
  f.tile_start = sized(&tile_start_, f.ntiles), f.tile_end = sized(&tile_end_, f.ntiles);
  f.tile_last = sized(&tile_last_, f.ntiles);
  x_.zero(f.tile_start, sizeof(std::uint32_t) * f.ntiles);
  x_.zero(f.tile_end, sizeof(std::uint32_t) * f.ntiles);
  x_.zero(f.tile_last, sizeof(std::uint32_t) * f.ntiles);
  x_.for_each(f.total, RangesOp{f});

  const std::size_t npix = static_cast<std::size_t>(f.W) * f.H;
  f.rgb = sized(&rgb_, 3 * npix), f.alpha = sized(&alpha_, npix), f.final_T = sized(&final_T_, npix);
  f.n_contrib = sized(&n_contrib_, npix), f.last = sized(&last_, npix);
  f.depth = o.render_depth ? sized(&depth_, npix) : nullptr;
  f.depth_sq = o.render_depth && o.render_depth_sq ? sized(&depth_sq_, npix) : nullptr;
  f.median = o.render_median_depth ? sized(&median_, npix) : nullptr;
  x_.for_each_tile(f.ntiles, BlendTileOp{f});

  out->width = f.W, out->height = f.H;
  download(&out->rgb, f.rgb, 3 * npix);
  download(&out->alpha, f.alpha, npix);
  download(&out->n_contrib, f.n_contrib, npix);
  if (f.depth) download(&out->depth, f.depth, npix); else out->depth.clear();
  if (f.depth_sq) download(&out->depth_sq, f.depth_sq, npix); else out->depth_sq.clear();
  if (f.median) download(&out->median_depth, f.median, npix); else out->median_depth.clear();
  download(&out->radius_px, f.radius_px, n);
  download(&out->radius_sphere_px, f.radius_sphere_px, n);
  download(&out->latitude, f.latitude, n);
  download(&out->visible, f.visible, n);
  std::vector<unsigned long long> st;
  download(&st, f.stats, kNumDevStats);
  RenderStats& s = out->stats;
  s = RenderStats{};
  s.visible = st[kStVisible], s.culled_near = st[kStNear], s.culled_nonfinite = st[kStNonFinite];
  s.culled_degenerate = st[kStDegenerate], s.pole_clamped = st[kStPole], s.tile_capped = st[kStCapped];
  s.pairs_evaluated = st[kStPairs];
}

template <class Exec>
void DevicePipeline<Exec>::backward(const GaussianSet<float>& g, const float* dL_drgb, const float* dL_dalpha,
                                    const float* dL_ddepth, const float* dL_ddepth_sq, RasterGradsT<float>* grads) {
  DeviceFrame& f = f_;
  if (f.W == 0 /* no forward yet */ || g.n != f.n) throw std::invalid_argument("rasterizer backward: model size differs from the last forward");
  if (f.cam.ref_erp_width > 0)
    throw std::logic_error("rasterizer backward: the last forward used RenderOptions::ref_erp_width (evaluation only)");
  if (!f.depth) dL_ddepth = nullptr;
  if (dL_ddepth_sq && !f.depth_sq)
    throw std::logic_error("rasterizer backward: a depth_sq gradient needs a forward with RenderOptions::render_depth_sq");
  const std::size_t n = f.n, npix = static_cast<std::size_t>(f.W) * f.H;
  f.dL_drgb = dL_drgb ? upload(&dL_drgb_, dL_drgb, 3 * npix) : nullptr;
  f.dL_dalpha = dL_dalpha ? upload(&dL_dalpha_, dL_dalpha, npix) : nullptr;
  f.dL_ddepth = dL_ddepth ? upload(&dL_ddepth_, dL_ddepth, npix) : nullptr;
  f.dL_ddepth_sq = dL_ddepth_sq ? upload(&dL_ddepth_sq_, dL_ddepth_sq, npix) : nullptr;
  f.acc = sized(&acc_, static_cast<std::size_t>(kNumGradSlots) * n);
  f.g_mean = sized(&g_mean_, 3 * n), f.g_log_scale = sized(&g_log_scale_, 3 * n), f.g_quat = sized(&g_quat_, 4 * n);
  f.g_opacity = sized(&g_opacity_, n), f.g_sh = sized(&g_sh_, static_cast<std::size_t>(kShFloats) * n);
  f.g_mean2d = sized(&g_mean2d_, 2 * n), f.g_pose = sized(&g_pose_, 6 * n);
  if (deterministic_backward_) {
    f.entry_grad = sized(&entry_grad_, static_cast<std::size_t>(kNumGradSlots) * f.total);
    x_.zero(f.entry_grad, sizeof(float) * kNumGradSlots * f.total);
    x_.for_each_tile(f.ntiles, BlendBackwardFixedOrderOp{f});
    x_.for_each(n, GatherEntriesOp{f});
  } else {
    x_.zero(f.acc, sizeof(float) * kNumGradSlots * n);
    x_.for_each_tile(f.ntiles, BlendBackwardTileOp{f});
  }
  x_.for_each(n, GaussianBackwardOp{f});

  download(&grads->mean, f.g_mean, 3 * n);
  download(&grads->log_scale, f.g_log_scale, 3 * n);
  download(&grads->quat, f.g_quat, 4 * n);
  download(&grads->opacity, f.g_opacity, n);
  download(&grads->sh, f.g_sh, static_cast<std::size_t>(kShFloats) * n);
  download(&grads->mean2d_px, f.g_mean2d, 2 * n);
  std::vector<float> pose_terms;
  download(&pose_terms, f.g_pose, 6 * n);
  // As RasterEngine::reduce_pose: dL/drho = -R_cw sum dL/dmean, dL/dphi = sum of the terms.
  double dmean[3] = {0, 0, 0}, dphi[3] = {0, 0, 0};
  for (std::size_t i = 0; i < n; ++i)
    for (int k = 0; k < 3; ++k) dmean[k] += double(pose_terms[6 * i + k]), dphi[k] += double(pose_terms[6 * i + 3 + k]);
  for (int i = 0; i < 3; ++i) {
    grads->pose[i] = -(double(f.cam.R[3 * i]) * dmean[0] + double(f.cam.R[3 * i + 1]) * dmean[1] +
                       double(f.cam.R[3 * i + 2]) * dmean[2]);
    grads->pose[3 + i] = dphi[i];
  }
}

// A DeviceEngine running the program on an executor.
template <class Exec>
class PipelineEngine final : public DeviceEngine {
 public:
  explicit PipelineEngine(std::string name) : name_(std::move(name)) {}
  std::string name() const override { return name_; }
  void forward(const GaussianSet<float>& g, const CameraParams<float>& cam, const RenderOptions& options,
               RasterOutputT<float>* out, bool reuse_model) override {
    pipeline_.forward(g, cam, options, out, reuse_model);
  }
  void backward(const GaussianSet<float>& g, const float* dL_drgb, const float* dL_dalpha, const float* dL_ddepth,
                const float* dL_ddepth_sq, RasterGradsT<float>* grads) override {
    pipeline_.backward(g, dL_drgb, dL_dalpha, dL_ddepth, dL_ddepth_sq, grads);
  }

 private:
  std::string name_;
  DevicePipeline<Exec> pipeline_;
};

}  // namespace odgs::splat::raster
