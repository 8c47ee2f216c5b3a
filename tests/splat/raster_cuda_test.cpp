// The CUDA backend (issue 15) against the CPU backend.
//  * RasterCudaProgram.*: the CUDA backend's program (splat/src/raster/raster_device_pipeline.h)
//    run serially on the CPU ("cuda-emulated"), on every machine: same projection, binning,
//    sort order and blend as the CPU engine, so its images equal the scalar CPU kernel's
//    bit for bit and its gradients agree to float rounding (another summation order).
//  * RasterCudaDevice.*: the same comparisons on the GPU; skipped, with the reason printed,
//    when the backend is not built or no CUDA device answers.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <limits>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include "odgs/capture/camera_model.h"
#include "odgs/capture/error.h"
#include "odgs/splat/dataset.h"
#include "odgs/splat/init.h"
#include "odgs/splat/ply.h"
#include "odgs/splat/rasterizer.h"
#include "odgs/splat/trainer.h"
#include "odgs/synth/synth.h"
#include "raster_test_util.h"

namespace odgs::splat {
namespace {

using testing::Params;

// max |a - b| / max |b| (0 for two empty or all-zero buffers).
template <typename A, typename B>
double rel_diff(const std::vector<A>& a, const std::vector<B>& b) {
  EXPECT_EQ(a.size(), b.size());
  double d = 0, m = 0;
  for (std::size_t i = 0; i < std::min(a.size(), b.size()); ++i) {
    d = std::max(d, std::abs(double(a[i]) - double(b[i])));
    m = std::max(m, std::abs(double(b[i])));
  }
  return m > 0 ? d / m : d;
}

// A box room around the camera (walls across the seam, floor and ceiling at the poles),
// SH degree 3, plus the hard cases: a Gaussian around the camera centre, non-finite and
// degenerate parameters, a zero quaternion, one straddling the seam, one on the nadir.
GaussianModel hard_room(std::size_t n, std::uint64_t seed) {
  Params<float> p = testing::room_params<float>(n, seed, 3, 1.0);
  const std::size_t extra = 6, base = p.size();
  Params<float> q;
  q.resize(base + extra);
  q.sh_degree = 3;
  std::copy(p.mean.begin(), p.mean.end(), q.mean.begin());
  std::copy(p.log_scale.begin(), p.log_scale.end(), q.log_scale.begin());
  std::copy(p.quat.begin(), p.quat.end(), q.quat.begin());
  std::copy(p.opacity.begin(), p.opacity.end(), q.opacity.begin());
  std::copy(p.sh.begin(), p.sh.end(), q.sh.begin());
  for (std::size_t i = base; i < base + extra; ++i) {
    q.quat[4 * i] = 1.0f, q.opacity[i] = 2.0f, q.sh[kShFloats * i] = 0.5f;
    for (int k = 0; k < 3; ++k) q.log_scale[3 * i + k] = std::log(0.3f);
  }
  // base: at the camera centre (culled), base+1: NaN mean, base+2: zero scale axis,
  // base+3: zero quaternion, base+4: behind the camera across the seam, base+5: nadir.
  q.mean[3 * (base + 1)] = std::nanf("");
  q.log_scale[3 * (base + 2)] = -std::numeric_limits<float>::infinity();
  for (int k = 0; k < 4; ++k) q.quat[4 * (base + 3) + k] = 0.0f;
  q.mean[3 * (base + 4) + 2] = -2.0f;
  q.mean[3 * (base + 5) + 1] = 1.2f;
  return q.to_model();
}

struct CameraAt {
  std::unique_ptr<CameraModel> camera;
  Pose pose;
};

std::vector<CameraAt> views(int erp_width, int pinhole_size) {
  std::vector<CameraAt> v;
  v.push_back({std::make_unique<Equirectangular>(erp_width, erp_width / 2), Pose()});
  v.push_back({std::make_unique<Equirectangular>(erp_width, erp_width / 2), testing::random_pose(7)});
  const double f = 0.5 * pinhole_size;  // 90-degree view
  v.push_back({std::make_unique<Pinhole>(f, f, 0.5 * pinhole_size, 0.5 * pinhole_size, pinhole_size, pinhole_size),
               testing::random_pose(11)});
  return v;
}

RenderOptions all_outputs() {
  RenderOptions o;
  o.threads = 1;
  o.kernel = BlendKernel::kScalar;
  o.render_depth = true;
  o.render_median_depth = true;
  o.render_depth_sq = true;
  o.background = {0.2f, 0.1f, 0.3f};
  return o;
}

// Image gradients of a random loss (fixed seed) for every output.
struct LossGrads {
  std::vector<float> rgb, alpha, depth, depth_sq;
  ImageGradients view() const {
    ImageGradients g;
    g.dL_drgb = rgb.data(), g.dL_dalpha = alpha.data(), g.dL_ddepth = depth.data(), g.dL_ddepth_sq = depth_sq.data();
    return g;
  }
};
LossGrads random_loss(std::size_t npix, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<float> U(-1.0f, 1.0f);
  LossGrads g;
  for (auto* v : {&g.rgb, &g.alpha, &g.depth, &g.depth_sq}) v->resize(v == &g.rgb ? 3 * npix : npix);
  for (auto* v : {&g.rgb, &g.alpha, &g.depth, &g.depth_sq})
    for (float& x : *v) x = U(rng) * (v == &g.depth_sq ? 0.01f : 1.0f);
  return g;
}

// ||a - b|| / ||b|| (0 for two empty or all-zero buffers).
template <typename A, typename B>
double rel_l2(const std::vector<A>& a, const std::vector<B>& b) {
  EXPECT_EQ(a.size(), b.size());
  double d = 0, m = 0;
  for (std::size_t i = 0; i < std::min(a.size(), b.size()); ++i) {
    const double e = double(a[i]) - double(b[i]);
    d += e * e, m += double(b[i]) * double(b[i]);
  }
  return m > 0 ? std::sqrt(d / m) : std::sqrt(d);
}

// Share of entries differing by more than `tol` x max |b|.
template <typename A, typename B>
double share_off(const std::vector<A>& a, const std::vector<B>& b, double tol) {
  double m = 0;
  for (const auto& x : b) m = std::max(m, std::abs(double(x)));
  std::size_t off = 0;
  for (std::size_t i = 0; i < std::min(a.size(), b.size()); ++i) off += std::abs(double(a[i]) - double(b[i])) > tol * std::max(m, 1e-30);
  return a.empty() ? 0.0 : double(off) / double(a.size());
}

struct Tolerances {
  double image;      // inexact: a pixel is "off" when its colour / alpha / depth differs by more than this x the buffer's max
  double gradient;   // exact: max |difference| / max |entry| of every gradient buffer; inexact: ||difference|| / ||buffer||
  bool exact_image;  // images bit-identical (the emulation); otherwise compared as on a GPU, below
};
// On a GPU the maths rounds differently (nvcc fuses multiply-adds, expf is not glibc's exp),
// which can move a blend threshold (power -4.5, alpha 1/255, transmittance 1e-4, the median's
// 0.5) at a few pixels by a whole entry and a Gaussian's visibility at a tile edge: the
// inexact comparison allows 0.1 % of pixels off and 0.1 % of visibility flags different, and
// compares gradients by their norm.
constexpr double kShareOffAllowed = 1e-3;

void compare(Rasterizer& ref, Rasterizer& dev, const GaussianModel& model, const CameraAt& view, const Tolerances& tol,
             const RenderOptions& opt = all_outputs()) {
  RenderOutput a, b;
  ref.forward(model, *view.camera, view.pose, opt, &a);
  dev.forward(model, *view.camera, view.pose, opt, &b);
  const std::string where = view.camera->describe();
  ASSERT_EQ(a.width, b.width);
  ASSERT_GT(a.stats.visible, 100u) << where;
  if (tol.exact_image) {
    EXPECT_EQ(b.stats.visible, a.stats.visible) << where;
    EXPECT_EQ(b.stats.culled_near, a.stats.culled_near) << where;
    EXPECT_EQ(b.stats.culled_nonfinite, a.stats.culled_nonfinite) << where;
    EXPECT_EQ(b.stats.pole_clamped, a.stats.pole_clamped) << where;
    EXPECT_EQ(b.visible, a.visible) << where;
    EXPECT_EQ(b.rgb, a.rgb) << where;
    EXPECT_EQ(b.alpha, a.alpha) << where;
    EXPECT_EQ(b.depth, a.depth) << where;
    EXPECT_EQ(b.median_depth, a.median_depth) << where;
    EXPECT_EQ(b.depth_sq, a.depth_sq) << where;
    EXPECT_EQ(b.n_contrib, a.n_contrib) << where;
    EXPECT_EQ(b.stats.pairs_evaluated, a.stats.pairs_evaluated) << where;
    EXPECT_EQ(b.radius_px, a.radius_px) << where;
    EXPECT_EQ(b.latitude, a.latitude) << where;
  } else {
    EXPECT_EQ(b.stats.culled_nonfinite, a.stats.culled_nonfinite) << where;
    EXPECT_LE(share_off(b.visible, a.visible, 0.5), kShareOffAllowed) << where << " visibility";
    EXPECT_NEAR(double(b.stats.visible), double(a.stats.visible), kShareOffAllowed * a.stats.visible + 1) << where;
    EXPECT_LE(share_off(b.rgb, a.rgb, tol.image), kShareOffAllowed) << where << " rgb";
    EXPECT_LE(share_off(b.alpha, a.alpha, tol.image), kShareOffAllowed) << where << " alpha";
    EXPECT_LE(share_off(b.depth, a.depth, tol.image), kShareOffAllowed) << where << " depth";
    EXPECT_LE(share_off(b.depth_sq, a.depth_sq, tol.image), kShareOffAllowed) << where << " depth_sq";
    EXPECT_LE(share_off(b.median_depth, a.median_depth, tol.image), kShareOffAllowed) << where << " median depth";
    std::printf("[ info ] %s: pixels off rgb %.2e alpha %.2e depth %.2e median %.2e; rgb rel L2 %.2e\n", where.c_str(),
                share_off(b.rgb, a.rgb, tol.image), share_off(b.alpha, a.alpha, tol.image),
                share_off(b.depth, a.depth, tol.image), share_off(b.median_depth, a.median_depth, tol.image),
                rel_l2(b.rgb, a.rgb));
  }
  const LossGrads loss = random_loss(static_cast<std::size_t>(a.width) * a.height, 99);
  GaussianGradients ga, gb;
  ref.backward(model, loss.view(), &ga);
  dev.backward(model, loss.view(), &gb);
  const char* names[] = {"mean", "log_scale", "quat", "opacity", "sh", "mean2d_px"};
  const std::vector<float>* A[] = {&ga.mean, &ga.log_scale, &ga.quat, &ga.opacity, &ga.sh, &ga.mean2d_px};
  const std::vector<float>* B[] = {&gb.mean, &gb.log_scale, &gb.quat, &gb.opacity, &gb.sh, &gb.mean2d_px};
  for (int k = 0; k < 6; ++k) {
    const double d = tol.exact_image ? rel_diff(*B[k], *A[k]) : rel_l2(*B[k], *A[k]);
    EXPECT_LE(d, tol.gradient) << where << " " << names[k];
    if (!tol.exact_image) std::printf("[ info ] %s: %s gradient rel L2 %.2e\n", where.c_str(), names[k], d);
    bool nonzero = false;
    for (float x : *A[k]) nonzero |= x != 0.0f;
    EXPECT_TRUE(nonzero) << where << " " << names[k] << " is all zero: the comparison would be empty";
  }
  double pd = 0, pm = 0;
  for (int k = 0; k < 6; ++k) pd = std::max(pd, std::abs(gb.pose[k] - ga.pose[k])), pm = std::max(pm, std::abs(ga.pose[k]));
  // The pose gradient sums every Gaussian's terms, which cancel: a pixel's flip weighs more.
  EXPECT_LE(pd / pm, tol.exact_image ? tol.gradient : 10 * tol.gradient) << where << " pose";
  if (!tol.exact_image) std::printf("[ info ] %s: pose gradient rel %.2e\n", where.c_str(), pd / pm);
}

// ---------------------------------------------------------------------------------------
TEST(RasterCudaProgram, ImagesEqualTheScalarCpuKernelAndGradientsAgree) {
  const GaussianModel model = hard_room(3000, 5);
  auto cpu = make_cpu_rasterizer();
  auto emu = make_emulated_cuda_rasterizer();
  EXPECT_EQ(emu->name(), "cuda-emulated");
  for (const CameraAt& v : views(128, 64)) compare(*cpu, *emu, model, v, Tolerances{0, 2e-5, true});
}

// The fixed-order backward (RenderOptions::deterministic_backward: per-tile tree sums, then
// each Gaussian's tiles in order) against the CPU kernel's serial sums.
TEST(RasterCudaProgram, FixedOrderBackwardAgreesWithTheCpuKernel) {
  const GaussianModel model = hard_room(3000, 5);
  auto cpu = make_cpu_rasterizer();
  auto emu = make_emulated_cuda_rasterizer();
  RenderOptions o = all_outputs();
  o.deterministic_backward = true;
  for (const CameraAt& v : views(128, 64)) compare(*cpu, *emu, model, v, Tolerances{0, 2e-5, true}, o);
}

// One tile holding 1500 faint, overlapping Gaussians: the tile programs stage its entries in
// several batches (256 in the forward and the atomic backward, 4 in the fixed-order one) and
// its pixels stop partway through a batch (transmittance below 1e-4 after about 450
// entries). Images bit for bit, gradients to float rounding, both backward modes.
TEST(RasterCudaProgram, ATileOfThousandsOfEntriesCrossesItsBatches) {
  const std::size_t n = 1500;
  Params<float> p;
  p.resize(n);
  p.sh_degree = 0;
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<float> U(-1.0f, 1.0f);
  for (std::size_t i = 0; i < n; ++i) {
    // In front of the camera (+z, the ERP centre), 2..4 m away, spread over a few pixels.
    p.mean[3 * i] = 0.02f * U(rng), p.mean[3 * i + 1] = 0.02f * U(rng), p.mean[3 * i + 2] = 3.0f + U(rng);
    for (int k = 0; k < 3; ++k) p.log_scale[3 * i + k] = std::log(0.05f + 0.02f * U(rng));
    p.quat[4 * i] = 1.0f, p.quat[4 * i + 1] = 0.3f * U(rng);
    p.opacity[i] = std::log(0.03f / 0.97f) + 0.5f * U(rng);  // logit: alpha about 0.02-0.05
    for (int c = 0; c < 3; ++c) p.sh[kShFloats * i + c] = U(rng);
  }
  const GaussianModel model = p.to_model();
  const Equirectangular cam(128, 64);
  auto cpu = make_cpu_rasterizer();
  RenderOutput a;
  cpu->forward(model, cam, Pose(), all_outputs(), &a);
  int most = 0;
  for (int c : a.n_contrib) most = std::max(most, c);
  std::printf("[ info ] up to %d of %zu entries blended at a pixel\n", most, n);
  ASSERT_GT(most, 300) << "the scene should blend more than one batch of entries at a pixel";
  ASSERT_LT(most, 1400) << "the scene should stop its pixels before the tile's last entry";
  for (bool fixed_order : {false, true}) {
    auto emu = make_emulated_cuda_rasterizer();
    RenderOptions o = all_outputs();
    o.deterministic_backward = fixed_order;
    CameraAt v{std::make_unique<Equirectangular>(128, 64), Pose()};
    SCOPED_TRACE(fixed_order ? "fixed order" : "atomics");
    compare(*cpu, *emu, model, v, Tolerances{0, 2e-5, true}, o);
  }
}

// keep_resident: the model goes to the device once; later forwards of it do not copy it
// (shown by changing it behind the promise: the render stays the old one), a forward of
// another model in between puts that one there, and the resident one comes back.
TEST(RasterCudaProgram, AResidentModelIsUploadedOnce) {
  GaussianModel a = hard_room(800, 3);
  const GaussianModel b = hard_room(900, 4);
  const Equirectangular cam(64, 32);
  RenderOptions o;
  o.kernel = BlendKernel::kScalar;
  auto cpu = make_cpu_rasterizer();
  auto emu = make_emulated_cuda_rasterizer();
  RenderOutput ref_a, ref_b, out;
  cpu->forward(a, cam, Pose(), o, &ref_a);
  cpu->forward(b, cam, Pose(), o, &ref_b);
  emu->keep_resident(&a);
  emu->forward(a, cam, Pose(), o, &out);
  EXPECT_EQ(out.rgb, ref_a.rgb);
  const GaussianModel a_before = a;
  for (float& x : a.sh) x = -x;  // breaks the promise: the device keeps the old colours
  emu->forward(a, cam, Pose(), o, &out);
  EXPECT_EQ(out.rgb, ref_a.rgb) << "the resident model was uploaded again";
  emu->forward(b, cam, Pose(), o, &out);  // another model: uploaded
  EXPECT_EQ(out.rgb, ref_b.rgb);
  emu->forward(a, cam, Pose(), o, &out);  // the resident one again: uploaded again (b was there)
  RenderOutput ref_changed;
  cpu->forward(a, cam, Pose(), o, &ref_changed);
  EXPECT_EQ(out.rgb, ref_changed.rgb);
  EXPECT_NE(out.rgb, ref_a.rgb);
  emu->keep_resident(nullptr);
  a = a_before;
  emu->forward(a, cam, Pose(), o, &out);  // not resident any more: every forward uploads
  EXPECT_EQ(out.rgb, ref_a.rgb);
}

TEST(RasterCudaProgram, ARenderWithoutDepthOutputsAndAnEmptyModel) {
  auto cpu = make_cpu_rasterizer();
  auto emu = make_emulated_cuda_rasterizer();
  RenderOptions o;
  o.kernel = BlendKernel::kScalar;
  o.render_depth = false;
  RenderOutput a, b;
  const Equirectangular cam(64, 32);
  GaussianModel empty;
  emu->forward(empty, cam, Pose(), o, &b);
  EXPECT_EQ(b.rgb.size(), 3u * 64 * 32);
  EXPECT_TRUE(b.depth.empty());
  for (float x : b.alpha) ASSERT_EQ(x, 0.0f);
  const GaussianModel model = hard_room(500, 3);
  cpu->forward(model, cam, Pose(), o, &a);
  emu->forward(model, cam, Pose(), o, &b);
  EXPECT_EQ(b.rgb, a.rgb);
  EXPECT_TRUE(b.depth.empty() && b.median_depth.empty() && b.depth_sq.empty());
  // A backward for another model size is refused, as on the CPU.
  GaussianGradients g;
  std::vector<float> dL(3 * 64 * 32, 1.0f);
  ImageGradients ig;
  ig.dL_drgb = dL.data();
  EXPECT_THROW(emu->backward(hard_room(10, 1), ig, &g), std::invalid_argument);
}

TEST(RasterCudaProgram, FactoryNamesAndTheMissingDevice) {
  const std::vector<std::string> names = rasterizer_backends();
  EXPECT_NE(std::find(names.begin(), names.end(), "cuda-emulated"), names.end());
  EXPECT_EQ(make_rasterizer("cuda-emulated")->name(), "cuda-emulated");
  std::string device;
  const std::string why = cuda_unavailable_reason(&device);
  if (!why.empty()) {
    std::printf("[ info ] no usable CUDA device: %s\n", why.c_str());
    try {
      make_rasterizer("cuda");
      FAIL() << "'cuda' without a device gave a rasterizer";
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find(why), std::string::npos) << e.what();
    }
    EXPECT_EQ(make_rasterizer("auto")->name().rfind("cpu", 0), 0u);
  } else {
    EXPECT_EQ(make_rasterizer("auto")->name().rfind("cuda", 0), 0u);
  }
}

// ---------------------------------------------------------------------------------------
// True when the device tests must skip: no usable CUDA backend, unless ODGS_REQUIRE_CUDA is
// set (tools/cuda_device_check.sh run: on the GPU machine a skip would hide a broken backend).
bool skip_without_cuda() {
  const std::string why = cuda_unavailable_reason();
  if (why.empty()) return false;
  if (std::getenv("ODGS_REQUIRE_CUDA")) {
    ADD_FAILURE() << "ODGS_REQUIRE_CUDA is set but the CUDA backend is not usable: " << why;
    return false;
  }
  return true;
}

// On the GPU: 100k Gaussians, ERP 512x256 and a 256x256 pinhole. Images to 1e-4 of each
// buffer's largest value at all but 0.1 % of the pixels; every gradient buffer to 1e-3 of its
// norm (atomics sum in another order; device exp / sqrt / fused multiply-adds differ from the
// host's in the last bits, see compare()).
TEST(RasterCudaDevice, MatchesTheCpuBackendOnRealisticScenes) {
  if (skip_without_cuda()) GTEST_SKIP() << "CUDA backend not usable here: " << cuda_unavailable_reason();
  const GaussianModel model = hard_room(100000, 17);
  auto cpu = make_cpu_rasterizer();
  auto gpu = make_rasterizer("cuda");
  std::printf("[ info ] %s against %s\n", gpu->name().c_str(), cpu->name().c_str());
  for (const CameraAt& v : views(512, 256)) compare(*cpu, *gpu, model, v, Tolerances{1e-4, 1e-3, false});
}

// On the GPU, a window (RenderOptions::window, what a view through an ERP render uses): its
// tiles render exactly as in the GPU's whole image (the forward has no atomics), the rest is
// the background with alpha 0, and the whole image still matches the CPU backend's.
TEST(RasterCudaDevice, AWindowRendersItsTilesAsTheWholeImage) {
  if (skip_without_cuda()) GTEST_SKIP() << "CUDA backend not usable here: " << cuda_unavailable_reason();
  const GaussianModel model = hard_room(100000, 23);
  auto gpu = make_rasterizer("cuda");
  const Equirectangular erp(1024, 512);
  RenderOptions o = all_outputs();
  RenderOutput whole, part;
  gpu->forward(model, erp, testing::random_pose(7), o, &whole);
  o.window = {300, 100, 700, 420};  // off the tile grid: tiles 18..43 x 6..26
  gpu->forward(model, erp, testing::random_pose(7), o, &part);
  ASSERT_EQ(part.rgb.size(), whole.rgb.size());
  std::size_t inside = 0;
  for (int y = 0; y < 512; ++y)
    for (int x = 0; x < 1024; ++x) {
      const std::size_t k = static_cast<std::size_t>(y) * 1024 + x;
      const bool in = x >= 288 && x < 704 && y >= 96 && y < 432;
      inside += in;
      ASSERT_EQ(part.alpha[k], in ? whole.alpha[k] : 0.0f) << x << "," << y;
      ASSERT_EQ(part.rgb[3 * k], in ? whole.rgb[3 * k] : o.background[0]) << x << "," << y;
      ASSERT_EQ(part.median_depth[k], in ? whole.median_depth[k] : 0.0f) << x << "," << y;
    }
  EXPECT_EQ(inside, 416u * 336u);
  EXPECT_LT(part.stats.pairs_evaluated, whole.stats.pairs_evaluated);
}

// On the GPU, the fixed-order backward: the same gradients bit for bit on every run (the
// atomics' order varies), and as close to the CPU's as the atomics.
TEST(RasterCudaDevice, FixedOrderBackwardIsTheSameEveryRun) {
  if (skip_without_cuda()) GTEST_SKIP() << "CUDA backend not usable here: " << cuda_unavailable_reason();
  const GaussianModel model = hard_room(100000, 17);
  auto cpu = make_cpu_rasterizer();
  auto gpu = make_rasterizer("cuda");
  RenderOptions o = all_outputs();
  o.deterministic_backward = true;
  const std::vector<CameraAt> vs = views(512, 256);
  for (const CameraAt& v : vs) compare(*cpu, *gpu, model, v, Tolerances{1e-4, 1e-3, false}, o);
  const CameraAt& v = vs[1];
  RenderOutput out;
  GaussianGradients g[2];
  for (int run = 0; run < 2; ++run) {
    gpu->forward(model, *v.camera, v.pose, o, &out);
    const LossGrads loss = random_loss(static_cast<std::size_t>(out.width) * out.height, 5);
    gpu->backward(model, loss.view(), &g[run]);
  }
  EXPECT_EQ(g[0].mean, g[1].mean);
  EXPECT_EQ(g[0].log_scale, g[1].log_scale);
  EXPECT_EQ(g[0].quat, g[1].quat);
  EXPECT_EQ(g[0].opacity, g[1].opacity);
  EXPECT_EQ(g[0].sh, g[1].sh);
  EXPECT_EQ(g[0].mean2d_px, g[1].mean2d_px);
  for (int k = 0; k < 6; ++k) EXPECT_EQ(g[0].pose[k], g[1].pose[k]);
}

// ---------------------------------------------------------------------------------------
// A short training run on a generated scene (64x32 ERP frames rendered in memory: 14 train,
// 3 held out; 150 iterations, densification on): held-out PSNR of `backend`.
double trained_psnr(const std::string& backend) {
  odgs::synth::SynthOptions so;
  so.width = 64, so.num_frames = 17, so.trajectory = "roam";
  const auto scene = odgs::synth::make_scene(so);
  const std::vector<Pose> poses = odgs::synth::make_trajectory(so, *scene);
  const auto camera = std::make_shared<Equirectangular>(64, 32);
  std::vector<View> train, test;
  for (std::size_t i = 0; i < poses.size(); ++i) {
    cv::Mat bgr;
    odgs::synth::render_erp(*scene, poses[i], 64, 2, 2, &bgr, nullptr);
    View v;
    v.name = std::to_string(i) + ".png", v.camera = camera, v.T_wc = poses[i], v.rgb = bgr8_to_rgb(bgr);
    v.frame = static_cast<int>(i);
    (i % 8 == 0 ? test : train).push_back(std::move(v));
  }
  std::vector<Eigen::Vector3d> pts;
  std::vector<Eigen::Vector3f> rgb;
  scene->sample_surface(1500, 3, &pts, &rgb);
  PointCloud pc;
  for (std::size_t i = 0; i < pts.size(); ++i) pc.xyz.push_back(pts[i].cast<float>()), pc.rgb.push_back(rgb[i]);
  TrainerOptions o;
  o.render.threads = 2;
  o.reference_iterations = 30000;
  Trainer t(o, make_rasterizer(backend));
  for (const auto& v : train) t.add_view(v);
  t.set_model(init_from_points(pc, InitOptions{}));
  const long long iterations = 150;
  t.set_schedule_length(iterations);
  for (long long i = 0; i < iterations; ++i) t.step();
  return t.evaluate(test, CameraMode::kErp, 0).psnr;
}

// Measured (2026-12-24): CPU 18.651 dB, the emulated program 18.655 dB (its gradients sum in
// another order, so the runs part in the last bits and stay within a few 0.001 dB).
TEST(RasterCudaProgram, TrainsToTheCpuBackendsHeldOutPsnr) {
  const double cpu = trained_psnr("cpu");
  EXPECT_GT(cpu, 17.0);  // the run trains (about 11 dB at the start)
  const double emu = trained_psnr("cuda-emulated");
  std::printf("[ info ] held-out PSNR after 150 iterations: cpu %.3f dB, cuda-emulated %.3f dB\n", cpu, emu);
  EXPECT_NEAR(emu, cpu, 0.1);
}

TEST(RasterCudaDevice, TrainsToTheCpuBackendsHeldOutPsnr) {
  if (skip_without_cuda()) GTEST_SKIP() << "CUDA backend not usable here: " << cuda_unavailable_reason();
  EXPECT_NEAR(trained_psnr("cuda"), trained_psnr("cpu"), 0.1);
}

}  // namespace
}  // namespace odgs::splat
