// Photometric pose gradient (RasterGradsT::pose, GaussianGradients::pose): dL/dxi for the
// right perturbation T_wc' = T_wc Exp(xi), xi = (rho, phi) in the camera frame.
//  - against central finite differences in double, per Gaussian (projection only) and for
//    whole images (ERP with SH degree 3, pinhole, the seam, the poles), every axis of
//    rotation and translation;
//  - bit-identical for any thread count;
//  - usable: a few dozen Adam steps on xi recover a perturbed pose from an L2 photometric
//    loss against a rendered target.
#include <gtest/gtest.h>

#include <cstdio>
#include <cstring>
#include <string>

#include "odgs/splat/projection.h"
#include "odgs/splat/rasterizer.h"
#include "raster_test_util.h"

namespace odgs::splat {
namespace {

using testing::Params;

constexpr double kDeg = 3.14159265358979323846 / 180.0;

// T_wc Exp(xi) to first order in rho (c' = c + R_wc rho, R_wc' = R_wc Exp(phi)): the
// convention of the pose gradient. Exact for a pure translation or a pure rotation.
Pose retract(const Pose& T_wc, const double* xi) {
  const Eigen::Vector3d rho(xi[0], xi[1], xi[2]), phi(xi[3], xi[4], xi[5]);
  const double angle = phi.norm();
  const Eigen::Quaterniond dq =
      angle > 0 ? Eigen::Quaterniond(Eigen::AngleAxisd(angle, phi / angle)) : Eigen::Quaterniond::Identity();
  return Pose(T_wc.q * dq, T_wc.t + T_wc.rotation() * rho);
}

Pose perturb(const Pose& T_wc, int k, double h) {
  double xi[6] = {0, 0, 0, 0, 0, 0};
  xi[k] = h;
  return retract(T_wc, xi);
}

// A linear loss L = sum w_rgb . rgb + w_alpha . alpha + w_depth . depth with fixed random
// weights: its image gradients are the weights.
struct LinearLoss {
  std::vector<double> w_rgb, w_alpha, w_depth;
  LinearLoss(std::size_t npix, std::uint64_t seed) {
    std::mt19937_64 rng(seed);
    std::uniform_real_distribution<double> U(-1, 1);
    for (std::size_t i = 0; i < 3 * npix; ++i) w_rgb.push_back(U(rng));
    for (std::size_t i = 0; i < npix; ++i) w_alpha.push_back(0.5 * U(rng)), w_depth.push_back(0.2 * U(rng));
  }
  double operator()(const RasterOutputT<double>& o) const {
    double L = 0;
    for (std::size_t i = 0; i < o.rgb.size(); ++i) L += w_rgb[i] * o.rgb[i];
    for (std::size_t i = 0; i < o.alpha.size(); ++i) L += w_alpha[i] * o.alpha[i] + w_depth[i] * o.depth[i];
    return L;
  }
};

double norm3(const double* v) { return std::sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]); }

// Relative error of the translation block (0..2) and the rotation block (3..5) of `an`
// against `fd`; every component is also checked against its block's norm (so each axis of
// rotation and translation is tested on its own).
void expect_pose_close(const double* an, const double* fd, double tol, const std::string& name) {
  for (int b = 0; b < 2; ++b) {
    double d[3];
    for (int k = 0; k < 3; ++k) d[k] = an[3 * b + k] - fd[3 * b + k];
    const double scale = std::max(norm3(fd + 3 * b), 1e-12), rel = norm3(d) / scale;
    std::printf("  %-22s %-11s |fd| %.3e  rel.err %.2e  (per axis %.1e %.1e %.1e)\n", name.c_str(),
                b == 0 ? "translation" : "rotation", scale, rel, std::abs(d[0]) / scale, std::abs(d[1]) / scale,
                std::abs(d[2]) / scale);
    EXPECT_GT(norm3(fd + 3 * b), 0.0) << name << ": no gradient";
    EXPECT_LT(rel, tol) << name << (b == 0 ? " translation" : " rotation");
    for (int k = 0; k < 3; ++k) EXPECT_LT(std::abs(d[k]), tol * scale) << name << " component " << 3 * b + k;
  }
}

