// CPU rasterizer engine: projection, binning, sorting, blending and their gradients.
// See raster_engine.h for the pipeline and the determinism contract.
#include "odgs/splat/raster_engine.h"

#include <algorithm>
#include <ctime>
#include <cmath>
#include <cstring>
#include <limits>
#include <stdexcept>
#include <string>
#include <type_traits>

#include "raster/raster_blend.h"
#include "raster/raster_tiles.h"
#include "raster/raster_thread_pool.h"

namespace odgs::splat {

using raster::CameraParams;
using raster::ProjectStatus;
using raster::Projected;
using raster::TileRect;
using raster::depth_key;

namespace {

// Gaussians are processed in fixed chunks (independent of the thread count).
constexpr std::size_t kChunk = 4096;

// CPU time of the calling thread (profiling only).
struct Clock {
  using time_point = double;
  static inline bool enabled = false;  // process-wide switch (benchmarks only)
  static double now() {
    if (!enabled) return 0.0;
    timespec ts;
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
    return ts.tv_sec * 1e3 + ts.tv_nsec * 1e-6;
  }
};
double ms_since(double t0) { return Clock::enabled ? Clock::now() - t0 : 0.0; }

template <typename T>
bool cpu_has(BlendKernel k) {
  if (!std::is_same<T, float>::value) return k == BlendKernel::kScalar;
  switch (k) {
    case BlendKernel::kScalar: return true;
    case BlendKernel::kAvx2: return __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma");
    case BlendKernel::kAvx512:
      // The AVX-512 file is built with F/BW/DQ/VL: require all of them.
      return __builtin_cpu_supports("avx512f") && __builtin_cpu_supports("avx512dq") &&
             __builtin_cpu_supports("avx512bw") && __builtin_cpu_supports("avx512vl") &&
             __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma");
    default: return false;
  }
}

// True when a pinhole camera's tile test would surely reject the Gaussian, decided before its
// covariance is projected (most of a map lies outside a pinhole's view; the projection is
// the costly part of the forward pass). Conservative: Sigma2D[0][0] = J0 Sigma J0^T + d <=
// s_max^2 |J0|^2 + d, with |J0|^2 = (fx/z)^2 (1 + (x/z)^2) >= that of the clamped Jacobian,
// and the footprint is kExtentSigma sigma (+ margins for rounding). Non-finite or near
// Gaussians return false: the full path classifies and counts them.
template <typename T>
bool surely_outside_pinhole(const CameraParams<T>& cam, const T* mean, const T* log_scale, T near, int W, int H) {
  if (!raster::all_finite(mean, 3) || !raster::all_finite(log_scale, 3)) return false;
  T tc[3];
  raster::mat3_vec(cam.R, mean, tc);
  const double z = double(tc[2] + cam.t[2]);
  if (!(z > double(near))) return false;
  const double x = double(tc[0] + cam.t[0]) / z, y = double(tc[1] + cam.t[1]) / z;
  const double s_max = std::exp(double(std::max({log_scale[0], log_scale[1], log_scale[2]})));
  const double fx = double(cam.fx), fy = double(cam.fy), d = double(cam.dilation);
  const double var_u = s_max * s_max * (fx / z) * (fx / z) * (1 + x * x) + d;
  const double var_v = s_max * s_max * (fy / z) * (fy / z) * (1 + y * y) + d;
  if (!std::isfinite(var_u) || !std::isfinite(var_v)) return false;
  const double ext_u = raster::kExtentSigma * std::sqrt(var_u) * 1.001 + 2.0;
  const double ext_v = raster::kExtentSigma * std::sqrt(var_v) * 1.001 + 2.0;
  const double u = fx * x + double(cam.cx), v = fy * y + double(cam.cy);
  return u + ext_u < 0 || u - ext_u > W || v + ext_v < 0 || v - ext_v > H;
}

// The same for an ERP camera with a tile window (RenderOptions::window): the footprint's
// box surely misses the window's pixels, the longitude wrapping over the seam. Per-axis
// sigma bounds from the Jacobian's rows: s_max W / (2 pi rho) for u, s_max H / (pi r) for v
// (rho = r cos(lat)); near the poles (the u-row's clamp) it never culls.
template <typename T>
bool surely_outside_erp_window(const CameraParams<T>& cam, const T* mean, const T* log_scale, T near, int W, int H) {
  if (!raster::all_finite(mean, 3) || !raster::all_finite(log_scale, 3)) return false;
  T tc[3];
  raster::mat3_vec(cam.R, mean, tc);
  const double x = double(tc[0] + cam.t[0]), y = double(tc[1] + cam.t[1]), z = double(tc[2] + cam.t[2]);
  const double rho = std::sqrt(x * x + z * z), r = std::sqrt(rho * rho + y * y);
  if (!(r > double(near)) || !(rho > 0.01 * r)) return false;
  const double s_max = std::exp(double(std::max({log_scale[0], log_scale[1], log_scale[2]})));
  const double a = W / (2 * 3.14159265358979323846), b = H / 3.14159265358979323846, d = double(cam.dilation);
  const double var_u = (s_max * a / rho) * (s_max * a / rho) + d, var_v = (s_max * b / r) * (s_max * b / r) + d;
  if (!std::isfinite(var_u) || !std::isfinite(var_v)) return false;
  const double ext_u = raster::kExtentSigma * std::sqrt(var_u) * 1.001 + 2.0;
  const double ext_v = raster::kExtentSigma * std::sqrt(var_v) * 1.001 + 2.0;
  if (2 * ext_u >= W) return false;
  const T tw[3] = {tc[0] + cam.t[0], tc[1] + cam.t[1], tc[2] + cam.t[2]};
  T u, v, lat;
  raster::erp_project(tw, W, H, &u, &v, &lat);
  const double x0 = cam.win_tx0 * kTileSize, x1 = cam.win_tx1 * kTileSize;
  const double y0 = cam.win_ty0 * kTileSize, y1 = cam.win_ty1 * kTileSize;
  if (double(v) + ext_v < y0 || double(v) - ext_v > y1) return true;
  for (int k = -1; k <= 1; ++k)
    if (!(double(u) + k * W + ext_u < x0 || double(u) + k * W - ext_u > x1)) return false;
  return true;
}

// Stable LSD radix sort of (key, payload) by 32-bit key; small lists use insertion sort.
void sort_tile(std::uint32_t* keys, std::uint32_t* a, std::uint32_t* b, std::size_t n, std::vector<std::uint32_t>* tmp) {
  if (n < 2) return;
  if (n <= 64) {
    for (std::size_t i = 1; i < n; ++i) {
      const std::uint32_t k = keys[i], va = a[i], vb = b[i];
      std::size_t j = i;
      for (; j > 0 && keys[j - 1] > k; --j) keys[j] = keys[j - 1], a[j] = a[j - 1], b[j] = b[j - 1];
      keys[j] = k, a[j] = va, b[j] = vb;
    }
    return;
  }
  tmp->resize(3 * n);
  std::uint32_t* k2 = tmp->data();
  std::uint32_t* a2 = k2 + n;
  std::uint32_t* b2 = a2 + n;
  std::uint32_t hist[4][256];
  std::memset(hist, 0, sizeof(hist));
  for (std::size_t i = 0; i < n; ++i)
    for (int d = 0; d < 4; ++d) ++hist[d][(keys[i] >> (8 * d)) & 255u];
  std::uint32_t *ks = keys, *as = a, *bs = b, *kd = k2, *ad = a2, *bd = b2;
  for (int d = 0; d < 4; ++d) {
    bool trivial = false;
    for (int q = 0; q < 256; ++q)
      if (hist[d][q] == n) trivial = true;
    if (trivial) continue;
    std::uint32_t off[256], sum = 0;
    for (int q = 0; q < 256; ++q) off[q] = sum, sum += hist[d][q];
    for (std::size_t i = 0; i < n; ++i) {
      const std::uint32_t p = off[(ks[i] >> (8 * d)) & 255u]++;
      kd[p] = ks[i], ad[p] = as[i], bd[p] = bs[i];
    }
    std::swap(ks, kd), std::swap(as, ad), std::swap(bs, bd);
  }
  if (ks != keys) {
    std::memcpy(keys, ks, n * 4), std::memcpy(a, as, n * 4), std::memcpy(b, bs, n * 4);
  }
}

}  // namespace

GaussianSet<float> view_of(const GaussianModel& m) {
  if (!m.consistent()) throw std::invalid_argument("rasterizer: GaussianModel buffers have inconsistent sizes");
  GaussianSet<float> g;
  g.n = m.size();
  g.mean = m.mean.data(), g.log_scale = m.log_scale.data(), g.quat = m.quat.data();
  g.opacity = m.opacity.data(), g.sh = m.sh.data();
  g.sh_degree = m.active_sh_degree;
  return g;
}

template <typename T>
CameraParams<T> make_camera_params(const CameraModel& camera, const Pose& T_wc) {
  CameraParams<T> c;
  c.width = camera.width(), c.height = camera.height();
  c.erp = camera.type() == CameraType::kEquirectangular;
  if (!c.erp) {
    const auto* p = dynamic_cast<const Pinhole*>(&camera);
    if (!p) throw std::invalid_argument("rasterizer: unsupported camera model " + camera.describe());
    c.fx = T(p->fx()), c.fy = T(p->fy()), c.cx = T(p->cx()), c.cy = T(p->cy());
    c.set_pinhole_limits();
  }
  const Eigen::Matrix3d R_cw = T_wc.rotation().transpose();
  const Eigen::Vector3d t_cw = -R_cw * T_wc.t;
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) c.R[3 * i + j] = T(R_cw(i, j));
    c.t[i] = T(t_cw[i]);
    c.centre[i] = T(T_wc.t[i]);
  }
  return c;
}
template CameraParams<float> make_camera_params<float>(const CameraModel&, const Pose&);
template CameraParams<double> make_camera_params<double>(const CameraModel&, const Pose&);

