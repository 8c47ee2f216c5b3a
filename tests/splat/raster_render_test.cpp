// Rendering behaviour of the CPU rasterizer: seam continuity, float vs double, SIMD vs
// scalar kernels, determinism across thread counts, and hard inputs staying finite.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <random>

#include "odgs/splat/rasterizer.h"
#include "raster_test_util.h"

namespace odgs::splat {
namespace {

using testing::Params;

template <typename V>
bool all_finite(const V& v) {
  for (auto x : v)
    if (!std::isfinite(double(x))) return false;
  return true;
}

std::vector<BlendKernel> available_kernels() {
  std::vector<BlendKernel> ks = {BlendKernel::kScalar};
  if (__builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma")) ks.push_back(BlendKernel::kAvx2);
  if (best_blend_kernel() == BlendKernel::kAvx512) ks.push_back(BlendKernel::kAvx512);
  return ks;
}

Pose yaw_about_camera_y(const Pose& T_wc, double theta) {
  const Eigen::Quaterniond r(Eigen::AngleAxisd(theta, Eigen::Vector3d::UnitY()));
  return Pose(T_wc.q * r, T_wc.t);
}

// Rotating the camera by theta about its own y axis shifts the ERP image by theta W / 2 pi.
TEST(RasterRender, SeamContinuityUnderYaw) {
  const int W = 128, H = 64;
  const Equirectangular erp(W, H);
  const Pose base = testing::random_pose(3);
  Params<float> p = testing::random_params<float>(40, 4, base, true, 1);
  // Several Gaussians straddling the seam (lon = +-180 deg), one elongated across it.
  // Distinct distances: equal depths would make the blend order depend on rounding.
  for (int i = 0; i < 8; ++i)
    testing::place(&p, i, base, (i % 2 ? 1 : -1) * (3.14159 - 0.01 * i), 0.15 * (i - 4), 1.6 + 0.05 * i);
  p.log_scale[0] = std::log(0.4f);
  const GaussianModel model = p.to_model();
  auto rast = make_cpu_rasterizer();
  RenderOptions opt;
  opt.threads = 2;
  RenderOutput ref, out;
  rast->forward(model, erp, base, opt, &ref);
  for (int k : {16, 32, 64, -48, 5, 21}) {
    const double theta = 2 * 3.14159265358979323846 * k / W;
    rast->forward(model, erp, yaw_about_camera_y(base, theta), opt, &out);
    double max_diff = 0, sum = 0;
    for (int y = 0; y < H; ++y)
      for (int x = 0; x < W; ++x) {
        const int xs = ((x + k) % W + W) % W;
        for (int c = 0; c < 3; ++c) {
          const double d = std::abs(out.rgb[3 * (y * W + x) + c] - ref.rgb[3 * (y * W + xs) + c]);
          max_diff = std::max(max_diff, d), sum += d;
        }
      }

    std::printf("  shift %+3d px: max |diff| %.2e  mean %.2e\n", k, max_diff, sum / (3.0 * W * H));
    // Tile-aligned shifts keep every tile list identical: only rounding differs. Other
    // shifts move the tile-rectangle cut-off (beyond 3 sigma) by a few pixels.
    EXPECT_LT(max_diff, k % 16 == 0 ? 1e-4 : 2e-2) << "shift " << k;
    EXPECT_LT(sum / (3.0 * W * H), k % 16 == 0 ? 1e-6 : 1e-4) << "shift " << k;
  }
}

// A round Gaussian centred on the seam renders mirror-symmetric on both borders.
TEST(RasterRender, GaussianOnSeamIsMirrorSymmetric) {
  const int W = 64, H = 32;
  const Equirectangular erp(W, H);
  Params<double> p;
  p.resize(1);
  testing::place(&p, 0, Pose(), 3.14159265358979323846, 0.0, 2.0);
  for (int k = 0; k < 3; ++k) p.log_scale[k] = std::log(0.15);
  p.quat[0] = 1, p.opacity[0] = 2.0, p.sh[0] = 1.0;
  RasterEngine<double> e;
  RasterOutputT<double> o;
  RenderOptions opt;
  e.forward(p.view(), make_camera_params<double>(erp, Pose()), opt, &o);
  double max_asym = 0, peak = 0;
  for (int y = 0; y < H; ++y)
    for (int x = 0; x < W; ++x) {
      max_asym = std::max(max_asym, std::abs(o.alpha[y * W + x] - o.alpha[y * W + (W - 1 - x)]));
      peak = std::max(peak, o.alpha[y * W + x]);
    }
  EXPECT_GT(peak, 0.5);
  EXPECT_GT(o.alpha[(H / 2) * W + 0], 0.5);      // left border covered
  EXPECT_GT(o.alpha[(H / 2) * W + W - 1], 0.5);  // right border covered
  EXPECT_LT(max_asym, 1e-9);
}

TEST(RasterRender, FloatMatchesDoubleOnRoomScene) {
  const Equirectangular erp(128, 64);
  const Pose pose(Eigen::Quaterniond(Eigen::AngleAxisd(0.3, Eigen::Vector3d::UnitZ())) *
                      Eigen::Quaterniond(Eigen::AngleAxisd(-1.5707963, Eigen::Vector3d::UnitX())),
                  Eigen::Vector3d(0.3, -0.2, 0.1));
  const Params<double> pd = testing::room_params<double>(3000, 8, 3);
  const Params<float> pf = pd.cast<float>();
  const Params<double> pfd = pf.cast<double>();  // double of exactly the float values
  for (BlendKernel k : available_kernels()) {
    RenderOptions opt;
    opt.kernel = k;
    opt.threads = 2;
    RasterEngine<float> ef;
    RasterEngine<double> ed;
    RasterOutputT<float> of;
    RasterOutputT<double> od;
    ef.forward(pf.view(), make_camera_params<float>(erp, pose), opt, &of);
    opt.kernel = BlendKernel::kAuto;
    ed.forward(pfd.view(), make_camera_params<double>(erp, pose), opt, &od);
    ASSERT_GT(of.stats.visible, 1000u);
    double max_rgb = 0, max_depth = 0;
    for (std::size_t i = 0; i < of.rgb.size(); ++i) max_rgb = std::max(max_rgb, std::abs(of.rgb[i] - od.rgb[i]));
    for (std::size_t i = 0; i < of.depth.size(); ++i)
      max_depth = std::max(max_depth, std::abs(of.depth[i] - od.depth[i]));
    // Loss: 0.5 |rgb|^2 + alpha + depth.
    std::vector<float> gf(of.rgb.begin(), of.rgb.end()), af(of.alpha.size(), 1.0f), df(of.depth.size(), 0.1f);
    std::vector<double> gd(od.rgb.begin(), od.rgb.end()), ad(od.alpha.size(), 1.0), dd(od.depth.size(), 0.1);
    RasterGradsT<float> Gf;
    RasterGradsT<double> Gd;
    ef.backward(pf.view(), gf.data(), af.data(), df.data(), &Gf);
    ed.backward(pfd.view(), gd.data(), ad.data(), dd.data(), &Gd);
    auto rel = [](const std::vector<float>& a, const std::vector<double>& b) {
      double n = 0, d = 0;
      for (std::size_t i = 0; i < a.size(); ++i) n += (a[i] - b[i]) * (a[i] - b[i]), d += b[i] * b[i];
      return std::sqrt(n / std::max(d, 1e-300));
    };
    const double e_mean = rel(Gf.mean, Gd.mean), e_ls = rel(Gf.log_scale, Gd.log_scale), e_q = rel(Gf.quat, Gd.quat);
    const double e_op = rel(Gf.opacity, Gd.opacity), e_sh = rel(Gf.sh, Gd.sh);
    const double e_pose = rel(std::vector<float>(Gf.pose.begin(), Gf.pose.end()),
                              std::vector<double>(Gd.pose.begin(), Gd.pose.end()));
    std::printf("  %-6s float vs double: max|rgb| %.2e  max|depth| %.2e  grad rel: mean %.2e log_scale %.2e quat %.2e "
                "opacity %.2e sh %.2e pose %.2e\n",
                to_string(k), max_rgb, max_depth, e_mean, e_ls, e_q, e_op, e_sh, e_pose);
    EXPECT_LT(max_rgb, 2e-3);
    EXPECT_LT(max_depth, 2e-2);
    for (double e : {e_mean, e_ls, e_q, e_op, e_sh, e_pose}) EXPECT_LT(e, 1e-2) << to_string(k);
  }
}

TEST(RasterRender, DeterministicAcrossThreadCounts) {
  const Equirectangular erp(160, 80);
  const Pinhole pin = Pinhole::from_fov(1.3, 96, 80);
  const Params<float> p = testing::room_params<float>(5000, 21, 2);
  const GaussianModel model = p.to_model();
  for (BlendKernel k : available_kernels()) {
    for (const CameraModel* cam : {static_cast<const CameraModel*>(&erp), static_cast<const CameraModel*>(&pin)}) {
      RenderOutput ref;
      GaussianGradients gref;
      for (int threads : {1, 2, 8}) {
        auto rast = make_cpu_rasterizer();
        RenderOptions opt;
        opt.threads = threads;
        opt.kernel = k;
        RenderOutput out;
        rast->forward(model, *cam, Pose(), opt, &out);
        std::vector<float> dl(out.rgb.size());
        for (std::size_t i = 0; i < dl.size(); ++i) dl[i] = out.rgb[i] - 0.5f;
        std::vector<float> da(out.alpha.size(), 0.3f), dd(out.depth.size(), -0.05f);
        GaussianGradients g;
        rast->backward(model, ImageGradients{dl.data(), da.data(), dd.data()}, &g);
        if (threads == 1) {
          ref = out, gref = g;
          ASSERT_GT(out.stats.visible, 100u);
          continue;
        }
        auto same = [](const auto& a, const auto& b) {
          return a.size() == b.size() && std::memcmp(a.data(), b.data(), a.size() * sizeof(a[0])) == 0;
        };
        EXPECT_TRUE(same(out.rgb, ref.rgb) && same(out.alpha, ref.alpha) && same(out.depth, ref.depth) &&
                    same(out.n_contrib, ref.n_contrib))
            << to_string(k) << " threads " << threads;
        EXPECT_TRUE(same(g.mean, gref.mean) && same(g.log_scale, gref.log_scale) && same(g.quat, gref.quat) &&
                    same(g.opacity, gref.opacity) && same(g.sh, gref.sh) && same(g.mean2d_px, gref.mean2d_px))
            << to_string(k) << " threads " << threads;
      }
    }
  }
}

// The pinhole early cull (RenderOptions::pinhole_early_cull) only drops Gaussians that would
// touch no tile: images, depth, per-pixel counts, visibility and gradients are bit-identical
// with and without it, for Gaussians crowding the frustum's edges at every scale and
// elongation, just in front of the near plane and far away, and a principal point off centre.
TEST(RasterRender, PinholeEarlyCullChangesNothing) {
  std::mt19937 rng(31);
  std::uniform_real_distribution<float> U(0.0f, 1.0f);
  const int n = 20000;
  GaussianModel m;
  m.resize(n);
  m.active_sh_degree = m.max_sh_degree = 1;
  for (int i = 0; i < n; ++i) {
    // Directions within 65 deg of the axis (the view spans 45 x 37 deg half-angles).
    const float th = 1.13f * std::sqrt(U(rng)), ph = 6.2831853f * U(rng);
    const float r = i % 10 == 0 ? 0.2f + 0.1f * U(rng) : 0.3f + 20.0f * U(rng) * U(rng);
    m.mean[3 * i] = r * std::sin(th) * std::cos(ph), m.mean[3 * i + 1] = r * std::sin(th) * std::sin(ph);
    m.mean[3 * i + 2] = r * std::cos(th);
    for (int k = 0; k < 3; ++k) m.log_scale[3 * i + k] = -5.0f + 6.0f * U(rng);  // 7 mm .. 2.7 m, anisotropic
    for (int k = 0; k < 4; ++k) m.quat[4 * i + k] = U(rng) - 0.5f;
    m.opacity[i] = 4.0f * U(rng) - 1.0f;
    for (int k = 0; k < 12; ++k) m.sh[kShFloats * i + k] = U(rng) - 0.5f;
  }
  for (const Pinhole& cam : {Pinhole(40, 40, 32, 24, 64, 48), Pinhole(30, 45, 10, 40, 72, 50)}) {
    RenderOutput out[2];
    GaussianGradients g[2];
    for (int e = 0; e < 2; ++e) {
      auto rast = make_cpu_rasterizer();
      RenderOptions opt;
      opt.pinhole_early_cull = e == 1;
      rast->forward(m, cam, Pose(), opt, &out[e]);
      std::vector<float> dl(out[e].rgb.size(), 0.25f), da(out[e].alpha.size(), -0.1f), dd(out[e].depth.size(), 0.05f);
      rast->backward(m, ImageGradients{dl.data(), da.data(), dd.data()}, &g[e]);
    }
    auto same = [](const auto& a, const auto& b) {
      return a.size() == b.size() && std::memcmp(a.data(), b.data(), a.size() * sizeof(a[0])) == 0;
    };
    EXPECT_GT(out[0].stats.visible, 1000u);
    EXPECT_LT(out[0].stats.visible, std::size_t(n) * 8 / 10);  // many Gaussians outside the view
    EXPECT_EQ(out[0].stats.visible, out[1].stats.visible);
    EXPECT_EQ(out[0].stats.culled_near, out[1].stats.culled_near);
    EXPECT_EQ(out[0].stats.culled_degenerate, out[1].stats.culled_degenerate);
    EXPECT_TRUE(same(out[0].rgb, out[1].rgb) && same(out[0].alpha, out[1].alpha) && same(out[0].depth, out[1].depth) &&
                same(out[0].n_contrib, out[1].n_contrib) && same(out[0].visible, out[1].visible))
        << cam.describe();
    EXPECT_TRUE(same(g[0].mean, g[1].mean) && same(g[0].log_scale, g[1].log_scale) && same(g[0].sh, g[1].sh) &&
                same(g[0].opacity, g[1].opacity) && same(g[0].pose, g[1].pose))
        << cam.describe();
  }
}

// SIMD kernels agree with the scalar kernel: full tiles, partial tiles (W, H not
// multiples of 16, including the wrapped last ERP tile) and pinhole.
TEST(RasterRender, SimdKernelsMatchScalar) {
  const Equirectangular erp(128, 64), erp_odd(200, 100);
  const Pinhole pin = Pinhole::from_fov(1.4, 100, 70);
  const Params<float> p = testing::room_params<float>(4000, 5, 1);
  const GaussianModel model = p.to_model();
  for (const CameraModel* cam : {static_cast<const CameraModel*>(&erp), static_cast<const CameraModel*>(&erp_odd),
                                 static_cast<const CameraModel*>(&pin)}) {
    RenderOutput ref;
    GaussianGradients gref;
    for (BlendKernel k : available_kernels()) {
      auto rast = make_cpu_rasterizer();
      RenderOptions opt;
      opt.kernel = k;
      RenderOutput out;
      rast->forward(model, *cam, Pose(), opt, &out);
      std::vector<float> dl(out.rgb.size(), 1.0f), da(out.alpha.size(), 0.5f), dd(out.depth.size(), 0.1f);
      GaussianGradients g;
      rast->backward(model, ImageGradients{dl.data(), da.data(), dd.data()}, &g);
      if (k == BlendKernel::kScalar) {
        ref = out, gref = g;
        ASSERT_GT(out.stats.visible, 100u);
        continue;
      }
      double max_rgb = 0, max_depth = 0;
      for (std::size_t i = 0; i < out.rgb.size(); ++i)
        max_rgb = std::max(max_rgb, double(std::abs(out.rgb[i] - ref.rgb[i])));
      for (std::size_t i = 0; i < out.depth.size(); ++i)
        max_depth = std::max(max_depth, double(std::abs(out.depth[i] - ref.depth[i])));
      auto rel = [](const std::vector<float>& a, const std::vector<float>& b) {
        double n = 0, d = 0;
        for (std::size_t i = 0; i < a.size(); ++i) n += std::pow(a[i] - b[i], 2), d += std::pow(b[i], 2);
        return std::sqrt(n / std::max(d, 1e-30));
      };
      const double em = rel(g.mean, gref.mean), eo = rel(g.opacity, gref.opacity), es = rel(g.sh, gref.sh);
      const double ep = rel(std::vector<float>(g.pose.begin(), g.pose.end()),
                            std::vector<float>(gref.pose.begin(), gref.pose.end()));
      std::printf("  %-34s %-6s vs scalar: max|rgb| %.2e max|depth| %.2e grad rel mean %.2e opacity %.2e sh %.2e pose %.2e\n",
                  cam->describe().c_str(), to_string(k), max_rgb, max_depth, em, eo, es, ep);
      EXPECT_LT(ep, 1e-3);
      EXPECT_LT(max_rgb, 1e-4);
      EXPECT_LT(max_depth, 1e-3);
      EXPECT_LT(em, 1e-3);
      EXPECT_LT(eo, 1e-3);
      EXPECT_LT(es, 1e-3);
      EXPECT_TRUE(std::equal(out.n_contrib.begin(), out.n_contrib.end(), ref.n_contrib.begin()) ||
                  max_rgb < 1e-5);
    }
  }
}

// Every hard input: outputs and gradients finite, culling counted.
TEST(RasterRender, HardCasesStayFinite) {
  const Equirectangular erp(64, 32);
  const Pinhole pin = Pinhole::from_fov(1.2, 32, 32);
  struct Hard {
    const char* name;
    std::function<void(Params<float>*)> make;
  };
  auto base = [](Params<float>* p, std::size_t n) {
    *p = testing::random_params<float>(n, 77, Pose(), true, 3);
    for (std::size_t i = 0; i < n; ++i) testing::place(p, i, Pose(), 0.02 * double(i), 0.01 * double(i), 1.5);
  };
  std::vector<Hard> cases = {
      {"empty model", [&](Params<float>* p) { p->resize(0); }},
      {"zero quaternion", [&](Params<float>* p) { base(p, 3); std::fill(p->quat.begin(), p->quat.begin() + 4, 0.0f); }},
      {"log-scale +50", [&](Params<float>* p) { base(p, 3); for (int k = 0; k < 3; ++k) p->log_scale[k] = 50.0f; }},
      {"log-scale -50", [&](Params<float>* p) { base(p, 3); for (int k = 0; k < 3; ++k) p->log_scale[k] = -50.0f; }},
      {"opacity +100", [&](Params<float>* p) { base(p, 3); p->opacity[0] = 100.0f; p->opacity[1] = 100.0f; }},
      {"opacity -100", [&](Params<float>* p) { base(p, 3); p->opacity[0] = -100.0f; }},
      {"at camera centre", [&](Params<float>* p) { base(p, 3); p->mean[0] = p->mean[1] = p->mean[2] = 0.0f; }},
      {"pole axis", [&](Params<float>* p) {
         base(p, 3);
         p->mean[0] = 0, p->mean[1] = -1.5f, p->mean[2] = 0;   // straight up
         p->mean[3] = 0, p->mean[4] = 2.0f, p->mean[5] = 0;    // straight down
       }},
      {"100k at one point", [&](Params<float>* p) {
         base(p, 1);
         const Params<float> one = *p;
         p->resize(100000);
         p->sh_degree = one.sh_degree;
         for (std::size_t i = 0; i < 100000; ++i) {
           std::copy(one.mean.begin(), one.mean.end(), p->mean.begin() + 3 * i);
           std::copy(one.log_scale.begin(), one.log_scale.end(), p->log_scale.begin() + 3 * i);
           std::copy(one.quat.begin(), one.quat.end(), p->quat.begin() + 4 * i);
           p->opacity[i] = one.opacity[0];
           std::copy(one.sh.begin(), one.sh.end(), p->sh.begin() + kShFloats * i);
         }
       }},
      {"NaN / Inf parameters", [&](Params<float>* p) {
         base(p, 4);
         p->mean[0] = std::numeric_limits<float>::quiet_NaN();
         p->quat[4] = std::numeric_limits<float>::infinity();
         p->sh[2 * kShFloats + 5] = std::numeric_limits<float>::quiet_NaN();
       }},
  };
  for (const Hard& h : cases) {
    Params<float> p;
    h.make(&p);
    const GaussianModel model = p.to_model();
    for (const CameraModel* cam : {static_cast<const CameraModel*>(&erp), static_cast<const CameraModel*>(&pin)}) {
      // The 100k-Gaussian case runs with the default kernel only (keeps the suite fast).
      std::vector<BlendKernel> kernels = available_kernels();
      if (p.size() > 1000) kernels = {BlendKernel::kAuto};
      for (BlendKernel k : kernels) {
        auto rast = make_cpu_rasterizer();
        RenderOptions opt;
        opt.kernel = k;
        RenderOutput out;
        rast->forward(model, *cam, Pose(), opt, &out);
        std::vector<float> dl(out.rgb.size(), 1.0f), da(out.alpha.size(), -1.0f), dd(out.depth.size(), 0.5f);
        GaussianGradients g;
        rast->backward(model, ImageGradients{dl.data(), da.data(), dd.data()}, &g);
        const bool ok = all_finite(out.rgb) && all_finite(out.alpha) && all_finite(out.depth) &&
                        all_finite(out.radius_px) && all_finite(g.mean) && all_finite(g.log_scale) &&
                        all_finite(g.quat) && all_finite(g.opacity) && all_finite(g.sh) && all_finite(g.mean2d_px) &&
                        all_finite(g.pose);
        EXPECT_TRUE(ok) << h.name << " " << cam->describe() << " " << to_string(k);
        if (std::string(h.name) == "NaN / Inf parameters") {
          EXPECT_EQ(out.stats.culled_nonfinite, 3u);
        }
        if (std::string(h.name) == "at camera centre") {
          EXPECT_EQ(out.stats.culled_near, 1u);
        }
        if (std::string(h.name) == "pole axis" && cam == &erp) {
          EXPECT_EQ(out.stats.pole_clamped, 2u);
          EXPECT_TRUE(out.visible[0] && out.visible[1]);
        }
      }
    }
  }
}

// The screen-size prune's radius: in ERP pixels a Gaussian near a pole is sec(lat) times wider
// in u than its angle; radius_sphere_px divides that stretch out, so the same ball at the same
// distance has the same sphere radius at the equator and 80 degrees below it.
TEST(RasterRender, SphereRadiusDividesOutTheLatitudeStretch) {
  const Equirectangular erp(512, 256);
  const double d = 2.0, lat = -80.0 * M_PI / 180.0;
  GaussianModel m;
  m.resize(2);
  // Camera frame y down: latitude -asin(y / r), so the floor below is +y.
  m.mean = {0.0f, 0.0f, float(d), 0.0f, float(-d * std::sin(lat)), float(d * std::cos(lat))};
  m.log_scale.assign(6, std::log(0.05f));
  m.quat = {1, 0, 0, 0, 1, 0, 0, 0};
  m.opacity = {inverse_sigmoid(0.9f), inverse_sigmoid(0.9f)};
  m.set_rgb(0, 1.0f, 1.0f, 1.0f), m.set_rgb(1, 1.0f, 1.0f, 1.0f);
  auto rast = make_cpu_rasterizer();
  RenderOutput out;
  rast->forward(m, erp, Pose(), RenderOptions{}, &out);
  ASSERT_EQ(out.radius_sphere_px.size(), 2u);
  ASSERT_TRUE(out.visible[0] && out.visible[1]);
  EXPECT_NEAR(out.latitude[1], lat, 1e-4);
  EXPECT_NEAR(out.radius_sphere_px[0], out.radius_px[0], 1e-3f);  // no stretch at the equator
  EXPECT_NEAR(out.radius_sphere_px[1], out.radius_sphere_px[0], 0.03f * out.radius_sphere_px[0]);
  EXPECT_GT(out.radius_px[1], 4.0f * out.radius_sphere_px[1]);  // sec(80 deg) = 5.76 in u
  // Pinhole: no stretch to divide out.
  const Pinhole persp(128, 128, 128, 128, 256, 256);
  rast->forward(m, persp, Pose(), RenderOptions{}, &out);
  ASSERT_TRUE(out.visible[0]);
  EXPECT_EQ(out.radius_sphere_px[0], out.radius_px[0]);
}

TEST(RasterRender, OutputsAndStats) {
  const Equirectangular erp(64, 32);
  Params<float> p = testing::random_params<float>(10, 12, Pose(), true, 0);
  auto rast = make_cpu_rasterizer();
  RenderOptions opt;
  opt.background = {0.25f, 0.5f, 0.75f};
  RenderOutput out;
  rast->forward(p.to_model(), erp, Pose(), opt, &out);
  ASSERT_EQ(out.rgb.size(), 64u * 32u * 3u);
  ASSERT_EQ(out.radius_px.size(), 10u);
  std::size_t vis = 0;
  for (std::size_t i = 0; i < 10; ++i) {
    vis += out.visible[i];
    if (out.visible[i]) {
      EXPECT_GT(out.radius_px[i], 0.0f);
    }
  }
  EXPECT_EQ(vis, out.stats.visible);
  // An uncovered pixel shows the background; alpha stays in [0, 1].
  for (std::size_t i = 0; i < out.alpha.size(); ++i) {
    EXPECT_GE(out.alpha[i], 0.0f);
    EXPECT_LE(out.alpha[i], 1.0f);
    if (out.n_contrib[i] == 0) {
      EXPECT_FLOAT_EQ(out.rgb[3 * i + 1], 0.5f);
    }
  }
  // A single opaque Gaussian: the normalised depth is its radial distance.
  const std::vector<float> nd = normalised_depth(out);
  for (std::size_t i = 0; i < nd.size(); ++i) {
    if (out.n_contrib[i] == 1 && out.alpha[i] > 0.1f) {
      EXPECT_GT(nd[i], 0.7f);
      EXPECT_LT(nd[i], 2.4f);
    }
  }
  RenderOptions bad;
  bad.max_tile_fraction = 0.0f;
  EXPECT_THROW(rast->forward(p.to_model(), erp, Pose(), bad, &out), std::invalid_argument);
}

}  // namespace
}  // namespace odgs::splat