// Whole-image check: analytic pose gradient of LinearLoss against central differences.
void check_image_pose_gradient(const CameraModel& camera, const Pose& pose, const Params<double>& p, double tol,
                               const std::string& name, double h = 1e-6) {
  RenderOptions opt;
  opt.threads = 2;
  opt.background = {0.2f, 0.3f, 0.1f};
  RasterEngine<double> engine;
  RasterOutputT<double> out;
  engine.forward(p.view(), make_camera_params<double>(camera, pose), opt, &out);
  ASSERT_GT(out.stats.visible, 0u) << name;
  const LinearLoss loss(static_cast<std::size_t>(out.width) * out.height, 77);
  RasterGradsT<double> g;
  engine.backward(p.view(), loss.w_rgb.data(), loss.w_alpha.data(), loss.w_depth.data(), &g);
  double fd[6];
  for (int k = 0; k < 6; ++k) {
    engine.forward(p.view(), make_camera_params<double>(camera, perturb(pose, k, h)), opt, &out);
    const double lp = loss(out);
    engine.forward(p.view(), make_camera_params<double>(camera, perturb(pose, k, -h)), opt, &out);
    const double lm = loss(out);
    fd[k] = (lp - lm) / (2 * h);
  }
  expect_pose_close(g.pose.data(), fd, tol, name);
}

// Tolerance of the whole-image checks (double, h = 1e-6): the observed relative errors are
// 1e-9 .. 2e-8 (finite-difference truncation and rounding); dropping the covariance term of
// the rotation gradient gives 2e-3 .. 5e-2.
constexpr double kImageTol = 1e-6;

TEST(RasterPoseGradient, ErpShDegree3) {
  const Pose pose = testing::random_pose(61);
  const Params<double> p = testing::random_params<double>(8, 62, pose, true, 3);
  check_image_pose_gradient(Equirectangular(64, 32), pose, p, kImageTol, "ERP 64x32 SH3");
}

TEST(RasterPoseGradient, Pinhole) {
  const Pose pose = testing::random_pose(63);
  const Params<double> p = testing::random_params<double>(8, 64, pose, false, 3);
  check_image_pose_gradient(Pinhole::from_fov(1.2, 32, 32), pose, p, kImageTol, "pinhole 32x32 SH3");
}

TEST(RasterPoseGradient, ErpGaussiansStraddlingTheSeam) {
  const Pose pose = testing::random_pose(65);
  Params<double> p = testing::random_params<double>(6, 66, pose, true, 2);
  for (int i = 0; i < 6; ++i)  // both sides of lon = +-180 deg, one wide across it
    testing::place(&p, i, pose, (i % 2 ? 1 : -1) * (3.14159265 - 0.02 * i), 0.2 * (i - 3), 1.4 + 0.1 * i);
  p.log_scale[0] = std::log(0.3);
  check_image_pose_gradient(Equirectangular(64, 32), pose, p, kImageTol, "ERP seam");
}

TEST(RasterPoseGradient, ErpGaussiansNearThePoles) {
  const Pose pose = testing::random_pose(67);
  Params<double> p = testing::random_params<double>(6, 68, pose, true, 1);
  const double lat[6] = {80, -82, 86, -87.5, 89.3, -89.6};
  for (int i = 0; i < 6; ++i) testing::place(&p, i, pose, (60.0 * i - 150) * kDeg, lat[i] * kDeg, 1.5 + 0.15 * i);
  for (double& s : p.log_scale) s = std::log(0.05);
  check_image_pose_gradient(Equirectangular(64, 32), pose, p, kImageTol, "ERP poles (80-89.6)");
}

// The cos(lat) clamp of the covariance Jacobian (|lat| > 89.94 deg): the clamped chain.
TEST(RasterPoseGradient, ErpGaussianOnThePoleClamp) {
  const Pose pose = testing::random_pose(69);
  Params<double> p = testing::random_params<double>(3, 70, pose, true, 1);
  testing::place(&p, 0, pose, 0.7, 89.97 * kDeg, 1.6);
  for (double& s : p.log_scale) s = std::log(0.04);
  RasterEngine<double> engine;
  RasterOutputT<double> out;
  RenderOptions opt;
  engine.forward(p.view(), make_camera_params<double>(Equirectangular(64, 32), pose), opt, &out);
  ASSERT_EQ(out.stats.pole_clamped, 1u);
  // Its longitude turns ~2000x faster than the camera: a smaller step keeps the central
  // difference in the smooth range.
  check_image_pose_gradient(Equirectangular(64, 32), pose, p, kImageTol, "ERP pole clamp", 2e-7);
}

}  // namespace
}  // namespace odgs::splat

