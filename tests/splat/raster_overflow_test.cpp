// Numerical hardening of the rasterizer (issue 11): huge footprints keep finite, correct
// gradients (the conic backward no longer squares 1/det), an overflowing determinant is
// culled instead of drawn as a flat box, far Gaussians get finite mean gradients, and the
// tile footprint covers every pixel where alpha can reach 1/255.
#include <gtest/gtest.h>

#include <cmath>

#include "odgs/capture/camera_model.h"
#include "odgs/splat/raster_engine.h"
#include "raster_test_util.h"

namespace odgs::splat {
namespace {

using testing::Params;

Params<double> one_gaussian(double x, double y, double z, double log_scale, double opacity_logit) {
  Params<double> p;
  p.resize(1);
  p.mean = {x, y, z};
  p.log_scale = {log_scale, log_scale - 0.3, log_scale + 0.2};  // anisotropic: b != 0 in the conic
  p.quat = {0.9, 0.2, -0.3, 0.1};
  p.opacity = {opacity_logit};
  p.sh.assign(kShFloats, 0.0);
  p.sh[0] = p.sh[1] = p.sh[2] = 0.5;
  return p;
}

// Gradients of sum(rgb) through the float and the double engine.
template <typename T>
RasterGradsT<T> grads_of(const Params<double>& p, const CameraModel& cam, RenderStats* stats = nullptr) {
  const Params<T> q = p.cast<T>();
  RasterEngine<T> e;
  RasterOutputT<T> out;
  RenderOptions o;
  o.threads = 2;
  e.forward(q.view(), make_camera_params<T>(cam, Pose()), o, &out);
  if (stats) *stats = out.stats;
  std::vector<T> ones(out.rgb.size(), T(1));
  RasterGradsT<T> g;
  e.backward(q.view(), ones.data(), nullptr, nullptr, &g);
  return g;
}

double rel_diff(double a, double b) { return std::abs(a - b) / std::max(1e-30, std::abs(b)); }

TEST(RasterOverflow, HugeFootprintsKeepCorrectGradients) {
  const Equirectangular erp(2048, 1024);
  // sigma ~ e^7 / 2 m at 2 m: ~1.7e5 px, det(Sigma2D) ~ 1e21: det^2 overflows float. A flat
  // disc (thin third axis), so that the camera is outside it (a Gaussian around the camera
  // is culled: RasterOverflow.GaussiansAroundTheCameraAreCulled).
  Params<double> p = one_gaussian(0.3, -0.2, 2.0, 7.0, 2.0);
  p.log_scale[2] = std::log(0.02);
  RenderStats st;
  const RasterGradsT<float> gf = grads_of<float>(p, erp, &st);
  ASSERT_EQ(st.visible, 1u) << "the camera must be outside the disc";
  const RasterGradsT<double> gd = grads_of<double>(p, erp);
  for (int k = 0; k < 2; ++k) {
    ASSERT_TRUE(std::isfinite(gf.log_scale[k]));
    EXPECT_GT(std::abs(gd.log_scale[k]), 1e-3) << "the reference must have a gradient to compare with";
    EXPECT_LT(rel_diff(gf.log_scale[k], gd.log_scale[k]), 2e-2) << "log_scale " << k << ": float " << gf.log_scale[k]
                                                                  << " double " << gd.log_scale[k];
  }
  for (int k = 0; k < 4; ++k) EXPECT_TRUE(std::isfinite(gf.quat[k]));
}

TEST(RasterOverflow, OverflowingDeterminantIsCulled) {
  const Equirectangular erp(256, 128);
  RenderStats st;
  // Isotropic, so Sigma2D = diag(a, c) with a, c ~ 2e24 finite and det = a c = +inf in float
  // (an anisotropic one gives inf - inf = NaN, which was already culled).
  // A disc facing the camera (thin along z, the view direction: the camera is outside it).
  Params<double> p = one_gaussian(0.0, 0.0, 2.0, 25.0, 2.0);
  p.log_scale = {25.0, 25.0, -5.0};
  p.quat = {1, 0, 0, 0};
  const Params<float> q = p.cast<float>();
  RasterEngine<float> e;
  RasterOutputT<float> out;
  RenderOptions o;
  e.forward(q.view(), make_camera_params<float>(erp, Pose()), o, &out);
  EXPECT_EQ(out.stats.visible, 0u);
  EXPECT_EQ(out.stats.culled_degenerate, 1u);
  for (float a : out.alpha) ASSERT_EQ(a, 0.0f) << "drawn as a flat box";
}

// The local affine projection has no image of a Gaussian around the camera: it is culled like
// one behind the near plane, on ERP and pinhole cameras alike, whatever its mean's distance;
// just outside its 1-sigma ellipsoid it is drawn.
TEST(RasterOverflow, GaussiansAroundTheCameraAreCulled) {
  const Equirectangular erp(256, 128);
  const Pinhole pin(100, 100, 64, 48, 128, 96);
  struct Case {
    double x, y, z, ls0, ls1, ls2;
    bool inside;
  };
  // mean - camera in the Gaussian's axes (identity rotation), over its scales: d^2 = sum (t/s)^2.
  const Case cases[] = {
      {0.0, 0.0, 3.0, std::log(4.0), std::log(4.0), std::log(4.0), true},       // d = 0.75
      {0.05, 0.0, 30.0, std::log(0.1), std::log(0.1), std::log(40.0), true},    // a needle through the camera, d = 0.9
      {0.0, 0.0, 1e6, std::log(2e6), std::log(2e6), std::log(2e6), true},       // the background of the bug
      {0.0, 0.0, 3.0, std::log(2.9), std::log(2.9), std::log(2.9), false},      // d = 1.03
      {0.0, 0.0, 3.0, std::log(100.0), std::log(100.0), std::log(0.3), false},  // a wall 3 m ahead, d = 10
  };
  for (const Case& c : cases)
    for (const CameraModel* cam : {static_cast<const CameraModel*>(&erp), static_cast<const CameraModel*>(&pin)}) {
      Params<double> p = one_gaussian(c.x, c.y, c.z, 0.0, 2.0);
      p.log_scale = {c.ls0, c.ls1, c.ls2};
      p.quat = {1, 0, 0, 0};
      for (const bool dbl : {false, true}) {
        RenderStats st;
        if (dbl) grads_of<double>(p, *cam, &st);
        else grads_of<float>(p, *cam, &st);
        EXPECT_EQ(st.visible, c.inside ? 0u : 1u) << "mean z " << c.z << " scales " << std::exp(c.ls0) << " "
                                                   << std::exp(c.ls2) << (dbl ? " double" : " float");
        EXPECT_EQ(st.culled_near, c.inside ? 1u : 0u);
      }
    }
}

TEST(RasterOverflow, FarGaussiansGetFiniteMeanGradients) {
  const Equirectangular erp(512, 256);
  // 1e9 m away and 1e8 m wide: visible, and r^4 rho^3 of the closed forms overflows float.
  const Params<double> p = one_gaussian(3e8, -2e8, 1e9, std::log(1e8), 2.0);
  const RasterGradsT<float> gf = grads_of<float>(p, erp);
  const RasterGradsT<double> gd = grads_of<double>(p, erp);
  double norm_d = 0;
  for (int k = 0; k < 3; ++k) norm_d += gd.mean[k] * gd.mean[k];
  ASSERT_GT(norm_d, 0.0);
  for (int k = 0; k < 3; ++k) {
    ASSERT_TRUE(std::isfinite(gf.mean[k])) << "mean " << k;
    EXPECT_NEAR(gf.mean[k], gd.mean[k], 2e-2 * std::sqrt(norm_d)) << "mean " << k;
  }
}

// The footprint is the 3-sigma ellipse whatever the tiling: every pixel inside it with alpha
// above 1/255 is drawn, none outside (opaque Gaussians reach 1/255 at 3.33 sigma, and a
// 3-sigma tile box used to cut that ring wherever a tile edge fell inside it).
void check_footprint(int threads, BlendKernel kernel) {
  const Pinhole cam(200, 200, 128.3, 127.6, 256, 256);
  Params<double> p = one_gaussian(0, 0, 4.0, std::log(0.1), 6.0);  // sigma ~ 5 px, opacity 0.9975
  p.log_scale = {std::log(0.1), std::log(0.1), std::log(0.1)};
  p.quat = {1, 0, 0, 0};
  const Params<float> q = p.cast<float>();
  RasterEngine<float> e;
  RasterOutputT<float> out;
  RenderOptions o;
  o.threads = threads;
  o.kernel = kernel;
  e.forward(q.view(), make_camera_params<float>(cam, Pose()), o, &out);
  // Sigma2D of a Gaussian at the optical axis (the projection is locally isotropic there).
  const double s2 = std::pow(200 * 0.1 / 4.0, 2) + o.dilation;
  int inside = 0, outside = 0;
  for (int y = 0; y < 256; ++y)
    for (int x = 0; x < 256; ++x) {
      const double dx = x + 0.5 - 128.3, dy = y + 0.5 - 127.6, m = std::sqrt((dx * dx + dy * dy) / s2);
      const float a = out.alpha[y * 256 + x];
      if (m > 2.7 && m < 2.97) {
        ++inside;
        EXPECT_GT(a, 1.0f / 255.0f) << "pixel (" << x << ", " << y << ") at " << m << " sigma";
      } else if (m > 3.03) {
        ++outside;
        EXPECT_EQ(a, 0.0f) << "pixel (" << x << ", " << y << ") at " << m << " sigma";
      }
    }
  EXPECT_GT(inside, 40);
  EXPECT_GT(outside, 1000);
}

TEST(RasterOverflow, FootprintIsTheThreeSigmaEllipseForEveryKernel) {
  check_footprint(1, BlendKernel::kScalar);
  check_footprint(2, BlendKernel::kAuto);
}

}  // namespace
}  // namespace odgs::splat
