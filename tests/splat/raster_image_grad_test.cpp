// Whole-image gradient checks in double precision: L1 and L2 losses on RGB, alpha and
// depth of a 64x32 ERP and a 32x32 pinhole render of a handful of Gaussians, against
// central finite differences of every parameter (means, log-scales, quaternions,
// opacities, all 48 SH coefficients at degree 3). Relative errors per family are printed.
#include <gtest/gtest.h>

#include <cstdio>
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

void check_image_gradients(const CameraModel& camera, bool erp, std::uint64_t seed, double tol) {
  const Pose pose = testing::random_pose(seed);
  Params<double> p = testing::random_params<double>(6, seed + 1, pose, erp, 3);
  if (erp) testing::place(&p, 5, pose, 3.1, 0.2, 1.7);  // one straddling the seam
  const raster::CameraParams<double> cam = make_camera_params<double>(camera, pose);
  RenderOptions opt;
  opt.threads = 2;
  opt.background = {0.2f, 0.3f, 0.1f};
  RasterEngine<double> engine;
  RasterOutputT<double> out;
  engine.forward(p.view(), cam, opt, &out);
  ASSERT_GT(out.stats.visible, 3u);
  std::mt19937_64 rng(seed + 3);
  std::uniform_real_distribution<double> U(0, 1);
  Targets t;
  for (double x : out.rgb) t.rgb.push_back(x + 0.2 * (U(rng) - 0.5));
  for (double x : out.alpha) t.alpha.push_back(x + 0.2 * (U(rng) - 0.5));
  for (double x : out.depth) t.depth.push_back(x + 0.5 * (U(rng) - 0.5));
  const LossSpec specs[] = {{false, 1.0, 0.5, 0.2, "L2"}, {true, 1.0, 0.5, 0.2, "L1"}};
  for (const LossSpec& s : specs) {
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
        const double x = buf[k], h = 1e-6;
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
