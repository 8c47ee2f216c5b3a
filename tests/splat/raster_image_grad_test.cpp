// Whole-image gradient checks in double precision: L1 and L2 losses on RGB, alpha and
// depth of a 64x32 ERP and a 32x32 pinhole render of a handful of Gaussians, against
// central finite differences of every parameter (means, log-scales, quaternions,
// opacities, all 48 SH coefficients at degree 3). Relative errors per family are printed.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <functional>
#include <memory>

#include "raster_test_util.h"

namespace odgs::splat {
namespace {

using testing::Params;

struct LossSpec {
  bool l1;
  double w_rgb, w_alpha, w_depth;
  const char* name;
};

struct Targets {
  std::vector<double> rgb, alpha, depth;
};

double loss_and_grad(const RasterOutputT<double>& o, const Targets& t, const LossSpec& s, std::vector<double>* g_rgb,
                     std::vector<double>* g_a, std::vector<double>* g_d) {
  double L = 0;
  auto term = [&](double x, double y, double w, double* g) {
    const double d = x - y;
    if (s.l1) {
      L += w * std::abs(d);
      if (g) *g = w * (d > 0 ? 1.0 : -1.0);
    } else {
      L += w * d * d;
      if (g) *g = 2 * w * d;
    }
  };
  if (g_rgb) g_rgb->assign(o.rgb.size(), 0), g_a->assign(o.alpha.size(), 0), g_d->assign(o.depth.size(), 0);
  for (std::size_t i = 0; i < o.rgb.size(); ++i) term(o.rgb[i], t.rgb[i], s.w_rgb, g_rgb ? &(*g_rgb)[i] : nullptr);
  for (std::size_t i = 0; i < o.alpha.size(); ++i)
    term(o.alpha[i], t.alpha[i], s.w_alpha, g_a ? &(*g_a)[i] : nullptr);
  for (std::size_t i = 0; i < o.depth.size(); ++i)
    term(o.depth[i], t.depth[i], s.w_depth, g_d ? &(*g_d)[i] : nullptr);
  return L;
}

// Hard cases: after the random Gaussians are made, `setup` may move / reshape some of them;
// `skip_fd(family, k)` names parameters whose finite difference is not the gradient by
// design (a quaternion of near-zero norm acts as the identity, its gradient is taken there).
using Setup = std::function<void(Params<double>*, const Pose&)>;
using SkipFd = std::function<bool(int family, std::size_t k)>;

struct HardCaseOptions {
  bool l2_only = false;  // L1's kink at a zero residual meets the renderer's discontinuities
  double step = 1e-6;    // relative finite-difference step
};

void check_image_gradients(const CameraModel& camera, bool erp, std::uint64_t seed, double tol, std::size_t n = 6,
                           const Setup& setup = {}, const SkipFd& skip_fd = {}, const HardCaseOptions& hard = {}) {
  const Pose pose = testing::random_pose(seed);
  Params<double> p = testing::random_params<double>(n, seed + 1, pose, erp, 3);
  if (erp) testing::place(&p, 5, pose, 3.1, 0.2, 1.7);  // one straddling the seam
  if (setup) setup(&p, pose);
  const raster::CameraParams<double> cam = make_camera_params<double>(camera, pose);
  RenderOptions opt;
  opt.threads = 2;
  opt.background = {0.2f, 0.3f, 0.1f};
  RasterEngine<double> engine;
  RasterOutputT<double> out;
  engine.forward(p.view(), cam, opt, &out);
  ASSERT_GT(out.stats.visible, 3u);
  for (double x : out.rgb) ASSERT_TRUE(std::isfinite(x));
  for (double x : out.depth) ASSERT_TRUE(std::isfinite(x));
  std::mt19937_64 rng(seed + 3);
  std::uniform_real_distribution<double> U(0, 1);
  Targets t;
  for (double x : out.rgb) t.rgb.push_back(x + 0.2 * (U(rng) - 0.5));
  for (double x : out.alpha) t.alpha.push_back(x + 0.2 * (U(rng) - 0.5));
  for (double x : out.depth) t.depth.push_back(x + 0.5 * (U(rng) - 0.5));
  const LossSpec specs[] = {{false, 1.0, 0.5, 0.2, "L2"}, {true, 1.0, 0.5, 0.2, "L1"}};
  for (const LossSpec& s : specs) {
    if (hard.l2_only && s.l1) continue;
    std::vector<double> g_rgb, g_a, g_d;
    engine.forward(p.view(), cam, opt, &out);
    loss_and_grad(out, t, s, &g_rgb, &g_a, &g_d);
    RasterGradsT<double> g;
    engine.backward(p.view(), g_rgb.data(), g_a.data(), g_d.data(), &g);
    const std::vector<double>* analytic[5] = {&g.mean, &g.log_scale, &g.quat, &g.opacity, &g.sh};
    for (int f = 0; f < 5; ++f) {
      std::vector<double>& buf = p.family(f);
      double num2 = 0, den2 = 0;
      for (std::size_t k = 0; k < buf.size(); ++k) {
        ASSERT_TRUE(std::isfinite((*analytic[f])[k])) << testing::family_name(f) << " " << k;
        if (skip_fd && skip_fd(f, k)) continue;
        const double x = buf[k], h = hard.step * std::max(1.0, std::abs(x));
        buf[k] = x + h;
        engine.forward(p.view(), cam, opt, &out);
        const double lp = loss_and_grad(out, t, s, nullptr, nullptr, nullptr);
        buf[k] = x - h;
        engine.forward(p.view(), cam, opt, &out);
        const double lm = loss_and_grad(out, t, s, nullptr, nullptr, nullptr);
        buf[k] = x;
        const double fd = (lp - lm) / (2 * h), an = (*analytic[f])[k];
        num2 += (fd - an) * (fd - an), den2 += fd * fd;
      }
      const double rel = std::sqrt(num2) / std::max(std::sqrt(den2), 1e-12);
      std::printf("  %-7s %dx%d %-3s %-10s |grad| %.3e  rel.err %.2e\n", erp ? "ERP" : "pinhole", camera.width(),
                  camera.height(), s.name, testing::family_name(f), std::sqrt(den2), rel);
      EXPECT_LT(rel, tol) << s.name << " " << testing::family_name(f);
      EXPECT_GT(den2, 0.0) << "family " << testing::family_name(f) << " gets no gradient";
    }
  }
}

TEST(RasterImageGradients, Erp64x32AllFamilies) {
  check_image_gradients(Equirectangular(64, 32), true, 41, 1e-5);
}

TEST(RasterImageGradients, Pinhole32x32AllFamilies) {
  check_image_gradients(Pinhole::from_fov(1.2, 32, 32), false, 42, 1e-5);
}

}  // namespace
}  // namespace odgs::splat

