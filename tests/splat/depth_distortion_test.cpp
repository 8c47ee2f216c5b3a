// Depth-distortion regulariser (depth_distortion.h): the per-pixel value and its partial
// derivatives, the rasterizer's second depth moment (forward: a closed-form two-layer case;
// backward: whole-image central finite differences in double of every parameter family
// through the regulariser; the SIMD kernels against the scalar one) and the trainer term.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <random>
#include <vector>

#include "odgs/splat/depth_distortion.h"
#include "odgs/splat/rasterizer.h"
#include "raster_test_util.h"

namespace odgs::splat {
namespace {

using testing::Params;

TEST(DepthDistortion, PixelGradientMatchesFiniteDifferences) {
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> U(0.0, 1.0);
  for (int trial = 0; trial < 200; ++trial) {
    // Two depths r1 < r2 with weights w1 + w2 = A: a valid (A, M1, M2), A M2 >= M1^2.
    const double w1 = 0.05 + 0.5 * U(rng), w2 = 0.05 + 0.4 * U(rng), r1 = 0.5 + 5 * U(rng), r2 = r1 * (1 + U(rng));
    const double x[3] = {w1 + w2, w1 * r1 + w2 * r2, w1 * r1 * r1 + w2 * r2 * r2};
    double g[3];
    const double l = depth_distortion_pixel(x[0], x[1], x[2], &g[0], &g[1], &g[2]);
    // Closed form: A^2 sigma^2 / mu^2 with sigma^2 = w1 w2 (r2 - r1)^2 / A^2, mu = M1 / A.
    const double mu = x[1] / x[0], var = w1 * w2 * (r2 - r1) * (r2 - r1) / (x[0] * x[0]);
    EXPECT_NEAR(l, x[0] * x[0] * var / (mu * mu), 1e-9 * (1 + l));
    for (int k = 0; k < 3; ++k) {
      double xp[3] = {x[0], x[1], x[2]}, xm[3] = {x[0], x[1], x[2]}, d[3];
      const double h = 1e-6 * std::max(1.0, std::abs(x[k]));
      xp[k] += h, xm[k] -= h;
      const double fd = (depth_distortion_pixel(xp[0], xp[1], xp[2], &d[0], &d[1], &d[2]) -
                         depth_distortion_pixel(xm[0], xm[1], xm[2], &d[0], &d[1], &d[2])) /
                        (2 * h);
      EXPECT_NEAR(g[k], fd, 1e-6 * (1 + std::abs(fd))) << "trial " << trial << " input " << k;
    }
  }
  // One surface: no distortion; scale free: the same layers in other units pay the same.
  double g[3];
  EXPECT_NEAR(depth_distortion_pixel(0.9, 0.9 * 3.0, 0.9 * 9.0, &g[0], &g[1], &g[2]), 0.0, 1e-12);
  const double a = depth_distortion_pixel(0.8, 0.3 * 2 + 0.5 * 3, 0.3 * 4 + 0.5 * 9, &g[0], &g[1], &g[2]);
  const double b = depth_distortion_pixel(0.8, 10 * (0.3 * 2 + 0.5 * 3), 100 * (0.3 * 4 + 0.5 * 9), &g[0], &g[1], &g[2]);
  EXPECT_GT(a, 0.01);
  EXPECT_NEAR(a, b, 1e-12);
  // Rays without a surface are skipped.
  EXPECT_EQ(depth_distortion_pixel(0.005, 0.01, 0.02, &g[0], &g[1], &g[2]), 0.0);
  EXPECT_EQ(g[0] + g[1] + g[2], 0.0);
}

// Two large Gaussians on the optical axis of a pinhole camera at 2 m and 3 m: at the centre
// pixel w1 = alpha1, w2 = (1 - alpha1) alpha2 and depth_sq = w1 r1^2 + w2 r2^2 exactly.
TEST(DepthDistortion, SecondMomentOfTwoLayers) {
  Params<double> p;
  p.resize(2);
  const double r[2] = {2.0, 3.0}, logit[2] = {0.4, 1.2};
  for (int i = 0; i < 2; ++i) {
    p.mean[3 * i + 2] = r[i];
    for (int k = 0; k < 3; ++k) p.log_scale[3 * i + k] = std::log(0.5);
    p.quat[4 * i] = 1.0;
    p.opacity[i] = logit[i];
  }
  const Pinhole cam = Pinhole::from_fov(1.0, 31, 31);
  RasterEngine<double> engine;
  RasterOutputT<double> out;
  RenderOptions opt;
  opt.render_depth_sq = true;
  engine.forward(p.view(), make_camera_params<double>(cam, Pose()), opt, &out);
  ASSERT_EQ(out.depth_sq.size(), out.depth.size());
  const std::size_t c = 15 * 31 + 15;
  // Alpha at the centre pixel: opacity x exp(-0.5 d^2 / s^2) with the pixel centre on axis.
  const double a1 = 1.0 / (1.0 + std::exp(-logit[0])), o2 = 1.0 / (1.0 + std::exp(-logit[1]));
  const double w1 = a1, w2 = (1 - a1) * o2;
  EXPECT_NEAR(out.alpha[c], w1 + w2, 1e-3);
  EXPECT_NEAR(out.depth[c], w1 * r[0] + w2 * r[1], 5e-3);
  EXPECT_NEAR(out.depth_sq[c], w1 * r[0] * r[0] + w2 * r[1] * r[1], 1e-2);
  // What the regulariser sees: A M2 - M1^2 = w1 w2 (r2 - r1)^2.
  const double A = out.alpha[c], M1 = out.depth[c], M2 = out.depth_sq[c];
  EXPECT_NEAR(A * M2 - M1 * M1, w1 * w2 * (r[1] - r[0]) * (r[1] - r[0]), 1e-2);
  // Without the option the buffer is empty, and a depth_sq gradient is refused.
  opt.render_depth_sq = false;
  engine.forward(p.view(), make_camera_params<double>(cam, Pose()), opt, &out);
  EXPECT_TRUE(out.depth_sq.empty());
  std::vector<double> g(out.alpha.size(), 1.0);
  RasterGradsT<double> grads;
  EXPECT_THROW(engine.backward(p.view(), nullptr, nullptr, nullptr, &grads, g.data()), std::logic_error);
  opt.render_depth = false;
  opt.render_depth_sq = true;
  EXPECT_THROW(opt.check(), std::invalid_argument);
}

// The regulariser summed over an image plus a random linear term on depth_sq alone, so that
// channel's own gradient is checked too.
double image_loss(const RasterOutputT<double>& o, const std::vector<double>& c, std::vector<double>* gA,
                  std::vector<double>* gD, std::vector<double>* gD2) {
  double L = 0;
  if (gA) gA->assign(o.alpha.size(), 0), gD->assign(o.alpha.size(), 0), gD2->assign(o.alpha.size(), 0);
  for (std::size_t i = 0; i < o.alpha.size(); ++i) {
    double a, b, d;
    L += depth_distortion_pixel(o.alpha[i], o.depth[i], o.depth_sq[i], &a, &b, &d) + c[i] * o.depth_sq[i];
    if (gA) (*gA)[i] = a, (*gD)[i] = b, (*gD2)[i] = d + c[i];
  }
  return L;
}

void check_distortion_gradients(const CameraModel& camera, bool erp, std::uint64_t seed) {
  const Pose pose = testing::random_pose(seed);
  Params<double> p = testing::random_params<double>(8, seed + 1, pose, erp, 1);
  if (erp) testing::place(&p, 5, pose, 3.1, 0.2, 1.7);  // one straddling the seam
  // Layers: two Gaussians behind others on the same rays, so the rays blend several depths.
  if (erp) {
    testing::place(&p, 6, pose, -1.0, 0.1, 1.2), testing::place(&p, 7, pose, -1.0, 0.1, 2.4);
  } else {
    testing::place(&p, 6, pose, 0.05, 0.0, 1.2), testing::place(&p, 7, pose, 0.05, 0.0, 2.4);
  }
  const raster::CameraParams<double> cam = make_camera_params<double>(camera, pose);
  RenderOptions opt;
  opt.threads = 2;
  opt.render_depth_sq = true;
  RasterEngine<double> engine;
  RasterOutputT<double> out;
  engine.forward(p.view(), cam, opt, &out);
  ASSERT_GT(out.stats.visible, 4u);
  std::mt19937_64 rng(seed + 3);
  std::uniform_real_distribution<double> U(-0.05, 0.05);
  std::vector<double> c(out.alpha.size());
  for (double& x : c) x = U(rng);
  std::vector<double> gA, gD, gD2;
  const double L0 = image_loss(out, c, &gA, &gD, &gD2);
  ASSERT_TRUE(std::isfinite(L0));
  RasterGradsT<double> g;
  engine.backward(p.view(), nullptr, gA.data(), gD.data(), &g, gD2.data());
  const std::vector<double>* analytic[4] = {&g.mean, &g.log_scale, &g.quat, &g.opacity};
  for (int f = 0; f < 4; ++f) {
    std::vector<double>& buf = p.family(f);
    double num2 = 0, den2 = 0;
    for (std::size_t k = 0; k < buf.size(); ++k) {
      const double x = buf[k], h = 1e-6 * std::max(1.0, std::abs(x));
      buf[k] = x + h;
      engine.forward(p.view(), cam, opt, &out);
      const double lp = image_loss(out, c, nullptr, nullptr, nullptr);
      buf[k] = x - h;
      engine.forward(p.view(), cam, opt, &out);
      const double lm = image_loss(out, c, nullptr, nullptr, nullptr);
      buf[k] = x;
      const double fd = (lp - lm) / (2 * h), an = (*analytic[f])[k];
      num2 += (fd - an) * (fd - an), den2 += fd * fd;
    }
    const double rel = std::sqrt(num2) / std::max(std::sqrt(den2), 1e-12);
    std::printf("  %-7s distortion %-10s |grad| %.3e rel.err %.2e\n", erp ? "ERP" : "pinhole", testing::family_name(f),
                std::sqrt(den2), rel);
    EXPECT_LT(rel, 1e-5) << testing::family_name(f);
    EXPECT_GT(den2, 0.0) << testing::family_name(f) << " gets no gradient";
  }
}

TEST(DepthDistortion, ImageGradientsMatchFiniteDifferencesErp) {
  check_distortion_gradients(Equirectangular(64, 32), true, 61);
}

TEST(DepthDistortion, ImageGradientsMatchFiniteDifferencesPinhole) {
  check_distortion_gradients(Pinhole::from_fov(1.2, 32, 32), false, 62);
}

TEST(DepthDistortion, SimdKernelsMatchScalar) {
  std::vector<BlendKernel> kernels = {BlendKernel::kScalar};
  if (__builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma")) kernels.push_back(BlendKernel::kAvx2);
  if (best_blend_kernel() == BlendKernel::kAvx512) kernels.push_back(BlendKernel::kAvx512);
  if (kernels.size() == 1) std::printf("  no SIMD kernel on this CPU: only the scalar kernel is checked\n");
  const GaussianModel model = testing::room_params<float>(3000, 9, 0, 0.0).to_model();
  const Equirectangular erp(128, 64);
  RenderOutput ref;
  GaussianGradients gref;
  for (BlendKernel k : kernels) {
    auto rast = make_cpu_rasterizer();
    RenderOptions opt;
    opt.kernel = k;
    opt.render_depth_sq = true;
    RenderOutput out;
    rast->forward(model, erp, Pose(), opt, &out);
    ASSERT_EQ(out.depth_sq.size(), out.alpha.size());
    std::vector<float> da(out.alpha.size(), 0.0f), dd(out.alpha.size(), 0.0f), dd2(out.alpha.size(), 0.0f);
    depth_distortion_loss(out.alpha.data(), out.depth.data(), out.depth_sq.data(), out.alpha.size(), 1.0f, da.data(),
                          dd.data(), dd2.data());
    GaussianGradients g;
    ImageGradients ig;
    ig.dL_dalpha = da.data(), ig.dL_ddepth = dd.data(), ig.dL_ddepth_sq = dd2.data();
    rast->backward(model, ig, &g);
    if (k == BlendKernel::kScalar) {
      ref = out, gref = g;
      continue;
    }
    double max_d2 = 0, n = 0, d = 0;
    for (std::size_t i = 0; i < out.depth_sq.size(); ++i)
      max_d2 = std::max(max_d2, double(std::abs(out.depth_sq[i] - ref.depth_sq[i])) / (1.0 + ref.depth_sq[i]));
    for (std::size_t i = 0; i < g.mean.size(); ++i) n += std::pow(g.mean[i] - gref.mean[i], 2), d += std::pow(gref.mean[i], 2);
    const double rel = std::sqrt(n / std::max(d, 1e-30));
    std::printf("  %-6s vs scalar: max rel |depth_sq| %.2e, distortion mean-gradient rel %.2e\n", to_string(k), max_d2, rel);
    EXPECT_LT(max_d2, 1e-4);
    EXPECT_GT(d, 0.0);
    EXPECT_LT(rel, 1e-3);
  }
}

}  // namespace
}  // namespace odgs::splat