template <typename T>
void configure_camera(const RenderOptions& options, CameraParams<T>* cam) {
  cam->dilation = T(options.dilation);
  cam->win_tx0 = cam->win_tx1 = cam->win_ty0 = cam->win_ty1 = 0;
  if (options.has_window()) {
    const auto& w = options.window;
    if (w[2] > cam->width || w[3] > cam->height)
      throw std::invalid_argument("RenderOptions.window {" + std::to_string(w[0]) + ", " + std::to_string(w[1]) + ", " +
                                  std::to_string(w[2]) + ", " + std::to_string(w[3]) + "} is not inside the " +
                                  std::to_string(cam->width) + " x " + std::to_string(cam->height) + " image");
    cam->win_tx0 = w[0] / kTileSize, cam->win_tx1 = (w[2] + kTileSize - 1) / kTileSize;
    cam->win_ty0 = w[1] / kTileSize, cam->win_ty1 = (w[3] + kTileSize - 1) / kTileSize;
  }
  cam->ref_erp_width = cam->erp ? 0 : options.ref_erp_width;
  if (cam->ref_erp_width > 0) {
    cam->ref_dilation = T(options.ref_dilation);
    const auto& u = options.ref_up_world;
    const double norm = std::sqrt(u[0] * u[0] + u[1] * u[1] + u[2] * u[2]);
    for (int i = 0; i < 3; ++i)  // R_cw * up
      cam->ref_up[i] =
          T((double(cam->R[3 * i]) * u[0] + double(cam->R[3 * i + 1]) * u[1] + double(cam->R[3 * i + 2]) * u[2]) / norm);
  }
}
template void configure_camera<float>(const RenderOptions&, CameraParams<float>*);
template void configure_camera<double>(const RenderOptions&, CameraParams<double>*);