namespace odgs::splat {
namespace {

// Per Gaussian: the camera-rotation gradient of project_gaussian_vjp against central
// differences of (u, v), conic and r under a camera rotation, at random poses, near the
// poles (clamped too), on the seam and for pinhole cameras.
TEST(RasterPoseGradient, ProjectionRotationGradientPerGaussian) {
  struct Case {
    bool erp;
    double lon, lat, r;
  };
  const Case cases[] = {{true, 0.3, 0.2, 1.5},     {true, -2.0, -0.9, 2.5},        {true, 3.14, 0.1, 1.2},
                        {true, 1.0, 85 * kDeg, 1.3}, {true, -1.0, -89.97 * kDeg, 1.4}, {false, 0.1, -0.05, 1.7},
                        {false, 1.2, 0.1, 2.0}};
  std::uint64_t seed = 300;
  for (const Case& c : cases) {
    ++seed;
    const Pose pose = testing::random_pose(seed);
    const CameraModel* model = nullptr;
    const Equirectangular erp(2000, 1000);
    const Pinhole pin = Pinhole::from_fov(1.4, 640, 480);
    model = c.erp ? static_cast<const CameraModel*>(&erp) : &pin;
    Params<double> p = testing::random_params<double>(1, seed + 50, pose, c.erp, 0);
    testing::place(&p, 0, pose, c.lon, c.lat, c.r);
    std::mt19937_64 rng(seed + 7);
    std::uniform_real_distribution<double> U(-1, 1);
    const double w_uv[2] = {U(rng), U(rng)}, w_r = U(rng);
    auto project = [&](const Pose& T, raster::Projected<double>* out) {
      const raster::CameraParams<double> cam = make_camera_params<double>(*model, T);
      return raster::project_gaussian(cam, p.mean.data(), p.log_scale.data(), p.quat.data(), 0.2, out);
    };
    raster::Projected<double> p0;
    ASSERT_EQ(project(pose, &p0), raster::ProjectStatus::kOk);
    double w_con[3];
    for (double& w : w_con) w = U(rng);
    for (int k = 0; k < 3; ++k) w_con[k] /= std::abs(p0.conic[k]) + 1e-6;
    auto loss = [&](const Pose& T) {
      raster::Projected<double> q;
      EXPECT_EQ(project(T, &q), raster::ProjectStatus::kOk);
      double L = w_uv[0] * q.u + w_uv[1] * q.v + w_r * q.r;
      for (int k = 0; k < 3; ++k) L += w_con[k] * q.conic[k];
      return L;
    };
    double gm[3] = {0, 0, 0}, gls[3], gq[4], g_phi[3];
    raster::project_gaussian_vjp(make_camera_params<double>(*model, pose), p0, w_uv, w_con, w_r, gm, gls, gq, g_phi);
    // Near the pole axis the longitude turns on the scale rho / r: shrink the step.
    const double rho = std::sqrt(p0.t[0] * p0.t[0] + p0.t[2] * p0.t[2]);
    const double h = 1e-6 * std::min(1.0, 100.0 * rho / p0.r);
    double fd[6] = {0, 0, 0, 0, 0, 0}, an[6] = {0, 0, 0, g_phi[0], g_phi[1], g_phi[2]};
    for (int k = 0; k < 6; ++k) fd[k] = (loss(perturb(pose, k, h)) - loss(perturb(pose, k, -h))) / (2 * h);
    // Translation: the projection depends on mean - centre only, so dL/drho = -R_cw dL/dmean.
    const Eigen::Matrix3d R_cw = pose.rotation().transpose();
    const Eigen::Vector3d d_rho = -R_cw * Eigen::Vector3d(gm[0], gm[1], gm[2]);
    for (int k = 0; k < 3; ++k) an[k] = d_rho[k];
    char name[64];
    std::snprintf(name, sizeof name, "%s lon %.2f lat %.2f", c.erp ? "ERP" : "pinhole", c.lon, c.lat / kDeg);
    // Observed 1e-10 .. 4e-9; without the covariance term 1e-7 (at the clamp) .. 1e-2.
    expect_pose_close(an, fd, 1e-7, name);
  }
}

}  // namespace
}  // namespace odgs::splat

