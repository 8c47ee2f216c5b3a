// Solver tests on synthetic full-sphere bearings (half of them with z < 0), 30 % outliers.
#include <gtest/gtest.h>

#include <random>

#include "odgs/capture/conventions.h"
#include "odgs/slam/geometry.h"

namespace odgs::slam {
namespace {

constexpr double kDeg = kPi<double> / 180.0;

Eigen::Vector3d random_unit(std::mt19937& rng) {
  std::normal_distribution<double> n(0, 1);
  return Eigen::Vector3d(n(rng), n(rng), n(rng)).normalized();
}

// Adds angular noise of sigma (radians) to a bearing.
Eigen::Vector3d perturb(const Eigen::Vector3d& f, double sigma, std::mt19937& rng) {
  std::normal_distribution<double> n(0, sigma);
  return (f + Eigen::Vector3d(n(rng), n(rng), n(rng))).normalized();
}

struct Scene {
  Pose T_w1, T_w2;
  Points3d X;
  Bearings f1, f2;
  std::vector<bool> outlier;
};

// Points all around both cameras (3..10 m), 0.5 equatorial px noise at W = 1920.
Scene make_scene(unsigned seed, int n, double outlier_fraction) {
  std::mt19937 rng(seed);
  Scene s;
  s.T_w1 = Pose(Eigen::Quaterniond(Eigen::AngleAxisd(0.3, Eigen::Vector3d(0.2, 1, 0.1).normalized())),
                Eigen::Vector3d(0.5, -0.2, 0.1));
  s.T_w2 = Pose(Eigen::Quaterniond(Eigen::AngleAxisd(-0.5, Eigen::Vector3d(0.1, 0.3, 1).normalized())),
                Eigen::Vector3d(1.3, 0.4, -0.2));
  const double sigma = 0.5 * 2 * kPi<double> / 1920;
  std::uniform_real_distribution<double> range(3, 10), u(0, 1);
  for (int i = 0; i < n; ++i) {
    const Eigen::Vector3d X = s.T_w1.t + range(rng) * random_unit(rng);
    s.X.push_back(X);
    s.f1.push_back(perturb(s.T_w1.inverse() * X, sigma, rng));
    const bool out = u(rng) < outlier_fraction;
    s.outlier.push_back(out);
    s.f2.push_back(out ? random_unit(rng) : perturb(s.T_w2.inverse() * X, sigma, rng));
  }
  return s;
}

TEST(RelativePose, FullSphereWithOutliersRecoversPose) {
  for (const auto solver : {RelativePoseSolver::kNister, RelativePoseSolver::kStewenius}) {
    const Scene s = make_scene(7, 400, 0.3);
    int back = 0;
    for (const auto& f : s.f1) back += f.z() < 0;
    ASSERT_GT(back, 150);  // really full-sphere
    RelativePoseOptions o;
    o.solver = solver;
    o.ransac.max_error_deg = 0.2;
    const PoseEstimate e = estimate_relative_pose(s.f1, s.f2, o);
    ASSERT_TRUE(e.success);
    const Pose T_12 = s.T_w1.inverse() * s.T_w2;
    EXPECT_LT(rotation_angle(e.pose.q, T_12.q) / kDeg, 0.1);
    EXPECT_LT(angle_between(e.pose.t, T_12.t) / kDeg, 0.5);  // translation direction
    int wrong = 0;
    for (int i : e.inliers) wrong += s.outlier[i];
    EXPECT_LT(wrong, 5);
    EXPECT_GT(static_cast<int>(e.inliers.size()), 250);
    // Residual contract: inliers are exactly those under the threshold.
    const auto r = relative_pose_residuals(s.f1, s.f2, e.pose);
    for (int i : e.inliers) EXPECT_LE(r[i], 0.2 * kDeg);
  }
}

TEST(RelativePose, BearingsNearThePoles) {
  // All points within 20 deg of the +-y axis of camera 1.
  std::mt19937 rng(5);
  std::normal_distribution<double> n(0, 1);
  const Pose T_w1;
  const Pose T_w2(Eigen::Quaterniond(Eigen::AngleAxisd(0.2, Eigen::Vector3d::UnitY())), Eigen::Vector3d(0.6, 0.1, 0.3));
  Bearings f1, f2;
  while (f1.size() < 200) {
    const Eigen::Vector3d d = Eigen::Vector3d(0.3 * n(rng), n(rng) > 0 ? 1 : -1, 0.3 * n(rng)).normalized();
    if (std::acos(std::abs(d.y())) > 20 * kDeg) continue;
    const Eigen::Vector3d X = (3 + std::abs(n(rng))) * d;
    f1.push_back(X.normalized());
    f2.push_back((T_w2.inverse() * X).normalized());
  }
  RelativePoseOptions o;
  o.ransac.max_error_deg = 0.1;
  const PoseEstimate e = estimate_relative_pose(f1, f2, o);
  ASSERT_TRUE(e.success);
  EXPECT_LT(rotation_angle(e.pose.q, T_w2.q) / kDeg, 0.1);
  EXPECT_LT(angle_between(e.pose.t, T_w2.t) / kDeg, 0.5);
}

TEST(RotationOnly, RecoversPureRotationWithOutliers) {
  Scene s = make_scene(13, 300, 0.3);
  // Pure rotation: view 2 at the same centre as view 1.
  const Eigen::Quaterniond q12(Eigen::AngleAxisd(0.8, Eigen::Vector3d(0.1, 1, 0.2).normalized()));
  for (std::size_t i = 0; i < s.f1.size(); ++i)
    if (!s.outlier[i]) s.f2[i] = (q12.conjugate() * s.f1[i]).normalized();
  RansacOptions o;
  o.max_error_deg = 0.2;
  const PoseEstimate e = estimate_rotation(s.f1, s.f2, o);
  ASSERT_TRUE(e.success);
  EXPECT_LT(rotation_angle(e.pose.q, q12) / kDeg, 0.05);
  EXPECT_GT(static_cast<int>(e.inliers.size()), 190);
}

TEST(RelativePose, TooFewCorrespondencesFails) {
  const Scene s = make_scene(1, 6, 0.0);
  EXPECT_FALSE(estimate_relative_pose(s.f1, s.f2, {}).success);
}

TEST(AbsolutePose, FullSphereWithOutliersRecoversPose) {
  const Scene s = make_scene(11, 400, 0.3);
  RansacOptions o;
  o.max_error_deg = 0.2;
  const PoseEstimate e = estimate_absolute_pose(s.f2, s.X, o);
  ASSERT_TRUE(e.success);
  EXPECT_LT(rotation_angle(e.pose.q, s.T_w2.q) / kDeg, 0.1);
  EXPECT_LT((e.pose.t - s.T_w2.t).norm(), 0.01);
  int wrong = 0;
  for (int i : e.inliers) wrong += s.outlier[i];
  EXPECT_LT(wrong, 3);
  EXPECT_GT(static_cast<int>(e.inliers.size()), 250);
}

TEST(AbsolutePose, Deterministic) {
  const Scene s = make_scene(3, 200, 0.3);
  const PoseEstimate a = estimate_absolute_pose(s.f2, s.X, {});
  const PoseEstimate b = estimate_absolute_pose(s.f2, s.X, {});
  EXPECT_EQ(a.inliers, b.inliers);
  EXPECT_EQ(a.pose.t, b.pose.t);
}

TEST(Triangulation, BehindCameraBearingsWork) {
  const Pose T1, T2(Eigen::Quaterniond::Identity(), Eigen::Vector3d(1, 0, 0));
  const Eigen::Vector3d X(0.5, 0.3, -4.0);  // behind both cameras (z < 0)
  Eigen::Vector3d Y;
  ASSERT_TRUE(triangulate_point(T1, (T1.inverse() * X).normalized(), T2, (T2.inverse() * X).normalized(), {}, &Y));
  EXPECT_LT((X - Y).norm(), 1e-9);
}

TEST(Triangulation, RejectsPointBehindRays) {
  const Pose T1, T2(Eigen::Quaterniond::Identity(), Eigen::Vector3d(1, 0, 0));
  const Eigen::Vector3d X(0.5, 0.3, 4.0);
  Eigen::Vector3d Y;
  // Both bearings flipped: the rays meet at the antipodal point behind them.
  EXPECT_FALSE(triangulate_point(T1, -(T1.inverse() * X).normalized(), T2, -(T2.inverse() * X).normalized(), {}, &Y));
}

TEST(Triangulation, RejectsLowParallax) {
  const Pose T1, T2(Eigen::Quaterniond::Identity(), Eigen::Vector3d(0.01, 0, 0));
  const Eigen::Vector3d X(0.0, 0.0, 10.0);  // parallax ~ 0.06 deg
  Eigen::Vector3d Y;
  EXPECT_FALSE(triangulate_point(T1, (T1.inverse() * X).normalized(), T2, (T2.inverse() * X).normalized(), {}, &Y));
  TriangulationOptions loose;
  loose.min_parallax_deg = 0.01;
  EXPECT_TRUE(triangulate_point(T1, (T1.inverse() * X).normalized(), T2, (T2.inverse() * X).normalized(), loose, &Y));
}

}  // namespace
}  // namespace odgs::slam