namespace odgs::splat {
namespace {
// Partial tiles (72 = 4.5 tiles) including the wrapped last tile at the seam.
TEST(RasterImageGradients, Erp72x36PartialTiles) {
  check_image_gradients(Equirectangular(72, 36), true, 43, 1e-5);
}
}  // namespace
}  // namespace odgs::splat

namespace odgs::splat {
namespace {
// The mission's hard cases, whole-image finite differences in double (issue 11): the pole
// axis region and both sides of the cos-latitude clamp (|lat| > 89.943 deg), |lat| > 85 deg,
// the longitude seam at +-179.9 deg, a Gaussian just beyond `near` (a tile-capped
// footprint), log-scales -12 and +8, opacity logits +-100, quaternions of norm 1e-20 and
// 1e20. Every image value and gradient must be finite; the gradients match the
// differences (relative step 1e-6) except where noted.
constexpr double kDeg = M_PI / 180.0;

// Near the pole axis u changes like 1/rho: a 1e-7 step keeps the differences' truncation
// error (h / rho)^2 below the tolerance.
TEST(RasterImageGradients, HardCasesNearThePoles) {
  check_image_gradients(
      Equirectangular(64, 32), true, 51, 1e-5, 10,
      [](Params<double>* p, const Pose& pose) {
        const double lats[] = {86, -87.5, 89.9, 89.96, -89.99};  // the last two inside the clamp band
        for (int i = 0; i < 5; ++i) testing::place(p, 5 + i, pose, 0.7 * i - 1.4, lats[i] * kDeg, 1.5 + 0.2 * i);
      },
      {}, HardCaseOptions{false, 1e-7});
}

// L2 only: with L1, a pixel whose residual is within a step's change of zero flips the
// loss's sign, and these Gaussians (one just beyond near covering most of the image) make
// the renderer's own discontinuities (early termination at T < 1e-4, the 1/255 alpha
// floor) show up there; measured L1 errors 5e-3 .. 2e-2, L2 1e-8.
TEST(RasterImageGradients, HardCasesSeamNearTinyAndSaturated) {
  check_image_gradients(
      Equirectangular(64, 32), true, 52, 1e-5, 12,
      [](Params<double>* p, const Pose& pose) {
        testing::place(p, 5, pose, 179.9 * kDeg, 0.1, 1.2);  // straddles the seam by a few pixels
        testing::place(p, 6, pose, -179.95 * kDeg, -0.3, 2.0);
        testing::place(p, 7, pose, 0.4, 0.1, 0.2 * 1.05);     // just beyond near = 0.2: a huge footprint
        testing::place(p, 8, pose, -1.0, 0.2, 2.5);
        for (int k = 0; k < 3; ++k) p->log_scale[3 * 8 + k] = -12.0;  // far below a pixel
        p->opacity[10] = 100.0, p->opacity[11] = -100.0;
      },
      {}, HardCaseOptions{true, 1e-6});
}

// A log-scale of +8 (a 3 km needle passing the camera): Sigma3D's condition number ~1e9
// makes the forward itself lose digits, so small steps measure round-off (errors grow from
// 5e-5 at 1e-6 to 4e-3 at 1e-8); at a 1e-4 step the gradients agree to 6e-5.
TEST(RasterImageGradients, HardCasesHugeLogScale) {
  check_image_gradients(
      Equirectangular(64, 32), true, 52, 1e-4, 12,
      [](Params<double>* p, const Pose& pose) {
        testing::place(p, 9, pose, 1.3, -0.2, 3.0);
        p->log_scale[3 * 9] = 8.0;
      },
      {}, HardCaseOptions{true, 1e-4});
}

TEST(RasterImageGradients, HardCasesDegenerateQuaternions) {
  check_image_gradients(
      Equirectangular(64, 32), true, 53, 1e-5, 8,
      [](Params<double>* p, const Pose& pose) {
        testing::place(p, 6, pose, 0.5, 0.1, 1.5);
        testing::place(p, 7, pose, -0.8, -0.2, 1.8);
        for (int k = 0; k < 4; ++k) p->quat[4 * 6 + k] = 1e-20 * (k + 1);  // acts as the identity
        for (int k = 0; k < 4; ++k) p->quat[4 * 7 + k] = 1e20 * (k == 0 ? 0.9 : 0.2);
      },
      [](int family, std::size_t k) { return family == 2 && k / 4 == 6; });
}
}  // namespace
}  // namespace odgs::splat
