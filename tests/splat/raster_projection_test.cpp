// Finite-difference checks (double, central differences) of the per-Gaussian projection:
// (u, v), Sigma2D and the conic w.r.t. mean, log-scale and quaternion, at random poses,
// near the poles, at the seam and just above the near distance. Relative errors are
// printed (they are typically 1e-8 .. 1e-10).
#include <gtest/gtest.h>

#include <cstdio>
#include <functional>

#include "odgs/splat/projection.h"
#include "raster_test_util.h"

namespace odgs::splat {
namespace {

using raster::CameraParams;
using raster::Projected;
using testing::Params;

struct Case {
  const char* name;
  bool erp;
  double lon, lat, r;
  std::uint64_t seed;
};

// Scalar loss of one Gaussian's projection: w_uv.(u, v) + w_cov.Sigma2D + w_con.conic + w_r r.
struct Weights {
  double uv[2], cov[3], con[3], r;
};

double loss_of(const CameraParams<double>& cam, const double* m, const double* ls, const double* q, const Weights& w,
               bool* ok) {
  Projected<double> p;
  *ok = raster::project_gaussian(cam, m, ls, q, 0.2, &p) == raster::ProjectStatus::kOk;
  double L = w.uv[0] * p.u + w.uv[1] * p.v + w.r * p.r;
  for (int k = 0; k < 3; ++k) L += w.cov[k] * p.cov2d[k] + w.con[k] * p.conic[k];
  return L;
}

// Analytic gradient: dL/dconic + dL/dSigma2D folded together through the vjp chain.
void grad_of(const CameraParams<double>& cam, const double* m, const double* ls, const double* q, const Weights& w,
             double* gm, double* gls, double* gq) {
  Projected<double> p;
  raster::project_gaussian(cam, m, ls, q, 0.2, &p);
  // Sigma2D branch handled by adding its gradient as an equivalent conic-branch input:
  // run the vjp twice (once per branch) and sum.
  for (int k = 0; k < 3; ++k) gm[k] = 0;
  const double zero3[3] = {0, 0, 0};
  raster::project_gaussian_vjp(cam, p, w.uv, w.con, w.r, gm, gls, gq);
  // Sigma2D branch: dL/dSigma2D -> dL/dSigma3D, dL/dJ -> mean, log-scale, quaternion.
  double dcov3[9], dJ[6], dt[3], dm[3], gls2[3], gq2[4];
  raster::compute_cov2d_vjp(p.M, cam.R, p.c3.cov, w.cov, dcov3, dJ);
  if (cam.erp)
    raster::erp_cov_jacobian_vjp(p.t, cam.width, cam.height, dJ, dt);
  else
    raster::pinhole_cov_jacobian_vjp(cam, p.t, dJ, dt);
  raster::mat3t_vec(cam.R, dt, dm);
  raster::compute_cov3d_vjp(p.c3, dcov3, gls2, gq2);
  for (int k = 0; k < 3; ++k) gm[k] += dm[k], gls[k] += gls2[k];
  for (int k = 0; k < 4; ++k) gq[k] += gq2[k];
  (void)zero3;
}

double rel_err(const double* a, const double* b, int n) {
  double num = 0, den = 0;
  for (int k = 0; k < n; ++k) num += (a[k] - b[k]) * (a[k] - b[k]), den += b[k] * b[k];
  return std::sqrt(num) / std::max(std::sqrt(den), 1e-12);
}

void check_case(const Case& c, double tol) {
  const Pose pose = testing::random_pose(c.seed);
  CameraParams<double> cam;
  if (c.erp) {
    cam = make_camera_params<double>(Equirectangular(2000, 1000), pose);
  } else {
    cam = make_camera_params<double>(Pinhole::from_fov(1.4, 640, 480), pose);
  }
  Params<double> p = testing::random_params<double>(1, c.seed + 1, pose, c.erp, 0);
  testing::place(&p, 0, pose, c.lon, c.lat, c.r);
  std::mt19937_64 rng(c.seed + 7);
  std::uniform_real_distribution<double> U(-1, 1);
  Weights w;
  // Scale the weights so every branch contributes comparably.
  w.uv[0] = U(rng), w.uv[1] = U(rng), w.r = U(rng);
  Projected<double> p0;
  ASSERT_EQ(raster::project_gaussian(cam, p.mean.data(), p.log_scale.data(), p.quat.data(), 0.2, &p0),
            raster::ProjectStatus::kOk)
      << c.name;
  for (int k = 0; k < 3; ++k) {
    w.cov[k] = U(rng) / (std::abs(p0.cov2d[k]) + 1.0);
    w.con[k] = U(rng) / (std::abs(p0.conic[k]) + 1e-3);
  }
  double gm[3], gls[3], gq[4];
  grad_of(cam, p.mean.data(), p.log_scale.data(), p.quat.data(), w, gm, gls, gq);
  // Near the pole axis (u) changes on the scale rho = r cos(lat): shrink the mean step.
  const double rho = std::sqrt(p0.t[0] * p0.t[0] + p0.t[2] * p0.t[2]);
  auto fd = [&](std::vector<double>& buf, int off, int n, double* out) {
    const double hs = &buf == &p.mean ? std::min(1.0, 100.0 * rho) : 1.0;
    for (int k = 0; k < n; ++k) {
      const double x = buf[off + k];
      const double h = 1e-6 * hs * std::max(1.0, std::abs(x));
      bool ok1, ok2;
      buf[off + k] = x + h;
      const double lp = loss_of(cam, p.mean.data(), p.log_scale.data(), p.quat.data(), w, &ok1);
      buf[off + k] = x - h;
      const double lm = loss_of(cam, p.mean.data(), p.log_scale.data(), p.quat.data(), w, &ok2);
      buf[off + k] = x;
      ASSERT_TRUE(ok1 && ok2);
      out[k] = (lp - lm) / (2 * h);
    }
  };
  double nm[3], nls[3], nq[4];
  fd(p.mean, 0, 3, nm);
  fd(p.log_scale, 0, 3, nls);
  fd(p.quat, 0, 4, nq);
  const double em = rel_err(gm, nm, 3), els = rel_err(gls, nls, 3), eq = rel_err(gq, nq, 4);
  std::printf("  %-28s rel.err mean %.2e  log_scale %.2e  quat %.2e  (Sigma_uu %.3g, clamped %d)\n", c.name, em, els,
              eq, p0.cov2d[0], int(p0.pole_clamped));
  EXPECT_LT(em, tol) << c.name;
  EXPECT_LT(els, tol) << c.name;
  EXPECT_LT(eq, tol) << c.name;
}

constexpr double kDeg = 3.14159265358979323846 / 180.0;

TEST(RasterProjection, ErpGradientsMatchFiniteDifferences) {
  std::vector<Case> cases;
  for (int s = 0; s < 8; ++s) cases.push_back({"random", true, (s * 47 % 360 - 177) * kDeg, (s * 23 % 140 - 70) * kDeg,
                                               0.6 + 0.4 * s, std::uint64_t(100 + s)});
  cases.push_back({"lat +80", true, 30 * kDeg, 80 * kDeg, 1.5, 11});
  cases.push_back({"lat -80", true, -60 * kDeg, -80 * kDeg, 1.5, 12});
  cases.push_back({"lat +85", true, 100 * kDeg, 85 * kDeg, 1.2, 13});
  cases.push_back({"lat -85", true, -150 * kDeg, -85 * kDeg, 2.0, 14});
  cases.push_back({"lat +89", true, 10 * kDeg, 89 * kDeg, 1.0, 15});
  cases.push_back({"lat -89", true, 170 * kDeg, -89 * kDeg, 3.0, 16});
  cases.push_back({"lat 89.99 (cos clamp)", true, 45 * kDeg, 89.99 * kDeg, 1.0, 17});
  cases.push_back({"lon +179.9", true, 179.9 * kDeg, 10 * kDeg, 1.5, 18});
  cases.push_back({"lon -179.9", true, -179.9 * kDeg, -20 * kDeg, 1.5, 19});
  cases.push_back({"r just above near", true, 0.5, 0.3, 0.2001, 20});
  for (const Case& c : cases) check_case(c, 1e-5);
}

TEST(RasterProjection, PinholeGradientsMatchFiniteDifferences) {
  std::vector<Case> cases;
  for (int s = 0; s < 6; ++s) cases.push_back({"random", false, 0.1 * (s - 3), 0.07 * (s - 2), 0.8 + 0.5 * s, 200u + s});
  cases.push_back({"z just above near", false, 0.05, 0.02, 0.2002 / (std::cos(0.05) * std::cos(0.02)), 30});
  cases.push_back({"outside frustum (clamped J)", false, 1.2, 0.1, 2.0, 31});
  for (const Case& c : cases) check_case(c, 1e-5);
}

TEST(RasterProjection, ErpPixelMatchesCameraModel) {
  const Equirectangular erp(512, 256);
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> U(-1, 1);
  for (int i = 0; i < 100; ++i) {
    const double t[3] = {U(rng), U(rng), U(rng)};
    double u, v, lat;
    raster::erp_project(t, 512, 256, &u, &v, &lat);
    Eigen::Vector2d px;
    ASSERT_TRUE(erp.project(Eigen::Vector3d(t[0], t[1], t[2]), &px));
    EXPECT_NEAR(u, px.x(), 1e-9);
    EXPECT_NEAR(v, px.y(), 1e-9);
  }
}

// The ERP map written out here from its definition (conventions.h), independently of
// projection.h: u = W (0.5 + lon / 2 pi), v = H (0.5 - lat / pi), lon = atan2(x, z),
// lat = asin(-y / r).
void reference_erp(const double* t, int W, int H, double* uv) {
  const double r = std::sqrt(t[0] * t[0] + t[1] * t[1] + t[2] * t[2]);
  uv[0] = W * (0.5 + std::atan2(t[0], t[2]) / (2 * M_PI));
  uv[1] = H * (0.5 - std::asin(-t[1] / r) / M_PI);
}

// The covariance Jacobian (and the mean's) must be d(u, v)/dt of the ERP map: every other
// test checks the backward against the forward, so a J that is wrong the same way in both
// passes them. Central differences of the independent map above, 2000 directions off the
// seam and the pole clamp band, ranges 0.3 .. 50 m; then Sigma2D = J Sigma3D J^T + 0.3 I of
// project_gaussian with that J.
TEST(RasterProjection, CovarianceJacobianIsTheDerivativeOfTheErpMap) {
  const int W = 2048, H = 1024;
  std::mt19937_64 rng(17);
  std::uniform_real_distribution<double> U(0, 1);
  double worst_J = 0, worst_mean = 0, worst_cov = 0;
  for (int n = 0; n < 2000; ++n) {
    const double lon = (2 * U(rng) - 1) * 3.1, lat = (2 * U(rng) - 1) * 1.5, r = 0.3 * std::pow(50 / 0.3, U(rng));
    const double t[3] = {r * std::cos(lat) * std::sin(lon), -r * std::sin(lat), r * std::cos(lat) * std::cos(lon)};
    double fd[6];
    for (int k = 0; k < 3; ++k) {
      const double h = 1e-6 * r;
      double tp[3] = {t[0], t[1], t[2]}, tm[3] = {t[0], t[1], t[2]}, up[2], um[2];
      tp[k] += h, tm[k] -= h;
      reference_erp(tp, W, H, up);
      reference_erp(tm, W, H, um);
      fd[k] = (up[0] - um[0]) / (2 * h), fd[3 + k] = (up[1] - um[1]) / (2 * h);
    }
    double J[6], P[6];
    bool clamped = true;
    raster::erp_cov_jacobian(t, W, H, J, &clamped);
    raster::erp_mean_jacobian(t, W, H, P);
    ASSERT_FALSE(clamped);
    worst_J = std::max(worst_J, rel_err(J, fd, 6));
    worst_mean = std::max(worst_mean, rel_err(P, fd, 6));
    // Sigma2D of a random Gaussian at t (identity camera) against FD-J Sigma3D FD-J^T + 0.3 I.
    const double ls[3] = {std::log(0.01 * r) + U(rng), std::log(0.01 * r) - U(rng), std::log(0.02 * r)};
    const double q[4] = {U(rng) + 0.1, U(rng) - 0.5, U(rng) - 0.5, U(rng) - 0.5};
    raster::CameraParams<double> cam = make_camera_params<double>(Equirectangular(W, H), Pose());
    Projected<double> p;
    ASSERT_EQ(raster::project_gaussian(cam, t, ls, q, 0.2, &p), raster::ProjectStatus::kOk);
    double JS[6] = {0, 0, 0, 0, 0, 0};
    for (int i = 0; i < 2; ++i)
      for (int j = 0; j < 3; ++j)
        for (int k = 0; k < 3; ++k) JS[3 * i + j] += fd[3 * i + k] * p.c3.cov[3 * k + j];
    double expect[3] = {raster::kCovDilation, 0, raster::kCovDilation};
    for (int k = 0; k < 3; ++k) {
      expect[0] += JS[k] * fd[k];
      expect[1] += JS[k] * fd[3 + k];
      expect[2] += JS[3 + k] * fd[3 + k];
    }
    worst_cov = std::max(worst_cov, rel_err(p.cov2d, expect, 3));
  }
  std::printf("[jacobian] worst relative error vs the ERP map's derivative: J %.2e, mean %.2e, Sigma2D %.2e\n", worst_J,
              worst_mean, worst_cov);
  EXPECT_LT(worst_J, 1e-6);
  EXPECT_LT(worst_mean, 1e-6);
  EXPECT_LT(worst_cov, 1e-6);
}

TEST(RasterProjection, ShGradientsMatchFiniteDifferences) {
  std::mt19937_64 rng(9);
  std::uniform_real_distribution<double> U(-1, 1);
  for (int deg = 0; deg <= 3; ++deg) {
    double sh[48], m[3] = {U(rng), U(rng), U(rng)}, c[3] = {0.1, -0.2, 0.3}, w[3] = {U(rng), U(rng), U(rng)};
    for (double& s : sh) s = 0.3 * U(rng);
    sh[0] = sh[1] = sh[2] = 1.0;  // keep the colour away from the 0 clamp
    auto loss = [&](const double* mm, const double* ss) {
      double d[3], n = 0, rgb[3];
      for (int k = 0; k < 3; ++k) d[k] = mm[k] - c[k], n += d[k] * d[k];
      n = std::sqrt(n);
      for (double& x : d) x /= n;
      std::uint8_t mask;
      raster::sh_to_color<double>(deg, ss, d, rgb, &mask);
      return w[0] * rgb[0] + w[1] * rgb[1] + w[2] * rgb[2];
    };
    double d[3], n = 0, rgb[3];
    for (int k = 0; k < 3; ++k) d[k] = m[k] - c[k], n += d[k] * d[k];
    n = std::sqrt(n);
    for (double& x : d) x /= n;
    std::uint8_t mask;
    raster::sh_to_color<double>(deg, sh, d, rgb, &mask);
    double gsh[48] = {}, gm[3] = {0, 0, 0};
    raster::sh_to_color_vjp<double>(deg, sh, d, n, mask, w, gsh, gm);
    const int nf = 3 * (deg + 1) * (deg + 1);
    double num_sh[48] = {}, num_m[3];
    for (int k = 0; k < nf; ++k) {
      const double x = sh[k];
      sh[k] = x + 1e-6;
      const double lp = loss(m, sh);
      sh[k] = x - 1e-6;
      const double lm = loss(m, sh);
      sh[k] = x;
      num_sh[k] = (lp - lm) / 2e-6;
    }
    for (int k = 0; k < 3; ++k) {
      const double x = m[k];
      m[k] = x + 1e-6;
      const double lp = loss(m, sh);
      m[k] = x - 1e-6;
      const double lm = loss(m, sh);
      m[k] = x;
      num_m[k] = (lp - lm) / 2e-6;
    }
    const double esh = rel_err(gsh, num_sh, nf), em = deg > 0 ? rel_err(gm, num_m, 3) : 0.0;
    std::printf("  SH degree %d: rel.err sh %.2e  mean(direction) %.2e\n", deg, esh, em);
    EXPECT_LT(esh, 1e-7);
    EXPECT_LT(em, 1e-6);
  }
}

}  // namespace
}  // namespace odgs::splat

namespace odgs::splat {
namespace {
TEST(RasterProjection, FastAtan2MatchesLibrary) {
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> U(-1, 1);
  double worst = 0;
  for (int i = 0; i < 200000; ++i) {
    const float y = float(U(rng) * std::pow(10.0, 3 * U(rng))), x = float(U(rng) * std::pow(10.0, 3 * U(rng)));
    worst = std::max(worst, std::abs(double(raster::fast_atan2(y, x)) - std::atan2(double(y), double(x))));
  }
  std::printf("  fast_atan2(float) max abs error %.2e rad\n", worst);
  EXPECT_LT(worst, 5e-7);
  EXPECT_EQ(raster::fast_atan2(0.0f, 1.0f), 0.0f);
  EXPECT_NEAR(raster::fast_atan2(1e-30f, -1.0f), 3.14159265f, 1e-6);
  EXPECT_NEAR(raster::fast_atan2(-1e-30f, -1.0f), -3.14159265f, 1e-6);
}
}  // namespace
}  // namespace odgs::splat