const char* to_string(BlendKernel k) {
  switch (k) {
    case BlendKernel::kAuto: return "auto";
    case BlendKernel::kScalar: return "scalar";
    case BlendKernel::kAvx2: return "avx2";
    case BlendKernel::kAvx512: return "avx512";
  }
  return "?";
}

BlendKernel best_blend_kernel() {
  if (cpu_has<float>(BlendKernel::kAvx512)) return BlendKernel::kAvx512;
  if (cpu_has<float>(BlendKernel::kAvx2)) return BlendKernel::kAvx2;
  return BlendKernel::kScalar;
}

// ---------------------------------------------------------------------------------------
template <typename T>
struct RasterEngine<T>::Impl {
  raster::ThreadPool pool;
  CameraParams<T> cam;
  RenderOptions opt;
  // What kAuto resolves to, so kernel_used() (and the rasterizer's name in logs and reports)
  // is right before the first forward too.
  BlendKernel kernel = std::is_same<T, float>::value ? best_blend_kernel() : BlendKernel::kScalar;
  int W = 0, H = 0, gx = 0, gy = 0, ntiles = 0;
  std::size_t n = 0;
  int sh_degree = 0;
  bool with_depth = true, with_depth_sq = false;

  // Per Gaussian (forward state kept for backward).
  // Per Gaussian record read by the tile gather (one cache line): u v A B C opacity
  // r g b depth ex ey.
  static constexpr int kRec = 12;                    // fields used
  static constexpr int kRecStride = 16;  // padded: one 64-byte line per record for float
  std::vector<T> rec_storage;
  T* rec = nullptr;  // 64-byte aligned view into rec_storage
  std::vector<std::uint8_t> status, clamp_mask;
  std::vector<TileRect> rect;
  std::vector<std::uint64_t> slot_offset;  // n + 1
  // Per tile lists (tile-major, sorted by depth then index).
  std::vector<std::uint32_t> chunk_hist;   // [chunk][tile]
  std::vector<std::uint32_t> tile_offset;  // ntiles + 1
  std::vector<std::uint32_t> entry_key, entry_gauss, entry_slot;
  // Per pixel.
  std::vector<std::int32_t> last;
  std::vector<T> final_T;
  // Per thread scratch.
  struct Scratch {
    std::vector<T> grad;
    std::vector<std::uint32_t> sort_tmp;
    std::vector<std::int32_t> idx;
  };
  std::vector<Scratch> scratch;
  std::vector<std::uint64_t> tile_pairs;
  std::vector<double> tile_kernel_ms;
  StageTimes times;
  std::vector<T> slot_grad;  // kNumGradSlots per slot

