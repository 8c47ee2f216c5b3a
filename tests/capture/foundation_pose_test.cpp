// SE3 and quaternion conventions (capture/pose.h): T_wc, composition, inverse, file
// quaternion order, normalisation tolerance.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "foundation_test_util.h"
#include "odgs/capture/camera_model.h"
#include "odgs/capture/conventions.h"
#include "odgs/capture/pose.h"

namespace odgs {
namespace {

using foundation_test::input_error_message;
using ::testing::HasSubstr;

constexpr double kPiD = kPi<double>;

Eigen::Quaterniond rot(double angle, const Eigen::Vector3d& axis) {
  return Eigen::Quaterniond(Eigen::AngleAxisd(angle, axis.normalized()));
}

TEST(FoundationPose, CompositionAndInverseHandComputed) {
  // A: 90 deg about z, then +1 in x. B: 90 deg about x, then +2 in y.
  const Pose A(rot(kPiD / 2, Eigen::Vector3d::UnitZ()), {1, 0, 0});
  const Pose B(rot(kPiD / 2, Eigen::Vector3d::UnitX()), {0, 2, 0});
  // B * (1,0,0) = (1,0,0) + (0,2,0) = (1,2,0); A * (1,2,0) = (-2,1,0) + (1,0,0) = (-1,1,0).
  EXPECT_LT(((B * Eigen::Vector3d(1, 0, 0)) - Eigen::Vector3d(1, 2, 0)).norm(), 1e-15);
  EXPECT_LT(((A * B) * Eigen::Vector3d(1, 0, 0) - Eigen::Vector3d(-1, 1, 0)).norm(), 1e-15);
  // (0,1,0): B -> (0,0,1)+(0,2,0) = (0,2,1); A -> (-2,0,1)+(1,0,0) = (-1,0,1).
  EXPECT_LT(((A * B) * Eigen::Vector3d(0, 1, 0) - Eigen::Vector3d(-1, 0, 1)).norm(), 1e-15);
  // A^-1: R^T = Rz(-90), t = -R^T (1,0,0) = -(0,-1,0) = (0,1,0).
  const Pose Ai = A.inverse();
  EXPECT_LT((Ai.t - Eigen::Vector3d(0, 1, 0)).norm(), 1e-15);
  EXPECT_LT(rotation_angle(Ai.q, rot(-kPiD / 2, Eigen::Vector3d::UnitZ())), 1e-12);
  const Pose I = A * Ai;
  EXPECT_LT(I.t.norm(), 1e-15);
  EXPECT_LT(rotation_angle(I.q, Eigen::Quaterniond::Identity()), 1e-12);
  // matrix(): rotation block and translation column.
  Eigen::Matrix4d T;
  T << 0, -1, 0, 1,  //
      1, 0, 0, 0,    //
      0, 0, 1, 0,    //
      0, 0, 0, 1;
  EXPECT_LT((A.matrix() - T).norm(), 1e-15);
  const Pose A2 = Pose::from_matrix(T);
  EXPECT_LT((A2.t - A.t).norm(), 1e-15);
  EXPECT_LT(rotation_angle(A2.q, A.q), 1e-12);
  EXPECT_LT(((A * B).matrix() - A.matrix() * B.matrix()).norm(), 1e-14);
  EXPECT_LT((A.inverse().matrix() - A.matrix().inverse()).norm(), 1e-14);
}

TEST(FoundationPose, RandomCompositionAssociativeAndMatchesMatrices) {
  std::mt19937_64 rng(21);
  std::normal_distribution<double> n(0.0, 1.0);
  auto random_pose = [&] {
    return Pose(Eigen::Quaterniond(n(rng), n(rng), n(rng), n(rng)), Eigen::Vector3d(n(rng), n(rng), n(rng)));
  };
  for (int k = 0; k < 200; ++k) {
    const Pose a = random_pose(), b = random_pose(), c = random_pose();
    EXPECT_NEAR(a.q.norm(), 1.0, 1e-15);  // the constructor normalises
    const Eigen::Vector3d p(n(rng), n(rng), n(rng));
    EXPECT_LT(((a * b) * p - a * (b * p)).norm(), 1e-12);
    EXPECT_LT((((a * b) * c).matrix() - (a * (b * c)).matrix()).norm(), 1e-12);
    EXPECT_LT((a.inverse() * (a * p) - p).norm(), 1e-12);
    EXPECT_LT((a * p - (a.rotation() * p + a.t)).norm(), 1e-12);
    EXPECT_NEAR((a * b).q.norm(), 1.0, 1e-15);
  }
}

TEST(FoundationPose, CameraLookingAlongWorldX) {
  // World z up. A camera at t looking along world +x: its z (forward) is world +x, its x
  // (right) is world -y, its y (down) is world -z. R_wc's columns are the camera axes in
  // world coordinates.
  Eigen::Matrix3d R;
  R.col(0) = Eigen::Vector3d(0, -1, 0);
  R.col(1) = Eigen::Vector3d(0, 0, -1);
  R.col(2) = Eigen::Vector3d(1, 0, 0);
  ASSERT_NEAR(R.determinant(), 1.0, 1e-15);
  const Eigen::Vector3d t(1, 2, 3);
  const Pose T_wc(Eigen::Quaterniond(R), t);
  // Hand-computed quaternion of R: w = 0.5, (x, y, z) = (-0.5, 0.5, -0.5) (up to sign).
  const double file_xyzw[4] = {-0.5, 0.5, -0.5, 0.5};
  const double file_wxyz[4] = {0.5, -0.5, 0.5, -0.5};
  const Eigen::Quaterniond qx = quaternion_from_file_values(file_xyzw, QuatOrder::kXYZW, "test");
  const Eigen::Quaterniond qw = quaternion_from_file_values(file_wxyz, QuatOrder::kWXYZ, "test");
  EXPECT_LT((qx.toRotationMatrix() - R).norm(), 1e-15);
  EXPECT_LT((qw.toRotationMatrix() - R).norm(), 1e-15);
  EXPECT_LT(rotation_angle(T_wc.q, qx), 1e-12);

  // p_world = R p_cam + t: a point 4 m ahead of the camera.
  EXPECT_LT((T_wc * Eigen::Vector3d(0, 0, 4) - Eigen::Vector3d(5, 2, 3)).norm(), 1e-15);
  const Pose T_cw = T_wc.inverse();
  EXPECT_LT((T_cw * Eigen::Vector3d(5, 2, 3) - Eigen::Vector3d(0, 0, 4)).norm(), 1e-14);
  // ... which the ERP camera sees at the image centre; world -y (right) at u = 3W/4;
  // world +z (up) on the top row.
  const Equirectangular cam(512, 256);
  Eigen::Vector2d p;
  ASSERT_TRUE(cam.project(T_cw * Eigen::Vector3d(5, 2, 3), &p));
  EXPECT_LT((p - Eigen::Vector2d(256, 128)).norm(), 1e-9);
  ASSERT_TRUE(cam.project(T_cw * Eigen::Vector3d(1, 1, 3), &p));
  EXPECT_LT((p - Eigen::Vector2d(384, 128)).norm(), 1e-9);
  ASSERT_TRUE(cam.project(T_cw * Eigen::Vector3d(1, 2, 10), &p));
  EXPECT_NEAR(p.y(), 0.0, 1e-9);
}

TEST(FoundationPose, QuaternionOrderAndSign) {
  // 90 deg about z: (x, y, z, w) = (0, 0, s, s), s = sqrt(1/2).
  const double s = std::sqrt(0.5);
  const double xyzw[4] = {0, 0, s, s};
  const double wxyz[4] = {s, 0, 0, s};
  const Eigen::Quaterniond a = quaternion_from_file_values(xyzw, QuatOrder::kXYZW, "ctx");
  const Eigen::Quaterniond b = quaternion_from_file_values(wxyz, QuatOrder::kWXYZ, "ctx");
  EXPECT_NEAR(a.w(), s, 1e-15);
  EXPECT_NEAR(a.z(), s, 1e-15);
  EXPECT_EQ(a.coeffs(), b.coeffs());
  EXPECT_LT((a * Eigen::Vector3d(1, 0, 0) - Eigen::Vector3d(0, 1, 0)).norm(), 1e-15);
  // Reading the same numbers in the other order is a different rotation.
  const Eigen::Quaterniond wrong = quaternion_from_file_values(xyzw, QuatOrder::kWXYZ, "ctx");
  EXPECT_GT(rotation_angle(a, wrong), 0.1);
  // q and -q are the same rotation.
  const double neg[4] = {0, 0, -s, -s};
  const Eigen::Quaterniond c = quaternion_from_file_values(neg, QuatOrder::kXYZW, "ctx");
  EXPECT_LT(rotation_angle(a, c), 1e-12);
  EXPECT_LT((a.toRotationMatrix() - c.toRotationMatrix()).norm(), 1e-15);
  EXPECT_NEAR(rotation_angle(a, Eigen::Quaterniond::Identity()), kPiD / 2, 1e-12);

  EXPECT_EQ(parse_quat_order("xyzw"), QuatOrder::kXYZW);
  EXPECT_EQ(parse_quat_order("wxyz"), QuatOrder::kWXYZ);
  EXPECT_STREQ(to_string(QuatOrder::kXYZW), "xyzw");
  EXPECT_STREQ(to_string(QuatOrder::kWXYZ), "wxyz");
  EXPECT_THAT(input_error_message([] { parse_quat_order("qxqyqzqw"); }),
              HasSubstr("'qxqyqzqw' is not one of: xyzw, wxyz"));
}

TEST(FoundationPose, QuaternionNormalisationTolerance) {
  // |q| = 1 + 9e-4: within 1e-3, normalised.
  const double k = 1.0 + 9e-4;
  const double near[4] = {0.6 * k, 0.0, 0.0, 0.8 * k};
  const Eigen::Quaterniond q = quaternion_from_file_values(near, QuatOrder::kXYZW, "f.txt:3: pose");
  EXPECT_NEAR(q.norm(), 1.0, 1e-15);
  EXPECT_NEAR(q.x(), 0.6, 1e-15);
  EXPECT_NEAR(q.w(), 0.8, 1e-15);
  const double low[4] = {0.6 * (1 - 9e-4), 0.0, 0.0, 0.8 * (1 - 9e-4)};
  EXPECT_NEAR(quaternion_from_file_values(low, QuatOrder::kXYZW, "c").norm(), 1.0, 1e-15);
  // |q| = 1.0015: beyond, error naming the context and the norm.
  const double far[4] = {0.6 * 1.0015, 0.0, 0.0, 0.8 * 1.0015};
  const std::string msg =
      input_error_message([&] { quaternion_from_file_values(far, QuatOrder::kXYZW, "f.txt:3: pose"); });
  EXPECT_THAT(msg, HasSubstr("f.txt:3: pose"));
  EXPECT_THAT(msg, HasSubstr("norm 1.0015"));
  EXPECT_THAT(msg, HasSubstr("order xyzw"));
  const double zero[4] = {0, 0, 0, 0};
  EXPECT_THAT(input_error_message([&] { quaternion_from_file_values(zero, QuatOrder::kXYZW, "z"); }),
              HasSubstr("norm 0"));
  // A caller-chosen tolerance.
  EXPECT_NO_THROW(quaternion_from_file_values(far, QuatOrder::kXYZW, "c", 2e-3));
  // NaN / inf.
  const double nan[4] = {0, NAN, 0, 1};
  EXPECT_THAT(input_error_message([&] { quaternion_from_file_values(nan, QuatOrder::kWXYZ, "g.txt:9: pose"); }),
              HasSubstr("g.txt:9: pose: quaternion has a non-finite value"));
  const double inf[4] = {0, 0, INFINITY, 1};
  EXPECT_THAT(input_error_message([&] { quaternion_from_file_values(inf, QuatOrder::kXYZW, "h"); }),
              HasSubstr("non-finite"));
}

TEST(FoundationPose, IsFinite) {
  Pose p;
  EXPECT_TRUE(p.is_finite());
  EXPECT_EQ(p.matrix(), Eigen::Matrix4d::Identity());
  p.t.x() = NAN;
  EXPECT_FALSE(p.is_finite());
  Pose r;
  r.q.coeffs()(2) = INFINITY;
  EXPECT_FALSE(r.is_finite());
}

}  // namespace
}  // namespace odgs
