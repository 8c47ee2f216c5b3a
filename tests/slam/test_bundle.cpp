#include <gtest/gtest.h>

#include <random>

#include "odgs/capture/conventions.h"
#include "odgs/slam/bundle_adjustment.h"

namespace odgs::slam {
namespace {

constexpr double kDeg = kPi<double> / 180.0;

struct Truth {
  std::vector<Pose> T_wc;
  Points3d X;
};

// 8 cameras along a curve, 600 points all around (3..12 m), 0.3 equatorial px noise.
BundleProblem make_problem(unsigned seed, Truth* truth, double pose_noise_deg, double pos_noise_m, double point_noise) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> n(0, 1);
  std::uniform_real_distribution<double> range(3, 12);
  const int W = 1024;
  const double ppr = W / (2 * kPi<double>);
  for (int c = 0; c < 8; ++c)
    truth->T_wc.emplace_back(Eigen::Quaterniond(Eigen::AngleAxisd(0.1 * c, Eigen::Vector3d::UnitY())),
                             Eigen::Vector3d(0.4 * c, 0.05 * c * c, 0.1 * std::sin(c)));
  for (int j = 0; j < 600; ++j)
    truth->X.push_back(Eigen::Vector3d(1.4, 0.5, 0) + range(rng) * Eigen::Vector3d(n(rng), n(rng), n(rng)).normalized());
  BundleProblem p;
  for (std::size_t c = 0; c < truth->T_wc.size(); ++c) {
    Pose T = truth->T_wc[c];
    if (c >= 2) {  // cameras 0 and 1 fixed (gauge incl. scale)
      const Eigen::Vector3d axis(n(rng), n(rng), n(rng));
      T.q = (Eigen::Quaterniond(Eigen::AngleAxisd(pose_noise_deg * kDeg, axis.normalized())) * T.q).normalized();
      T.t += pos_noise_m * Eigen::Vector3d(n(rng), n(rng), n(rng));
    }
    p.T_wc.push_back(T);
    p.camera_fixed.push_back(c < 2);
  }
  for (const auto& X : truth->X) p.points.push_back(X + point_noise * X.norm() * Eigen::Vector3d(n(rng), n(rng), n(rng)));
  for (std::size_t c = 0; c < truth->T_wc.size(); ++c)
    for (std::size_t j = 0; j < truth->X.size(); ++j) {
      const Eigen::Vector3d f = truth->T_wc[c].inverse() * truth->X[j];
      const Eigen::Vector3d noisy = (f.normalized() + 0.3 / ppr * Eigen::Vector3d(n(rng), n(rng), n(rng))).normalized();
      p.observations.push_back({static_cast<int>(c), static_cast<int>(j), noisy});
    }
  return p;
}

double max_pose_error_deg(const std::vector<Pose>& a, const std::vector<Pose>& b, double* pos_err) {
  double r = 0;
  *pos_err = 0;
  for (std::size_t i = 0; i < a.size(); ++i) {
    r = std::max(r, rotation_angle(a[i].q, b[i].q) / kDeg);
    *pos_err = std::max(*pos_err, (a[i].t - b[i].t).norm());
  }
  return r;
}

TEST(BundleAdjustment, ReducesErrorOnPerturbedProblem) {
  Truth truth;
  BundleProblem p = make_problem(5, &truth, 2.0, 0.05, 0.03);
  // 5 % gross outliers: random directions.
  std::mt19937 rng(9);
  std::normal_distribution<double> n(0, 1);
  for (std::size_t i = 0; i < p.observations.size(); i += 20)
    p.observations[i].bearing = Eigen::Vector3d(n(rng), n(rng), n(rng)).normalized();
  double pos0, pos1;
  const double rot0 = max_pose_error_deg(p.T_wc, truth.T_wc, &pos0);
  BundleOptions o;
  o.pixels_per_radian = 1024 / (2 * kPi<double>);
  o.max_iterations = 30;
  const BundleSummary s = solve_bundle(&p, o);
  const double rot1 = max_pose_error_deg(p.T_wc, truth.T_wc, &pos1);
  ASSERT_TRUE(s.solved);
  EXPECT_GT(rot0, 1.0);
  EXPECT_LT(rot1, 0.02);
  EXPECT_LT(pos1, 0.005);
  EXPECT_LT(s.final_rms_px, 0.6);
  EXPECT_GT(s.initial_rms_px, 10 * s.final_rms_px);
  // The injected outliers are the ones flagged.
  int flagged_outliers = 0;
  for (std::size_t i = 0; i < p.observations.size(); i += 20) flagged_outliers += !s.inlier[i];
  EXPECT_GT(flagged_outliers, static_cast<int>(p.observations.size() / 20) * 9 / 10);
}

TEST(BundleAdjustment, PoseOnlyRefinement) {
  Truth truth;
  make_problem(8, &truth, 0, 0, 0);
  const Pose T_true = truth.T_wc[5];
  Bearings f;
  for (const auto& X : truth.X) f.push_back((T_true.inverse() * X).normalized());
  Pose T = T_true;
  T.q = (Eigen::Quaterniond(Eigen::AngleAxisd(3 * kDeg, Eigen::Vector3d(1, 2, 3).normalized())) * T.q).normalized();
  T.t += Eigen::Vector3d(0.1, -0.05, 0.08);
  BundleOptions o;
  o.max_iterations = 20;
  const BundleSummary s = refine_pose(&T, truth.X, f, o);
  EXPECT_EQ(s.num_inliers, static_cast<int>(f.size()));
  EXPECT_LT(rotation_angle(T.q, T_true.q) / kDeg, 1e-3);
  EXPECT_LT((T.t - T_true.t).norm(), 1e-4);
}

TEST(BundleAdjustment, PoseOnlyRefinementWithPointsNearThePoles) {
  // Every point within 12 deg of the camera's poles (+-y), where ERP coordinates degenerate.
  std::mt19937 rng(21);
  std::normal_distribution<double> n(0, 1);
  const Pose T_true(Eigen::Quaterniond(Eigen::AngleAxisd(0.4, Eigen::Vector3d(0.3, 1, 0.2).normalized())),
                    Eigen::Vector3d(0.2, -0.1, 0.3));
  Points3d X;
  Bearings f;
  while (X.size() < 200) {
    Eigen::Vector3d d(0.2 * n(rng), n(rng) > 0 ? 1.0 : -1.0, 0.2 * n(rng));
    if (std::acos(std::abs(d.normalized().y())) > 12 * kDeg) continue;
    const Eigen::Vector3d Xc = (2 + std::abs(n(rng))) * d.normalized();
    X.push_back(T_true * Xc);
    f.push_back(Xc.normalized());
  }
  Pose T = T_true;
  T.q = (Eigen::Quaterniond(Eigen::AngleAxisd(2 * kDeg, Eigen::Vector3d(1, 0, 1).normalized())) * T.q).normalized();
  T.t += Eigen::Vector3d(0.05, 0.03, -0.04);
  BundleOptions o;
  o.max_iterations = 30;
  const BundleSummary s = refine_pose(&T, X, f, o);
  EXPECT_EQ(s.num_inliers, 200);
  EXPECT_LT(rotation_angle(T.q, T_true.q) / kDeg, 1e-3);
  EXPECT_LT((T.t - T_true.t).norm(), 1e-4);
}

TEST(BundleAdjustment, ResidualIsSeamFreeAndRejectsAntipode) {
  const Pose T;
  const Eigen::Vector3d X(0.001, 0, -5);  // straight behind: the ERP seam
  const Eigen::Vector3d f = Eigen::Vector3d(-0.001, 0, -5).normalized();
  const double ppr = 512 / (2 * kPi<double>);
  EXPECT_LT(sphere_residual_px(T, X, f, ppr).norm(), 0.1);  // 0.0004 rad * 81 px/rad
  EXPECT_GT(sphere_error_sq_px(T, X, -f, ppr), 1e6);
}

TEST(BundleAdjustment, BadSizesThrow) {
  BundleProblem p;
  p.T_wc.resize(2);
  p.camera_fixed.resize(1);
  EXPECT_THROW(solve_bundle(&p, {}), std::exception);
}

}  // namespace
}  // namespace odgs::slam