namespace odgs::splat {
namespace {

Pose room_camera() {
  Eigen::Matrix3d R;  // level, looking along world +x (world z up)
  R.col(0) = Eigen::Vector3d(0, -1, 0);
  R.col(1) = Eigen::Vector3d(0, 0, -1);
  R.col(2) = Eigen::Vector3d(1, 0, 0);
  return Pose(Eigen::Quaterniond(R), Eigen::Vector3d(0.4, -0.3, 0.1));
}

// Bit-identical pose gradient for 1, 2 and 8 threads (several 4096-Gaussian chunks), through
// the Rasterizer interface, for ERP and pinhole.
TEST(RasterPoseGradient, IdenticalForAnyThreadCount) {
  const GaussianModel model = testing::room_params<float>(20000, 5, 3).to_model();
  const Equirectangular erp(128, 64);
  const Pinhole pin = Pinhole::from_fov(1.5, 64, 64);
  for (const CameraModel* cam : {static_cast<const CameraModel*>(&erp), static_cast<const CameraModel*>(&pin)}) {
    std::array<double, 6> ref{};
    for (int threads : {1, 2, 8}) {
      auto rast = make_rasterizer("cpu");
      RenderOptions opt;
      opt.threads = threads;
      RenderOutput out;
      rast->forward(model, *cam, room_camera(), opt, &out);
      std::vector<float> d_rgb(out.rgb.size()), d_alpha(out.alpha.size()), d_depth(out.depth.size());
      for (std::size_t i = 0; i < d_rgb.size(); ++i) d_rgb[i] = float(i % 11) * 0.01f - 0.05f;
      for (std::size_t i = 0; i < d_alpha.size(); ++i) d_alpha[i] = float(i % 5) * 0.02f - 0.04f, d_depth[i] = 0.001f;
      GaussianGradients g;
      rast->backward(model, ImageGradients{d_rgb.data(), d_alpha.data(), d_depth.data()}, &g);
      if (threads == 1) {
        ref = g.pose;
        double n = 0;
        for (double x : ref) n += x * x;
        EXPECT_GT(n, 0.0);
      } else {
        EXPECT_EQ(std::memcmp(ref.data(), g.pose.data(), sizeof(ref)), 0) << cam->describe() << " threads " << threads;
      }
    }
  }
}

// Gradient descent on the pose alone: a model rendered at pose P is the target; from P
// perturbed by 1 cm and 0.5 deg, Adam on xi (L2 photometric loss on RGB, float rasterizer)
// brings both errors down by more than 5x.
TEST(RasterPoseGradient, AdamOnThePoseRecoversAPerturbedPose) {
  const GaussianModel model = testing::room_params<float>(4000, 11, 1).to_model();
  const Equirectangular cam(256, 128);
  auto rast = make_rasterizer("auto");
  RenderOptions opt;
  opt.threads = 2;
  opt.render_depth = false;
  const Pose truth = room_camera();
  RenderOutput target, out;
  rast->forward(model, cam, truth, opt, &target);
  const double xi0[6] = {0.006, -0.007, 0.005, 0.5 * kDeg * 0.6, 0.5 * kDeg * -0.48, 0.5 * kDeg * 0.64};
  Pose T = retract(truth, xi0);
  auto errors = [&](const Pose& P, double* dt, double* dr) {
    *dt = (P.t - truth.t).norm();
    *dr = rotation_angle(P.q, truth.q);
  };
  double t0, r0;
  errors(T, &t0, &r0);
  double m[6] = {}, v[6] = {};
  const double b1 = 0.9, b2 = 0.999;
  double lr = 1e-3;
  GaussianGradients g;
  std::vector<float> d_rgb;
  for (int it = 1; it <= 60; ++it) {
    rast->forward(model, cam, T, opt, &out);
    d_rgb.resize(out.rgb.size());
    for (std::size_t i = 0; i < out.rgb.size(); ++i) d_rgb[i] = 2.0f * (out.rgb[i] - target.rgb[i]);
    rast->backward(model, ImageGradients{d_rgb.data(), nullptr, nullptr}, &g);
    double step[6];
    for (int k = 0; k < 6; ++k) {
      m[k] = b1 * m[k] + (1 - b1) * g.pose[k];
      v[k] = b2 * v[k] + (1 - b2) * g.pose[k] * g.pose[k];
      const double mh = m[k] / (1 - std::pow(b1, it)), vh = v[k] / (1 - std::pow(b2, it));
      step[k] = -lr * mh / (std::sqrt(vh) + 1e-12);
    }
    T = retract(T, step);
    lr *= 0.94;
  }
  double t1, r1;
  errors(T, &t1, &r1);
  std::printf("  translation error %.2f mm -> %.3f mm, rotation error %.3f deg -> %.4f deg\n", t0 * 1e3, t1 * 1e3,
              r0 / kDeg, r1 / kDeg);
  EXPECT_LT(t1, t0 / 5);
  EXPECT_LT(r1, r0 / 5);
}

}  // namespace
}  // namespace odgs::splat