  // Tile t's entries as records (the per-Gaussian records copied in list order), at
  // tile_soa[kEntryStride b, kEntryStride e): written by the forward (gather), reused by the
  // backward (view).
  std::vector<T> tile_soa;
  raster::TileList<T> gather(int tile, bool fill) {
    static_assert(raster::kEntryStride == kRecStride, "entry records are copies of the Gaussian records");
    const std::uint32_t b = tile_offset[tile], e = tile_offset[tile + 1];
    const int m = static_cast<int>(e - b);
    T* p = tile_soa.data() + static_cast<std::size_t>(kRecStride) * b;
    constexpr int kAhead = 16;  // records are random in memory: keep several loads in flight
    for (int k = 0; fill && k < m; ++k) {
      if (k + kAhead < m) __builtin_prefetch(rec + static_cast<std::size_t>(kRecStride) * entry_gauss[b + k + kAhead]);
      std::memcpy(p + static_cast<std::size_t>(kRecStride) * k, rec + static_cast<std::size_t>(kRecStride) * entry_gauss[b + k],
                  sizeof(T) * kRec);
    }
    raster::TileList<T> L;
    L.n = m;
    L.u = p, L.v = p + 1, L.ca = p + 2, L.cb = p + 3, L.cc = p + 4, L.op = p + 5, L.cr = p + 6, L.cg = p + 7;
    L.cbl = p + 8, L.depth = p + 9, L.ex = p + 10, L.ey = p + 11;
    return L;
  }

  // ERP: the seam wrap of dx is needed in this tile only if some entry's u lies within
  // tile-width + 1 pixels of the antipode of a tile pixel, i.e. |u - x| >= W/2 - margin for
  // some pixel x; otherwise every wrapped dx equals u - x. Returns W or 0 (no wrap).
  static T tile_wrap(const raster::TileList<T>& L, int x0, int tw, T W) {
    if (!(W > T(0))) return T(0);
    const T lo = T(x0) + T(0.5), hi = T(x0 + tw) - T(0.5), half = T(0.5) * W - T(1);
    for (int j = 0; j < L.n; ++j)
      if (L.u[raster::kEntryStride * j] - lo >= half || L.u[raster::kEntryStride * j] - hi < -half) return W;
    return T(0);
  }

  // Pose gradient (RasterGradsT::pose): per-chunk sums of the world mean gradients and of
  // the camera-rotation gradients, reduced in chunk order (thread-count independent).
  struct PoseSums {
    double dmean[3] = {0, 0, 0}, dphi[3] = {0, 0, 0};
  };
  std::vector<PoseSums> chunk_pose;
  // A render depends on the camera centre only through mean - centre (projection, depth
  // and the SH view direction), so dL/drho = -R_cw sum_i dL/dmean_i with no term of its own;
  // dL/dphi is the sum of the per-Gaussian terms of projection.h camera_rotation_vjp.
  void reduce_pose(RasterGradsT<T>* grads) const {
    PoseSums tot;
    for (const PoseSums& c : chunk_pose)
      for (int k = 0; k < 3; ++k) tot.dmean[k] += c.dmean[k], tot.dphi[k] += c.dphi[k];
    for (int i = 0; i < 3; ++i) {
      grads->pose[i] = -(double(cam.R[3 * i]) * tot.dmean[0] + double(cam.R[3 * i + 1]) * tot.dmean[1] +
                         double(cam.R[3 * i + 2]) * tot.dmean[2]);
      grads->pose[3 + i] = tot.dphi[i];
    }
  }

  // forward()'s stages, in order, and what they share.
  struct ChunkStats {
    std::size_t nonfinite = 0, nearc = 0, degenerate = 0, pole = 0, capped = 0, visible = 0;
  };
  std::vector<ChunkStats> cstats;  // per chunk, summed in chunk order
  std::size_t nchunks = 0;
  std::int64_t tile_cap = 1;
  bool with_median = false;
  void setup(const GaussianSet<T>& g, const CameraParams<T>& camera, const RenderOptions& options);
  void allocate(RasterOutputT<T>* out);
  void project(const GaussianSet<T>& g, RasterOutputT<T>* out);
  void build_tile_lists();
  void sort_and_blend(RasterOutputT<T>* out);
  void sum_stats(RasterOutputT<T>* out) const;

  void forward(const GaussianSet<T>& g, const CameraParams<T>& camera, const RenderOptions& options,
               RasterOutputT<T>* out);
  void backward(const GaussianSet<T>& g, const T* dL_drgb, const T* dL_dalpha, const T* dL_ddepth,
                const T* dL_ddepth_sq, RasterGradsT<T>* grads);
};

template <typename T>
void RasterEngine<T>::Impl::forward(const GaussianSet<T>& g, const CameraParams<T>& camera,
                                    const RenderOptions& options, RasterOutputT<T>* out) {
  setup(g, camera, options);
  times = StageTimes{};
  Clock::time_point t0 = Clock::now();
  allocate(out);
  project(g, out);
  times.project_ms = ms_since(t0);
  t0 = Clock::now();
  build_tile_lists();
  times.bin_ms = ms_since(t0);
  t0 = Clock::now();
  sort_and_blend(out);
  times.sort_blend_ms = ms_since(t0);
  for (double x : tile_kernel_ms) times.kernel_fwd_thread_ms += x;
  sum_stats(out);
}

