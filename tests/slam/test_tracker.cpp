// Tracker hard cases on tiny synthetic logs (256 x 128, odgs_synth), rendered once per run.
#include <gtest/gtest.h>

#include <cstring>
#include <filesystem>
#include <functional>
#include <map>
#include <memory>
#include <unistd.h>

#include "odgs/capture/conventions.h"
#include "odgs/capture/error.h"
#include "odgs/capture/log_io.h"
#include "odgs/slam/tracker.h"
#include "odgs/slam/trajectory_eval.h"
#include "odgs/synth/synth.h"

namespace odgs::slam {
namespace {

namespace fs = std::filesystem;
constexpr double kDeg = kPi<double> / 180.0;
constexpr int kWidth = 256;

synth::SynthOptions synth_options(int frames) {
  synth::SynthOptions o;
  o.width = kWidth;
  o.num_frames = frames;
  o.samples_per_axis = 1;
  o.depth = false;
  o.persp_every = 0;
  o.threads = 2;
  return o;
}

std::vector<Pose> roam_poses(int frames) {
  const auto o = synth_options(frames);
  return synth::make_trajectory(o, *synth::make_scene(o));
}

// Renders (once per process) a log for `poses` under a name; returns its directory.
const Log360& log_for(const std::string& name, const std::vector<Pose>& poses) {
  static std::map<std::string, Log360> cache;
  auto it = cache.find(name);
  if (it != cache.end()) return it->second;
  const fs::path dir = fs::path(::testing::TempDir()) / ("odgs_slam_" + name + "_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  synth::write_synth_log(dir.string(), synth_options(static_cast<int>(poses.size())), poses);
  return cache.emplace(name, read_log(dir.string())).first->second;
}

// Accuracy limits sit about 1.7x above what the tracker measures on these logs (256 x 128,
// 30 frames), so a real accuracy loss fails while rounding across CPUs does not.
constexpr double kRoamAtePercent = 1.2;  // measured 0.70 % (roam), 0.55 % (one alien frame)

TrackerOptions test_options() {
  TrackerOptions o;
  o.features.max_features = 800;
  o.ba_iterations = 4;
  return o;
}

struct TrackRun {
  std::vector<TrackResult> live;  // as returned by track()
  std::vector<StampedPose> trajectory;
  std::vector<StampedPose> gt;
  std::shared_ptr<Tracker> tracker;
};

TrackRun run(const Log360& log, const TrackerOptions& options, const std::function<void(std::size_t, Frame*)>& edit = {}) {
  TrackRun r;
  r.tracker = std::make_shared<Tracker>(options);
  for (std::size_t i = 0; i < log.frames.size(); ++i) {
    Frame f = log.load_frame(i);
    if (edit) edit(i, &f);
    r.live.push_back(r.tracker->track(f));
    r.gt.push_back({f.timestamp, *f.ground_truth});
  }
  r.trajectory = r.tracker->trajectory();
  return r;
}

double ate_percent(const TrackRun& r) { return evaluate_trajectory(r.trajectory, r.gt, {}).ate_rmse_percent; }

// Heading `yaw` (world z up), level camera; as the synth trajectories build them.
Eigen::Quaterniond yawed(const Eigen::Quaterniond& q, double yaw) {
  return (Eigen::Quaterniond(Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ())) * q).normalized();
}

TEST(Tracker, RoamTracksEveryFrameAccurately) {
  const TrackRun r = run(log_for("roam", roam_poses(30)), test_options());
  int tracked = 0;
  for (const auto& x : r.live) tracked += x.status == TrackStatus::kTracking;
  EXPECT_GE(tracked, 28);
  EXPECT_EQ(r.trajectory.size(), r.live.size());
  EXPECT_LT(ate_percent(r), kRoamAtePercent);
}

TEST(Tracker, PureRotationAtStartDoesNotInitialise) {
  // 10 frames turning in place (up to 40 deg and back), then the roam path.
  const std::vector<Pose> roam = roam_poses(20);
  std::vector<Pose> poses;
  const double yaw[10] = {0, 8, 16, 24, 32, 40, 32, 24, 16, 8};
  for (double y : yaw) poses.emplace_back(yawed(roam[0].q, y * kDeg), roam[0].t);
  poses.insert(poses.end(), roam.begin(), roam.end());
  const TrackRun r = run(log_for("rotation_start", poses), test_options());
  for (int i = 0; i < 10; ++i) {
    EXPECT_EQ(r.live[i].status, TrackStatus::kInitialising) << "frame " << i;
    // The rotation is followed meanwhile (pose with the reference's position).
    ASSERT_TRUE(r.live[i].T_wc.has_value()) << "frame " << i;
    const Eigen::Quaterniond q_rel_est = r.live[0].T_wc->q.conjugate() * r.live[i].T_wc->q;
    const Eigen::Quaterniond q_rel_gt = poses[0].q.conjugate() * poses[i].q;
    EXPECT_LT(rotation_angle(q_rel_est, q_rel_gt) / kDeg, 0.4) << "frame " << i;  // measured <= 0.22 deg
  }
  int tracked_late = 0;
  for (std::size_t i = 14; i < r.live.size(); ++i) tracked_late += r.live[i].status == TrackStatus::kTracking;
  EXPECT_GE(tracked_late, static_cast<int>(r.live.size()) - 15);
  EXPECT_LT(ate_percent(r), 1.4);  // measured 0.79 %
}

TEST(Tracker, FastYawAcrossTheSeam) {
  // 120 deg/s at 10 Hz while walking: every feature crosses the ERP seam within 30 frames.
  std::vector<Pose> poses = roam_poses(30);
  for (std::size_t k = 0; k < poses.size(); ++k) poses[k].q = yawed(poses[k].q, 12.0 * kDeg * k);
  const TrackRun r = run(log_for("fast_yaw", poses), test_options());
  int tracked = 0;
  for (const auto& x : r.live) tracked += x.status == TrackStatus::kTracking;
  EXPECT_GE(tracked, 27);
  ASSERT_GE(r.trajectory.size(), 27u);
  EXPECT_LT(ate_percent(r), 0.9);  // measured 0.50 %
  const TrajectoryErrors e = evaluate_trajectory(r.trajectory, r.gt, {});
  EXPECT_LT(e.rpe_rot_rmse_deg, 0.85);  // measured 0.50 deg
  // Map points observed on both sides of the seam (u < W/8 in one keyframe, > 7W/8 in another).
  int across = 0;
  for (const auto& p : r.tracker->map().points()) {
    bool left = false, right = false;
    for (const auto& [kf, kp] : p.observations) {
      const float u = r.tracker->map().keyframe(kf).features.pixels[kp].x;
      left |= u < kWidth / 8.0f;
      right |= u > kWidth * 7 / 8.0f;
    }
    across += left && right;
  }
  EXPECT_GT(across, 10);
}

TEST(Tracker, TexturelessStretchIsLostThenRelocalised) {
  const Log360& log = log_for("roam", roam_poses(30));
  const TrackRun r = run(log, test_options(), [](std::size_t i, Frame* f) {
    if (i >= 12 && i < 16) f->image.setTo(cv::Scalar(128, 128, 128));  // lens covered / blank wall
  });
  for (int i = 12; i < 16; ++i) {
    EXPECT_EQ(r.live[i].status, TrackStatus::kLost) << "frame " << i;
    EXPECT_FALSE(r.live[i].T_wc.has_value());
  }
  EXPECT_EQ(r.live[16].status, TrackStatus::kRelocalised);
  EXPECT_EQ(r.live[16].gap_frames, 4);
  int tracked = 0;
  for (std::size_t i = 17; i < r.live.size(); ++i) tracked += r.live[i].status == TrackStatus::kTracking;
  EXPECT_EQ(tracked, static_cast<int>(r.live.size()) - 17);
  EXPECT_EQ(r.trajectory.size(), r.live.size() - 4);
  EXPECT_LT(ate_percent(r), 2.8);  // measured 1.77 % (the relocalised stretch)
}

TEST(Tracker, AllBlackFrameGetsNoPoseAndTrackingResumes) {
  const Log360& log = log_for("roam", roam_poses(30));
  const TrackRun r = run(log, test_options(), [](std::size_t i, Frame* f) {
    if (i == 10) f->image.setTo(cv::Scalar(0, 0, 0));
  });
  EXPECT_EQ(r.live[10].status, TrackStatus::kLost);
  EXPECT_EQ(r.live[10].num_features, 0);
  EXPECT_EQ(r.live[11].status, TrackStatus::kRelocalised);
  EXPECT_EQ(r.live[11].gap_frames, 1);
  for (const auto& p : r.trajectory) EXPECT_TRUE(p.T_wc.is_finite());
  EXPECT_EQ(r.trajectory.size(), r.live.size() - 1);
}

TEST(Tracker, DuplicateTimestampIsRejected) {
  const Log360& log = log_for("roam", roam_poses(30));
  Tracker tracker(test_options());
  tracker.track(log.load_frame(0));
  Frame f = log.load_frame(1);
  f.timestamp = log.frames[0].timestamp;
  try {
    tracker.track(f);
    FAIL() << "duplicate timestamp accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("duplicate"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find(f.name), std::string::npos) << e.what();
  }
}

TEST(Tracker, MapExposesKeyframesPointsAndCovisibility) {
  const Log360& log = log_for("roam", roam_poses(30));
  Tracker tracker(test_options());
  for (std::size_t i = 0; i < log.frames.size(); ++i) tracker.track(log.load_frame(i));
  const Map& map = tracker.map();
  ASSERT_GE(map.num_keyframes(), 3);
  EXPECT_FALSE(map.covisible_keyframes(map.num_keyframes() - 1, 5).empty());
  Points3d X;
  std::vector<Eigen::Vector3f> rgb;
  tracker.map_points(&X, &rgb);
  EXPECT_GT(X.size(), 200u);
  ASSERT_EQ(X.size(), rgb.size());
  for (const auto& p : map.points()) {
    if (p.bad) continue;
    for (const auto& [kf, kp] : p.observations) EXPECT_EQ(map.keyframe(kf).point_ids[kp], p.id);
  }
}

// A frame from a different scene (a corridor of another seed: textured, 800 features,
// nothing of this map in it) gets no pose, and the next real frame is relocalised.
TEST(Tracker, FrameOfAnotherSceneIsLostNotPosed) {
  const Log360& log = log_for("roam", roam_poses(30));
  synth::SynthOptions other = synth_options(30);
  other.seed = 11;
  other.scene = "corridor";
  const auto scene = synth::make_scene(other);
  cv::Mat alien;
  synth::render_erp(*scene, synth::make_trajectory(other, *scene)[5], kWidth, 1, 2, &alien, nullptr);
  const TrackRun r = run(log, test_options(), [&](std::size_t i, Frame* f) {
    if (i == 10) alien.copyTo(f->image);
  });
  EXPECT_GE(r.live[10].num_features, 400);
  EXPECT_EQ(r.live[10].status, TrackStatus::kLost);
  EXPECT_FALSE(r.live[10].T_wc.has_value());
  EXPECT_EQ(r.live[11].status, TrackStatus::kRelocalised);
  for (std::size_t i = 12; i < r.live.size(); ++i) EXPECT_EQ(r.live[i].status, TrackStatus::kTracking) << "frame " << i;
  EXPECT_EQ(r.trajectory.size(), r.live.size() - 1);
  EXPECT_LT(ate_percent(r), kRoamAtePercent);
}

// Kidnapped: after 32 frames the camera is carried 2 m back along its path, to a place
// the map has keyframes of. It must relocalise within two frames and track on accurately.
// (A 2 m jump forward into unmapped space stays lost: relocalisation is P3P against the
// keyframes' points, and 2 m ahead of the last keyframe too few of them match.)
TEST(Tracker, RelocalisesAfterATwoMetreJumpBack) {
  const std::vector<Pose> roam = roam_poses(32);
  std::vector<Pose> poses = roam;
  poses.insert(poses.end(), roam.begin() + 10, roam.begin() + 20);
  ASSERT_GT((roam[31].t - roam[10].t).norm(), 2.0);
  const TrackRun r = run(log_for("jump_back", poses), test_options());
  for (int i = 0; i < 32; ++i) EXPECT_TRUE(r.live[i].T_wc.has_value()) << "frame " << i;
  int first_posed = -1;
  for (int i = 32; i < 34 && first_posed < 0; ++i)
    if (r.live[i].T_wc) first_posed = i;
  ASSERT_GE(first_posed, 32) << "not relocalised within two frames of the jump";
  EXPECT_EQ(r.live[first_posed].status, TrackStatus::kRelocalised);
  for (std::size_t i = first_posed + 1; i < r.live.size(); ++i)
    EXPECT_EQ(r.live[i].status, TrackStatus::kTracking) << "frame " << i;
  EXPECT_GE(r.trajectory.size(), r.live.size() - 2);
  EXPECT_LT(ate_percent(r), 0.7);  // measured 0.36 %
}

// The header promises: same frames + options => same output.
TEST(Tracker, SameFramesGiveTheSameTrajectoryBytes) {
  const Log360& log = log_for("roam", roam_poses(30));
  const TrackRun a = run(log, test_options());
  const TrackRun b = run(log, test_options());
  ASSERT_EQ(a.trajectory.size(), b.trajectory.size());
  for (std::size_t i = 0; i < a.trajectory.size(); ++i) {
    EXPECT_EQ(a.trajectory[i].timestamp, b.trajectory[i].timestamp);
    EXPECT_EQ(0, std::memcmp(a.trajectory[i].T_wc.t.data(), b.trajectory[i].T_wc.t.data(), 3 * sizeof(double))) << i;
    EXPECT_EQ(0, std::memcmp(a.trajectory[i].T_wc.q.coeffs().data(), b.trajectory[i].T_wc.q.coeffs().data(),
                             4 * sizeof(double))) << i;
  }
  ASSERT_EQ(a.live.size(), b.live.size());
  for (std::size_t i = 0; i < a.live.size(); ++i) {
    EXPECT_EQ(a.live[i].status, b.live[i].status) << i;
    EXPECT_EQ(a.live[i].num_tracked, b.live[i].num_tracked) << i;
    EXPECT_EQ(a.live[i].keyframe, b.live[i].keyframe) << i;
  }
  EXPECT_EQ(a.tracker->map().num_keyframes(), b.tracker->map().num_keyframes());
}

}  // namespace
}  // namespace odgs::slam
