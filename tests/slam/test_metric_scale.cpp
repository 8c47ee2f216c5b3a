// Metric scale from the camera height: floor-plane estimator on synthetic point clouds,
// and end to end (track a tiny synthetic log, rescale, keep tracking).
#include <gtest/gtest.h>

#include <filesystem>
#include <limits>
#include <random>
#include <unistd.h>

#include "odgs/capture/conventions.h"
#include "odgs/capture/error.h"
#include "odgs/capture/log_io.h"
#include "odgs/slam/metric_scale.h"
#include "odgs/slam/tracker.h"
#include "odgs/slam/trajectory_eval.h"
#include "odgs/synth/synth.h"

namespace odgs::slam {
namespace {

namespace fs = std::filesystem;
constexpr double kDeg = kPi<double> / 180.0;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// Level camera at `c` heading `yaw` (world z up): x right, y down, z forward.
Pose level_camera(const Eigen::Vector3d& c, double yaw) {
  Eigen::Matrix3d R;
  R.col(0) = Eigen::Vector3d(std::sin(yaw), -std::cos(yaw), 0);
  R.col(1) = Eigen::Vector3d(0, 0, -1);
  R.col(2) = Eigen::Vector3d(std::cos(yaw), std::sin(yaw), 0);
  return Pose(Eigen::Quaterniond(R), c);
}

// A 6 x 4 x 2.5 m room seen by level cameras at 0.8 m: noisy floor points, four walls, a
// ceiling, box tops and sides, scattered outliers; in world coordinates (z up, metres).
struct Room {
  Points3d points;
  std::vector<Pose> cameras;
  int floor_points = 1500;
  int box_top_points = 800;
  bool floor = true;
  double floor_noise = 0.01;
};

void add_uniform(std::mt19937_64* rng, int n, const Eigen::Vector3d& lo, const Eigen::Vector3d& hi, Points3d* out) {
  std::uniform_real_distribution<double> u(0, 1);
  for (int i = 0; i < n; ++i)
    out->push_back(lo + Eigen::Vector3d(u(*rng), u(*rng), u(*rng)).cwiseProduct(hi - lo));
}

Room make_room(Room r = {}) {
  std::mt19937_64 rng(7);
  std::normal_distribution<double> noise(0, r.floor_noise);
  for (int k = 0; k < 12; ++k)
    r.cameras.push_back(level_camera({1.0 + 0.35 * k, 2.0 + 0.3 * std::sin(0.7 * k), 0.8}, 0.4 * std::sin(0.5 * k)));
  if (r.floor) {
    add_uniform(&rng, r.floor_points, {0, 0, 0}, {6, 4, 0}, &r.points);
    for (auto& p : r.points) p.z() += noise(rng);
  }
  // Walls and ceiling (vertical walls reach down to the floor, so their feet are candidates).
  add_uniform(&rng, 600, {0, 0, 0}, {6, 0, 2.5}, &r.points);
  add_uniform(&rng, 600, {0, 4, 0}, {6, 4, 2.5}, &r.points);
  add_uniform(&rng, 400, {0, 0, 0}, {0, 4, 2.5}, &r.points);
  add_uniform(&rng, 400, {6, 0, 0}, {6, 4, 2.5}, &r.points);
  add_uniform(&rng, 500, {0, 0, 2.5}, {6, 4, 2.5}, &r.points);
  // Boxes next to the path: a dense top 0.45 m above the floor and a low one at 0.2 m.
  add_uniform(&rng, r.box_top_points, {2.0, 2.6, 0.45}, {3.2, 3.6, 0.45}, &r.points);
  add_uniform(&rng, 200, {3.6, 0.8, 0.2}, {4.4, 1.4, 0.2}, &r.points);
  add_uniform(&rng, 200, {2.0, 2.6, 0}, {3.2, 2.6, 0.45}, &r.points);
  add_uniform(&rng, 100, {-1, -1, -1}, {7, 5, 3}, &r.points);  // outliers, some below the floor
  return r;
}

// Similarity taking the room into an arbitrary monocular map frame: rotated, shifted, scaled.
void to_map_frame(double scale, Room* r) {
  const Eigen::Quaterniond q(Eigen::AngleAxisd(0.9, Eigen::Vector3d(0.3, -1.0, 0.5).normalized()));
  const Eigen::Vector3d t(-2.0, 0.7, 1.3);
  for (auto& p : r->points) p = scale * (q * p) + t;
  for (auto& T : r->cameras) T = Pose(q * T.q, scale * (q * T.t) + t);
}

TEST(MetricScale, RecoversScaleOfAScaledRoomWithBoxesAndWalls) {
  Room r = make_room();
  const Eigen::Quaterniond q(Eigen::AngleAxisd(0.9, Eigen::Vector3d(0.3, -1.0, 0.5).normalized()));
  to_map_frame(0.37, &r);
  const MetricScaleEstimate e = estimate_metric_scale(r.points, r.cameras, 0.8);
  ASSERT_TRUE(e.ok) << e.reason;
  EXPECT_TRUE(e.reason.empty());
  EXPECT_NEAR(e.scale * 0.37, 1.0, 0.01);
  EXPECT_NEAR(e.camera_height_map, 0.8 * 0.37, 0.01 * 0.8 * 0.37);
  EXPECT_EQ(e.num_cameras, 12);
  EXPECT_GT(e.num_inliers, 300);
  EXPECT_LT(e.height_spread, 0.02);
  EXPECT_LT(e.tilt_deg, 1.0);
  // The floor normal is the map's image of world up; gravity is its opposite.
  EXPECT_GT(e.plane.normal.dot(q * Eigen::Vector3d::UnitZ()), std::cos(0.5 * kDeg));
  EXPECT_GT(gravity_direction(e.plane).dot(q * -Eigen::Vector3d::UnitZ()), std::cos(0.5 * kDeg));
  EXPECT_LT((rotation_to_z_up(e.plane) * e.plane.normal - Eigen::Vector3d::UnitZ()).norm(), 1e-9);
  EXPECT_GT(mean_camera_down(r.cameras).dot(q * -Eigen::Vector3d::UnitZ()), 1 - 1e-9);
}

TEST(MetricScale, LowestPlaneWinsWhenBoxTopsOutnumberTheFloor) {
  Room base;
  base.floor_points = 500;
  base.box_top_points = 1500;
  Room r = make_room(base);
  to_map_frame(2.5, &r);
  const MetricScaleEstimate e = estimate_metric_scale(r.points, r.cameras, 0.8);
  ASSERT_TRUE(e.ok) << e.reason;
  EXPECT_NEAR(e.scale * 2.5, 1.0, 0.01);
}

TEST(MetricScale, WallFeetBesideThePathDoNotLiftOrTiltTheFloor) {
  // A corridor as on the benchmark: a textured wall 0.4-1 m beside the cameras gives more
  // points steeply below them than the plain floor does.
  Room r;
  r.floor = false;
  r.box_top_points = 0;
  r = make_room(r);
  r.points.clear();
  std::mt19937_64 rng(11);
  Points3d wall, floor;
  add_uniform(&rng, 4000, {0, 1.3, 0}, {6, 1.3, 2.5}, &wall);
  add_uniform(&rng, 150, {0, 1.3, 0}, {6, 4, 0}, &floor);
  std::normal_distribution<double> noise(0, 0.02);  // triangulation noise, 2 cm per axis
  for (const Points3d* set : {&wall, &floor})
    for (const auto& p : *set) r.points.push_back(p + Eigen::Vector3d(noise(rng), noise(rng), noise(rng)));
  to_map_frame(0.6, &r);
  const MetricScaleEstimate e = estimate_metric_scale(r.points, r.cameras, 0.8);
  ASSERT_TRUE(e.ok) << e.reason;
  // The wall's lowest 2 noise widths stay in the fit (1.4 %, 1.3 deg here; without the
  // lower envelope 2.9 %, 2.0 deg).
  EXPECT_NEAR(e.scale * 0.6, 1.0, 0.02);
  EXPECT_LT(e.tilt_deg, 1.6);
}

TEST(MetricScale, DeterministicAndResidualsAreSignedDistances) {
  Room r = make_room();
  const GroundPlaneEstimate a = estimate_ground_plane(r.points, r.cameras, {});
  const GroundPlaneEstimate b = estimate_ground_plane(r.points, r.cameras, {});
  ASSERT_TRUE(a.ok) << a.reason;
  EXPECT_EQ(a.inliers, b.inliers);
  EXPECT_EQ(a.plane.normal, b.plane.normal);
  const std::vector<double> res = ground_plane_residuals({{1, 1, 0.5}, {2, 2, -0.25}}, a.plane);
  ASSERT_EQ(res.size(), 2u);
  EXPECT_NEAR(res[0], 0.5, 0.01);
  EXPECT_NEAR(res[1], -0.25, 0.01);
  for (int i : a.inliers) EXPECT_LT(std::abs(r.points[i].z()), 0.08);  // 1 cm noise, band ~ 2 x 3 cm
}

// Degenerate input: ok = false with a reason, never a throw or a crash.
void expect_refused(const Points3d& X, const std::vector<Pose>& T, const std::string& needle) {
  MetricScaleEstimate e;
  ASSERT_NO_THROW(e = estimate_metric_scale(X, T, 0.8));
  EXPECT_FALSE(e.ok);
  EXPECT_EQ(e.scale, 1.0);
  EXPECT_NE(e.reason.find(needle), std::string::npos) << e.reason;
}

TEST(MetricScale, DegenerateInputsAreRefusedWithAReason) {
  const Room room = make_room();
  expect_refused({}, room.cameras, "only 0 finite map points");
  expect_refused(room.points, {}, "no keyframe with a finite pose");
  expect_refused({}, {}, "no keyframe");
  Points3d nans(500, Eigen::Vector3d(kNaN, 0, 0));
  expect_refused(nans, room.cameras, "only 0 finite map points");
  std::vector<Pose> nan_poses(3, Pose(Eigen::Quaterniond::Identity(), Eigen::Vector3d(kNaN, 1, 1)));
  expect_refused(room.points, nan_poses, "no keyframe with a finite pose");
  // Only walls and a ceiling (an untextured floor): the walls are too far to the side.
  Room walls_only;
  walls_only.floor = false;
  walls_only.box_top_points = 0;
  Room w = make_room(walls_only);
  w.points.resize(w.points.size() - 500);  // drop the boxes and the outliers
  expect_refused(w.points, w.cameras, "more than 35.0 deg below a keyframe's horizon (need 30)");
  // One wall right beside the path: every plane through its points is vertical.
  Points3d wall;
  std::mt19937_64 rng(5);
  add_uniform(&rng, 2000, {0, 1.3, 0}, {6, 1.3, 2.5}, &wall);
  expect_refused(wall, room.cameras, "no plane within 20.0 deg of level");
  // A 30-degree ramp under level cameras: too tilted to be the floor they ride on.
  Points3d ramp;
  add_uniform(&rng, 1500, {0, 0, 0}, {6, 4, 0}, &ramp);
  for (auto& p : ramp) p.z() = std::tan(30 * kDeg) * (p.x() - 3.0) - 1.0;
  expect_refused(ramp, room.cameras, "no plane within 20.0 deg of level");
  // Cameras whose down axes cancel out (half of them upside down).
  std::vector<Pose> flipped = room.cameras;
  for (std::size_t k = 0; k < flipped.size(); k += 2)
    flipped[k].q = flipped[k].q * Eigen::Quaterniond(Eigen::AngleAxisd(kPi<double>, Eigen::Vector3d::UnitZ()));
  expect_refused(room.points, flipped, "down axes disagree");
  // Some keyframe centres below the floor plane.
  std::vector<Pose> sunk = room.cameras;
  sunk[3].t.z() = -0.3;
  sunk[4].t.z() = -0.3;
  expect_refused(room.points, sunk, "cameras on both sides");
}

TEST(MetricScale, NonFiniteEntriesAreSkipped) {
  Room r = make_room();
  for (std::size_t i = 0; i < r.points.size(); i += 7) r.points[i] = Eigen::Vector3d(kNaN, kNaN, kNaN);
  r.cameras.push_back(Pose(Eigen::Quaterniond::Identity(), Eigen::Vector3d(kNaN, 0, 0)));
  const MetricScaleEstimate e = estimate_metric_scale(r.points, r.cameras, 0.8);
  ASSERT_TRUE(e.ok) << e.reason;
  EXPECT_EQ(e.num_cameras, 12);
  EXPECT_NEAR(e.scale, 1.0, 0.01);
}

TEST(MetricScale, BadOptionsAndHeightThrow) {
  const Room r = make_room();
  EXPECT_THROW(estimate_metric_scale(r.points, r.cameras, 0.0), InputError);
  EXPECT_THROW(estimate_metric_scale(r.points, r.cameras, kNaN), InputError);
  MetricScaleOptions o;
  o.ground.max_tilt_deg = 95;
  EXPECT_THROW(estimate_metric_scale(r.points, r.cameras, 0.8, o), InputError);
  Tracker tracker;
  EXPECT_THROW(tracker.apply_scale(-1.0), InputError);
  EXPECT_THROW(tracker.apply_scale(kNaN), InputError);
  EXPECT_NO_THROW(tracker.apply_scale(2.0));  // nothing to scale yet
}

// --- end to end on a tiny synthetic log -------------------------------------------------

synth::SynthOptions ego_options(int frames) {
  synth::SynthOptions o;
  o.width = 256;
  o.num_frames = frames;
  o.trajectory = "ego";  // circle at exactly 1.0 m above the floor (z = 0)
  o.samples_per_axis = 1;
  o.depth = false;
  o.persp_every = 0;
  o.sparse_points = 0;
  o.threads = 2;
  return o;
}

const Log360& ego_log(int frames) {
  static const Log360 log = [frames] {
    const fs::path dir = fs::path(::testing::TempDir()) / ("odgs_metric_scale_ego_" + std::to_string(::getpid()));
    fs::remove_all(dir);
    synth::write_synth_log(dir.string(), ego_options(frames));
    return read_log(dir.string());
  }();
  return log;
}

TrackerOptions test_options() {
  TrackerOptions o;
  o.features.max_features = 800;
  o.ba_iterations = 4;
  return o;
}

std::vector<Pose> keyframe_poses(const Map& map) {
  std::vector<Pose> T;
  for (const auto& kf : map.keyframes()) T.push_back(kf.T_wc);
  return T;
}

// Sim(3) scale of the estimated poses with timestamps >= t0 against the ground truth.
double aligned_scale(const std::vector<StampedPose>& est, const std::vector<StampedPose>& gt, double t0) {
  std::vector<StampedPose> sub;
  for (const auto& p : est)
    if (p.timestamp >= t0) sub.push_back(p);
  return evaluate_trajectory(sub, gt, {}).alignment.scale;
}

TEST(MetricScale, TrackRescaleAndKeepTrackingInMetres) {
  constexpr int kFrames = 48, kFirst = 20;
  const Log360& log = ego_log(kFrames);
  Tracker tracker(test_options());
  std::vector<StampedPose> gt;
  for (int i = 0; i < kFirst; ++i) {
    const Frame f = log.load_frame(i);
    tracker.track(f);
    gt.push_back({f.timestamp, *f.ground_truth});
  }
  ASSERT_TRUE(tracker.initialised());
  const double scale_before = aligned_scale(tracker.trajectory(), gt, 0);
  Points3d X;
  std::vector<Eigen::Vector3f> rgb;
  tracker.map_points(&X, &rgb);
  const MetricScaleEstimate e = estimate_metric_scale(X, keyframe_poses(tracker.map()), 1.0);
  ASSERT_TRUE(e.ok) << e.reason;
  // The estimate is the missing factor: the aligned scale of the metric trajectory is ~1.
  EXPECT_NEAR(scale_before / e.scale, 1.0, 0.03) << "Sim(3) scale before " << scale_before << ", estimate " << e.scale;

  const std::vector<StampedPose> traj_before = tracker.trajectory();
  const Eigen::Vector3d X0 = tracker.map().points()[0].X_w;
  tracker.apply_scale(e.scale);
  const std::vector<StampedPose> traj_after = tracker.trajectory();
  ASSERT_EQ(traj_before.size(), traj_after.size());
  for (std::size_t i = 0; i < traj_after.size(); ++i) {
    EXPECT_LT((traj_after[i].T_wc.t - e.scale * traj_before[i].T_wc.t).norm(), 1e-9);
    EXPECT_LT(rotation_angle(traj_after[i].T_wc.q, traj_before[i].T_wc.q), 1e-9);
  }
  EXPECT_LT((tracker.map().points()[0].X_w - e.scale * X0).norm(), 1e-9);
  EXPECT_NEAR(aligned_scale(traj_after, gt, 0), 1.0, 0.03);

  // Tracking, keyframes and local BA go on in metres.
  const int keyframes_before = tracker.map().num_keyframes();
  int tracked = 0;
  for (int i = kFirst; i < kFrames; ++i) {
    const Frame f = log.load_frame(i);
    tracked += tracker.track(f).status == TrackStatus::kTracking;
    gt.push_back({f.timestamp, *f.ground_truth});
  }
  EXPECT_EQ(tracked, kFrames - kFirst);
  EXPECT_GT(tracker.map().num_keyframes(), keyframes_before);
  const std::vector<StampedPose> traj = tracker.trajectory();
  EXPECT_EQ(traj.size(), gt.size());
  EXPECT_NEAR(aligned_scale(traj, gt, 0), 1.0, 0.03);
  EXPECT_NEAR(aligned_scale(traj, gt, log.frames[kFirst].timestamp), 1.0, 0.03);
  EXPECT_LT(evaluate_trajectory(traj, gt, {}).ate_rmse_percent, 3.0);
  // The floor is still 1 m under the keyframes, new ones included.
  tracker.map_points(&X, &rgb);
  const MetricScaleEstimate again = estimate_metric_scale(X, keyframe_poses(tracker.map()), 1.0);
  ASSERT_TRUE(again.ok) << again.reason;
  EXPECT_NEAR(again.scale, 1.0, 0.03);
}

}  // namespace
}  // namespace odgs::slam
