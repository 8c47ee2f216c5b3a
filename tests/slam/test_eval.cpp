#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <fstream>

#include "odgs/capture/conventions.h"
#include "odgs/slam/trajectory_eval.h"

namespace odgs::slam {
namespace {

std::vector<StampedPose> square_path(int n) {
  std::vector<StampedPose> out;
  for (int i = 0; i < n; ++i) {
    const double s = i * 4.0 / n;  // along a 1 m square, 4 sides
    Eigen::Vector3d p;
    if (s < 1) p = {s, 0, 0};
    else if (s < 2) p = {1, s - 1, 0.1};
    else if (s < 3) p = {3 - s, 1, 0.2};
    else p = {0, 4 - s, 0.1};
    out.push_back({0.1 * i, Pose(Eigen::Quaterniond(Eigen::AngleAxisd(0.3 * s, Eigen::Vector3d::UnitZ())), p)});
  }
  return out;
}

TEST(Eval, Sim3AlignedCopyHasZeroError) {
  const auto gt = square_path(40);
  std::vector<StampedPose> est;
  const Eigen::Quaterniond R(Eigen::AngleAxisd(1.0, Eigen::Vector3d(1, 2, 3).normalized()));
  for (const auto& p : gt)  // est = S^-1 * gt: scale 0.5, rotated, shifted
    est.push_back({p.timestamp, Pose(R * p.T_wc.q, 0.5 * (R * p.T_wc.t) + Eigen::Vector3d(3, -1, 2))});
  const TrajectoryErrors e = evaluate_trajectory(est, gt, {});
  EXPECT_LT(e.ate_rmse_m, 1e-9);
  EXPECT_NEAR(e.alignment.scale, 2.0, 1e-9);
  EXPECT_NEAR(e.fraction_with_pose, 1.0, 1e-12);
  EXPECT_NEAR(e.path_length_m, 4.0 * 39 / 40 + 0.0, 0.2);
  EXPECT_LT(e.rpe_trans_rmse_m, 1e-9);
  EXPECT_LT(e.rpe_rot_rmse_deg, 1e-6);
  // SE(3) alignment cannot undo the scale.
  EvalOptions se3;
  se3.with_scale = false;
  EXPECT_GT(evaluate_trajectory(est, gt, se3).ate_rmse_m, 0.1);
}

// Issue 11: an RPE delta longer than the log printed an RPE of 0 (a perfect score).
TEST(Eval, RpeWithoutPairsIsNotMeasuredNotZero) {
  const auto gt = square_path(10);
  EvalOptions o;
  o.rpe_delta = 10;
  const TrajectoryErrors e = evaluate_trajectory(gt, gt, o);
  EXPECT_EQ(e.rpe_pairs, 0);
  EXPECT_TRUE(std::isnan(e.rpe_trans_rmse_m));
  EXPECT_TRUE(std::isnan(e.rpe_rot_rmse_deg));
  o.rpe_delta = 9;
  EXPECT_EQ(evaluate_trajectory(gt, gt, o).rpe_pairs, 1);
}

TEST(Eval, KnownErrorAndMissingFrames) {
  const auto gt = square_path(40);
  std::vector<StampedPose> est;
  for (std::size_t i = 0; i < gt.size(); ++i) {
    if (i % 4 == 3) continue;  // 10 frames without a pose
    StampedPose p = gt[i];
    p.T_wc.t.z() += (i % 2 == 0 ? 0.01 : -0.01);  // +-1 cm: the mean offset aligns away
    est.push_back(p);
  }
  const TrajectoryErrors e = evaluate_trajectory(est, gt, {});
  EXPECT_EQ(e.num_associated, 30);
  EXPECT_NEAR(e.fraction_with_pose, 0.75, 1e-12);
  EXPECT_NEAR(e.ate_rmse_m, 0.01, 1.5e-3);
  EXPECT_NEAR(e.ate_rmse_percent, 100.0 * e.ate_rmse_m / e.path_length_m, 1e-9);
}

TEST(Eval, TimestampToleranceAndTooFewPoses) {
  const auto gt = square_path(10);
  std::vector<StampedPose> est = gt;
  for (auto& p : est) p.timestamp += 0.02;  // beyond the 5 ms default
  EXPECT_THROW(evaluate_trajectory(est, gt, {}), std::exception);
  EvalOptions o;
  o.max_time_diff_s = 0.03;
  EXPECT_EQ(evaluate_trajectory(est, gt, o).num_associated, 10);
}

TEST(Eval, ReadsGtTxtAndTum) {
  const std::string gt = ::testing::TempDir() + "/odgs_eval_gt.txt";
  const std::string tum = ::testing::TempDir() + "/odgs_eval.tum";
  {
    std::ofstream a(gt);
    a << "# timestamp frame_id tx ty tz qx qy qz qw\n0.0 0 1 2 3 0 0 0 1\n0.1 1 1.5 2 3 0 0 0 1\n";
    std::ofstream b(tum);
    b << "0.0 1 2 3 0 0 0 1\n0.1 1.5 2 3 0 0 0 1\n";
  }
  const auto x = read_trajectory_any(gt), y = read_trajectory_any(tum);
  ASSERT_EQ(x.size(), 2u);
  ASSERT_EQ(y.size(), 2u);
  EXPECT_EQ(x[1].T_wc.t, y[1].T_wc.t);
  {
    std::ofstream a(gt);
    a << "0.0 0 1 2 3 0 0 0 1\n0.1 1 1.5 2 3 0 0\n";
  }
  try {
    read_trajectory_any(gt);
    FAIL() << "short row accepted";
  } catch (const std::exception& e) {
    EXPECT_NE(std::string(e.what()).find(gt), std::string::npos) << e.what();  // names the user's file
  }
  std::remove(gt.c_str());
  std::remove(tum.c_str());
}

TEST(Eval, UmeyamaRecoversSimilarity) {
  std::vector<Eigen::Vector3d> src = {{0, 0, 0}, {1, 0, 0}, {0, 2, 0}, {0, 0, 3}, {1, 1, 1}};
  Sim3 truth;
  truth.scale = 1.7;
  truth.R = Eigen::AngleAxisd(-0.4, Eigen::Vector3d(0, 1, 1).normalized()).toRotationMatrix();
  truth.t = {0.5, -2, 1};
  std::vector<Eigen::Vector3d> dst;
  for (const auto& p : src) dst.push_back(truth * p);
  const Sim3 s = umeyama_sim3(src, dst);
  EXPECT_NEAR(s.scale, 1.7, 1e-12);
  EXPECT_LT((s.R - truth.R).norm(), 1e-12);
  EXPECT_LT((s.t - truth.t).norm(), 1e-12);
}

}  // namespace
}  // namespace odgs::slam