// Options, camera, kernel and image geometry of a forward.
template <typename T>
void RasterEngine<T>::Impl::setup(const GaussianSet<T>& g, const CameraParams<T>& camera, const RenderOptions& options) {
  options.check();
  if (camera.width <= 0 || camera.height <= 0) throw std::invalid_argument("rasterizer: camera has an empty image");
  opt = options;
  cam = camera;
  configure_camera(options, &cam);
  pool.set_threads(options.threads);
  const int nthreads = pool.threads();
  scratch.resize(nthreads);
  kernel = options.kernel == BlendKernel::kAuto ? (std::is_same<T, float>::value ? best_blend_kernel() : BlendKernel::kScalar)
                                                : options.kernel;
  if (!cpu_has<T>(kernel))
    throw std::invalid_argument(std::string("RenderOptions.kernel: ") + to_string(kernel) +
                                " is not available for this precision / CPU");
  W = cam.width, H = cam.height;
  gx = (W + kTileSize - 1) / kTileSize, gy = (H + kTileSize - 1) / kTileSize;
  ntiles = gx * gy;
  n = g.n;
  sh_degree = std::min(std::max(g.sh_degree, 0), kMaxShDegree);
  with_depth = options.render_depth;
  with_depth_sq = options.render_depth && options.render_depth_sq;
  with_median = options.render_median_depth;
  tile_cap = std::max<std::int64_t>(1, static_cast<std::int64_t>(options.max_tile_fraction * ntiles));
}

// Per-Gaussian buffers and outputs sized for this forward.
template <typename T>
void RasterEngine<T>::Impl::allocate(RasterOutputT<T>* out) {
  rec_storage.resize(static_cast<std::size_t>(kRecStride) * (n + 1));
  {
    const std::uintptr_t a = reinterpret_cast<std::uintptr_t>(rec_storage.data());
    rec = reinterpret_cast<T*>((a + 63) & ~std::uintptr_t(63));
  }
  status.resize(n), clamp_mask.resize(n), rect.resize(n);
  out->width = W, out->height = H;
  out->radius_px.assign(n, 0.0f);
  out->radius_sphere_px.assign(n, 0.0f);
  out->latitude.assign(n, 0.0f);
  out->visible.assign(n, 0);
  nchunks = (n + kChunk - 1) / kChunk;
  // Per-chunk statistics, summed in chunk order.
  cstats.assign(nchunks, ChunkStats{});
  chunk_hist.assign(nchunks * ntiles, 0);
}

// 1. Projection, colour, tile rectangles, per-chunk tile histograms.
template <typename T>
void RasterEngine<T>::Impl::project(const GaussianSet<T>& g, RasterOutputT<T>* out) {
  const T near = T(opt.near);
  const bool early_cull = opt.pinhole_early_cull && !cam.erp && !(cam.ref_erp_width > 0);
  const bool window_cull = opt.pinhole_early_cull && cam.erp && cam.win_tx1 > 0;
  pool.parallel_for(nchunks, [&](std::size_t c, int) {
    ChunkStats& st = cstats[c];
    std::uint32_t* hist = &chunk_hist[c * ntiles];
    const std::size_t i0 = c * kChunk, i1 = std::min(n, i0 + kChunk);
    for (std::size_t i = i0; i < i1; ++i) {
      rect[i] = TileRect{};
      // (Non-finite Gaussians take the full path, which counts them.)
      if (((early_cull && surely_outside_pinhole(cam, g.mean + 3 * i, g.log_scale + 3 * i, near, W, H)) ||
           (window_cull && surely_outside_erp_window(cam, g.mean + 3 * i, g.log_scale + 3 * i, near, W, H))) &&
          raster::all_finite(g.quat + 4 * i, 4) && std::isfinite(g.opacity[i]) &&
          raster::all_finite(g.sh + static_cast<std::size_t>(kShFloats) * i, 3 * (sh_degree + 1) * (sh_degree + 1))) {
        status[i] = static_cast<std::uint8_t>(ProjectStatus::kOk);  // in front, outside the view: no tiles
        continue;
      }
      const raster::GaussianFootprint fp = raster::preprocess_gaussian(
          cam, g, i, sh_degree, near, tile_cap, rec + static_cast<std::size_t>(kRecStride) * i, &clamp_mask[i]);
      status[i] = static_cast<std::uint8_t>(fp.status);
      st.nonfinite += fp.status == ProjectStatus::kNonFinite;
      st.nearc += fp.status == ProjectStatus::kNear;
      st.degenerate += fp.status == ProjectStatus::kDegenerate;
      st.pole += fp.pole_clamped, st.capped += fp.capped;
      const TileRect& r = fp.rect;
      if (r.count() == 0) continue;
      rect[i] = r;
      ++st.visible;
      out->visible[i] = 1;
      out->radius_px[i] = fp.radius_px;
      out->radius_sphere_px[i] = fp.radius_sphere_px;
      out->latitude[i] = fp.latitude;
      for (int ty = r.ty0; ty < r.ty0 + r.nty; ++ty)
        for (int k = 0, tx = r.tx0; k < r.ntx; ++k, tx = tx + 1 == gx ? 0 : tx + 1) ++hist[ty * gx + tx];
    }
  });
}

// 2. Offsets: slots (Gaussian-major) and tile lists (tile-major, chunk order).
template <typename T>
void RasterEngine<T>::Impl::build_tile_lists() {
  slot_offset.resize(n + 1);
  slot_offset[0] = 0;
  for (std::size_t i = 0; i < n; ++i) slot_offset[i + 1] = slot_offset[i] + static_cast<std::uint64_t>(rect[i].count());
  const std::uint64_t total = slot_offset[n];
  if (total >= std::numeric_limits<std::uint32_t>::max())
    throw std::runtime_error("rasterizer: more than 2^32 tile entries; reduce the model or image size");
  tile_offset.assign(ntiles + 1, 0);
  {
    std::uint32_t sum = 0;
    for (int t = 0; t < ntiles; ++t) {
      tile_offset[t] = sum;
      for (std::size_t c = 0; c < nchunks; ++c) {
        const std::uint32_t h = chunk_hist[c * ntiles + t];
        chunk_hist[c * ntiles + t] = sum;  // becomes this chunk's write cursor in tile t
        sum += h;
      }
    }
    tile_offset[ntiles] = sum;
  }
  entry_key.resize(total), entry_gauss.resize(total), entry_slot.resize(total);
  tile_soa.resize(static_cast<std::size_t>(kRecStride) * std::max<std::uint64_t>(total, 1));
  pool.parallel_for(nchunks, [&](std::size_t c, int) {
    std::uint32_t* cursor = &chunk_hist[c * ntiles];
    const std::size_t i0 = c * kChunk, i1 = std::min(n, i0 + kChunk);
    for (std::size_t i = i0; i < i1; ++i) {
      const TileRect& r = rect[i];
      if (r.count() == 0) continue;
      const std::uint32_t key = depth_key(static_cast<float>(rec[static_cast<std::size_t>(kRecStride) * i + 9]));
      std::uint32_t slot = static_cast<std::uint32_t>(slot_offset[i]);
      for (int ty = r.ty0; ty < r.ty0 + r.nty; ++ty)
        for (int k = 0, tx = r.tx0; k < r.ntx; ++k, tx = tx + 1 == gx ? 0 : tx + 1) {
          const std::uint32_t pos = cursor[ty * gx + tx]++;
          entry_key[pos] = key, entry_gauss[pos] = static_cast<std::uint32_t>(i), entry_slot[pos] = slot++;
        }
    }
  });

}

// 3. Sort every tile by depth (stable: ties keep index order), then blend it.
template <typename T>
void RasterEngine<T>::Impl::sort_and_blend(RasterOutputT<T>* out) {
  const std::size_t npix = static_cast<std::size_t>(W) * H;
  out->rgb.resize(3 * npix), out->alpha.resize(npix), out->n_contrib.resize(npix);
  if (with_depth)
    out->depth.resize(npix);
  else
    out->depth.clear();
  if (with_median)
    out->median_depth.resize(npix);
  else
    out->median_depth.clear();
  if (with_depth_sq)
    out->depth_sq.resize(npix);
  else
    out->depth_sq.clear();
  last.resize(npix), final_T.resize(npix);
  tile_pairs.assign(ntiles, 0);
  tile_kernel_ms.assign(ntiles, 0.0);
  const T wrap_w = cam.erp ? T(W) : T(0);
  pool.parallel_for(static_cast<std::size_t>(ntiles), [&](std::size_t t, int thread) {
    Scratch& s = scratch[thread];
    const std::uint32_t b = tile_offset[t], e = tile_offset[t + 1];
    // .data() + b: the entry arrays are empty when no Gaussian is visible (&v[0] of an empty vector is UB).
    sort_tile(entry_key.data() + b, entry_gauss.data() + b, entry_slot.data() + b, e - b, &s.sort_tmp);
    const raster::TileList<T> L = gather(static_cast<int>(t), true);
    raster::TileForwardArgs<T> a;
    a.x0 = static_cast<int>(t % gx) * kTileSize, a.y0 = static_cast<int>(t / gx) * kTileSize;
    a.tw = std::min(kTileSize, W - a.x0), a.th = std::min(kTileSize, H - a.y0);
    a.stride = W;
    a.wrap_w = tile_wrap(L, a.x0, a.tw, wrap_w);
    for (int c = 0; c < 3; ++c) a.bg[c] = T(opt.background[c]);
    a.rgb = out->rgb.data(), a.alpha = out->alpha.data(), a.depth = with_depth ? out->depth.data() : nullptr;
    a.median_depth = with_median ? out->median_depth.data() : nullptr;
    a.depth_sq = with_depth_sq ? out->depth_sq.data() : nullptr;
    a.n_contrib = out->n_contrib.data(), a.last = last.data(), a.final_T = final_T.data();
    s.idx.resize(std::max<std::size_t>(1, raster::kBlendScratchPerEntry * static_cast<std::size_t>(e - b)));
    a.scratch = s.idx.data();
    a.pairs = 0;
    const Clock::time_point tk = Clock::now();
    if constexpr (std::is_same<T, float>::value) {
      if (kernel == BlendKernel::kAvx512)
        raster::blend_forward_avx512(L, &a);
      else if (kernel == BlendKernel::kAvx2)
        raster::blend_forward_avx2(L, &a);
      else
        raster::blend_forward_scalar(L, &a);
    } else {
      raster::blend_forward_scalar(L, &a);
    }
    tile_kernel_ms[t] = ms_since(tk);
    tile_pairs[t] = a.pairs;
  });
}

template <typename T>
void RasterEngine<T>::Impl::sum_stats(RasterOutputT<T>* out) const {
  RenderStats& st = out->stats;
  st = RenderStats{};
  for (const ChunkStats& c : cstats) {
    st.visible += c.visible, st.culled_near += c.nearc, st.culled_nonfinite += c.nonfinite;
    st.culled_degenerate += c.degenerate, st.pole_clamped += c.pole, st.tile_capped += c.capped;
  }
  for (std::uint64_t p : tile_pairs) st.pairs_evaluated += p;
}

template <typename T>
void RasterEngine<T>::Impl::backward(const GaussianSet<T>& g, const T* dL_drgb, const T* dL_dalpha, const T* dL_ddepth,
                                     const T* dL_ddepth_sq, RasterGradsT<T>* grads) {
  if (g.n != n) throw std::invalid_argument("rasterizer backward: model size differs from the last forward");
  if (cam.ref_erp_width > 0)
    throw std::logic_error("rasterizer backward: the last forward used RenderOptions::ref_erp_width (evaluation only)");
  if (!with_depth) dL_ddepth = nullptr;
  if (dL_ddepth_sq && !with_depth_sq)
    throw std::logic_error("rasterizer backward: a depth_sq gradient needs a forward with RenderOptions::render_depth_sq");
  const std::uint64_t total = slot_offset.empty() ? 0 : slot_offset[n];
  slot_grad.resize(total * raster::kNumGradSlots);
  const T wrap_w = cam.erp ? T(W) : T(0);
  Clock::time_point t0 = Clock::now();
  tile_kernel_ms.assign(ntiles, 0.0);
  tile_pairs.assign(ntiles, 0);

  // 1. Per tile: back-to-front replay, one gradient record per (tile, Gaussian) slot.
  pool.parallel_for(static_cast<std::size_t>(ntiles), [&](std::size_t t, int thread) {
    Scratch& s = scratch[thread];
    const std::uint32_t b = tile_offset[t], e = tile_offset[t + 1];
    const int m = static_cast<int>(e - b);
    if (m == 0) return;
    const raster::TileList<T> L = gather(static_cast<int>(t), false);
    s.grad.resize(static_cast<std::size_t>(raster::kNumGradSlots) * m);
    raster::TileBackwardArgs<T> a;
    a.x0 = static_cast<int>(t % gx) * kTileSize, a.y0 = static_cast<int>(t / gx) * kTileSize;
    a.tw = std::min(kTileSize, W - a.x0), a.th = std::min(kTileSize, H - a.y0);
    a.stride = W;
    a.wrap_w = tile_wrap(L, a.x0, a.tw, wrap_w);
    for (int c = 0; c < 3; ++c) a.bg[c] = T(opt.background[c]);
    a.dL_drgb = dL_drgb, a.dL_dalpha = dL_dalpha, a.dL_ddepth = dL_ddepth, a.dL_ddepth_sq = dL_ddepth_sq;
    a.last = last.data(), a.final_T = final_T.data();
    for (int k = 0; k < raster::kNumGradSlots; ++k) a.grad[k] = s.grad.data() + static_cast<std::size_t>(k) * m;
    const Clock::time_point tk = Clock::now();
    if constexpr (std::is_same<T, float>::value) {
      if (kernel == BlendKernel::kAvx512)
        raster::blend_backward_avx512(L, &a);
      else if (kernel == BlendKernel::kAvx2)
        raster::blend_backward_avx2(L, &a);
      else
        raster::blend_backward_scalar(L, &a);
    } else {
      raster::blend_backward_scalar(L, &a);
    }
    tile_kernel_ms[t] = ms_since(tk);
    tile_pairs[t] = a.pairs;
    for (int j = 0; j < m; ++j) {
      T* dst = &slot_grad[static_cast<std::size_t>(entry_slot[b + j]) * raster::kNumGradSlots];
      for (int k = 0; k < raster::kNumGradSlots; ++k) dst[k] = a.grad[k][j];
    }
  });

  times.replay_ms = ms_since(t0);
  times.kernel_bwd_thread_ms = 0;
  for (double x : tile_kernel_ms) times.kernel_bwd_thread_ms += x;
  for (std::uint64_t x : tile_pairs) times.pairs_bwd += x;
  t0 = Clock::now();
  // 2. Per Gaussian: reduce its slots in slot order, then the projection/SH/opacity chain.
  // Every entry is written below (zero for Gaussians that were not drawn).
  grads->mean.resize(3 * n), grads->log_scale.resize(3 * n), grads->quat.resize(4 * n);
  grads->opacity.resize(n), grads->sh.resize(static_cast<std::size_t>(kShFloats) * n), grads->mean2d_px.resize(2 * n);
  const std::size_t nchunks = (n + kChunk - 1) / kChunk;
  const T near = T(opt.near);
  // Pose gradient partial sums per chunk (double; summed in chunk order below): the world
  // mean gradients (-> translation) and the per-Gaussian camera-rotation gradients.
  chunk_pose.assign(nchunks, PoseSums{});
  pool.parallel_for(nchunks, [&](std::size_t c, int) {
    const std::size_t i0 = c * kChunk, i1 = std::min(n, i0 + kChunk);
    Projected<T> p;
    PoseSums& ps = chunk_pose[c];
    for (std::size_t i = i0; i < i1; ++i) {
      T* gsh = &grads->sh[static_cast<std::size_t>(kShFloats) * i];
      for (int k = 0; k < 3; ++k) grads->mean[3 * i + k] = T(0);
      if (rect[i].count() == 0) {
        for (int k = 0; k < 3; ++k) grads->log_scale[3 * i + k] = T(0);
        for (int k = 0; k < 4; ++k) grads->quat[4 * i + k] = T(0);
        grads->opacity[i] = T(0), grads->mean2d_px[2 * i] = T(0), grads->mean2d_px[2 * i + 1] = T(0);
        for (int k = 0; k < kShFloats; ++k) gsh[k] = T(0);
        continue;
      }
      for (int k = 3 * (sh_degree + 1) * (sh_degree + 1); k < kShFloats; ++k) gsh[k] = T(0);
      T acc[raster::kNumGradSlots] = {};
      for (std::uint64_t sl = slot_offset[i]; sl < slot_offset[i + 1]; ++sl) {
        const T* src = &slot_grad[sl * raster::kNumGradSlots];
        for (int k = 0; k < raster::kNumGradSlots; ++k) acc[k] += src[k];
      }
      raster::project_gaussian(cam, g.mean + 3 * i, g.log_scale + 3 * i, g.quat + 4 * i, near, &p, false);
      const T dL_duv[2] = {acc[raster::kGu], acc[raster::kGv]};
      const T dL_dconic[3] = {acc[raster::kGa], acc[raster::kGb], acc[raster::kGc]};
      grads->mean2d_px[2 * i] = dL_duv[0], grads->mean2d_px[2 * i + 1] = dL_duv[1];
      T* dm = &grads->mean[3 * i];
      T dL_dphi[3];
      raster::project_gaussian_vjp(cam, p, dL_duv, dL_dconic, acc[raster::kGdepth], dm, &grads->log_scale[3 * i],
                                   &grads->quat[4 * i], dL_dphi);
      // Opacity: alpha_o = sigmoid(logit).
      const T o = rec[static_cast<std::size_t>(kRecStride) * i + 5];
      grads->opacity[i] = acc[raster::kGop] * o * (T(1) - o);
      // Colour -> SH (and the view direction -> mean).
      T dir[3];
      for (int k = 0; k < 3; ++k) dir[k] = (g.mean[3 * i + k] - cam.centre[k]) / p.r;
      const T dL_drgb_g[3] = {acc[raster::kGr], acc[raster::kGg], acc[raster::kGbl]};
      raster::sh_to_color_vjp<T>(sh_degree, g.sh + static_cast<std::size_t>(kShFloats) * i, dir, p.r, clamp_mask[i],
                                 dL_drgb_g, &grads->sh[static_cast<std::size_t>(kShFloats) * i], dm);
      for (int k = 0; k < 3; ++k) ps.dmean[k] += double(dm[k]), ps.dphi[k] += double(dL_dphi[k]);
    }
  });
  reduce_pose(grads);
  times.reduce_ms = ms_since(t0);
}

template <typename T>
RasterEngine<T>::RasterEngine() : impl_(new Impl) {}
template <typename T>
RasterEngine<T>::~RasterEngine() = default;

template <typename T>
void RasterEngine<T>::forward(const GaussianSet<T>& g, const CameraParams<T>& cam, const RenderOptions& options,
                              RasterOutputT<T>* out) {
  impl_->forward(g, cam, options, out);
}

template <typename T>
void RasterEngine<T>::backward(const GaussianSet<T>& g, const T* dL_drgb, const T* dL_dalpha, const T* dL_ddepth,
                               RasterGradsT<T>* grads, const T* dL_ddepth_sq) {
  impl_->backward(g, dL_drgb, dL_dalpha, dL_ddepth, dL_ddepth_sq, grads);
}

template <typename T>
const StageTimes& RasterEngine<T>::stage_times() const {
  return impl_->times;
}

template <typename T>
void RasterEngine<T>::set_profiling(bool on) {
  Clock::enabled = on;
}

template <typename T>
BlendKernel RasterEngine<T>::kernel_used() const {
  return impl_->kernel;
}

template class RasterEngine<float>;
template class RasterEngine<double>;

}  // namespace odgs::splat
