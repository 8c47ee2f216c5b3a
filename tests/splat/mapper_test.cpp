// IncrementalMapper on the procedural room rendered at exact poses: insertion only where
// the map does not explain a keyframe, pose updates keep the photometric correction, the
// metric rescale, bounded views, and held-out pose refinement against the map.
#include <gtest/gtest.h>

#include <unistd.h>

#include <cmath>
#include <filesystem>

#include "odgs/capture/error.h"
#include "odgs/splat/dataset.h"
#include "odgs/splat/map_checkpoint.h"
#include "odgs/splat/mapper.h"
#include "odgs/splat/metrics.h"
#include "odgs/synth/synth.h"
#include "mapper_room.h"

namespace odgs::splat {
namespace {

constexpr int kW = 128;

const testing::MapperRoom& room() { return testing::mapper_room(kW, 12); }

MapperFrame frame_at(int k, bool keyframe) { return testing::mapper_room_frame(room(), kW, k, keyframe); }

TrainerOptions trainer_options() {
  TrainerOptions o;
  o.render.threads = 2;
  return o;
}

TEST(IncrementalMapper, InsertsOnlyWhereTheMapDoesNotExplainTheKeyframe) {
  MapperOptions mo;
  mo.insert_spacing_deg = 2 * 360.0 / kW;  // 2 px
  IncrementalMapper m(mo, trainer_options(), make_rasterizer("cpu"));
  const InsertStats first = m.add_frame(frame_at(0, true));
  // An empty map explains nothing: every sample is unexplained and gets a depth from the points.
  EXPECT_EQ(first.unexplained, first.candidates);
  EXPECT_GT(first.from_point_depth, first.candidates * 7 / 10);
  EXPECT_EQ(first.from_point_depth + first.from_coarse_depth + first.no_depth + first.budget_limited, first.unexplained);
  EXPECT_EQ(first.from_map_depth, 0u);
  EXPECT_EQ(m.model().size(), first.added());
  // Samples are uniform on the sphere: fewer than the W/s x H/s grid (about 2/pi of it).
  EXPECT_LT(first.candidates, static_cast<std::size_t>(0.7 * (kW / 2) * (kW / 4)));
  m.optimise(150);
  // The same place again: the fitted map explains most of it, so little is added.
  const InsertStats again = m.add_frame(frame_at(0, true));
  EXPECT_LT(again.added(), first.added() / 3) << "re-inserting what the map already holds";
  EXPECT_GT(again.from_map_depth, 0u);  // where the map is opaque but wrong, its own depth is used
  // A non-keyframe adds nothing.
  const InsertStats none = m.add_frame(frame_at(2, false));
  EXPECT_EQ(none.added(), 0u);
  EXPECT_EQ(m.num_views(), 3u);  // frame 0 twice: a view per add_frame
}

TEST(IncrementalMapper, FrontEndUpdatesKeepTheCorrectionAndRescaleScalesEverything) {
  MapperOptions mo;
  mo.pose_warmup_iterations = 0;
  IncrementalMapper m(mo, trainer_options(), make_rasterizer("cpu"));
  m.add_frame(frame_at(0, true));
  m.add_frame(frame_at(3, true));
  m.optimise(60);
  const Pose corr = m.view_state(1).T_correction;
  EXPECT_GT((corr.t.norm() + rotation_angle(corr.q, Eigen::Quaterniond::Identity())), 0.0)
      << "the pose correction of view 1 was never optimised";
  EXPECT_EQ(m.view_state(0).T_correction.t.norm(), 0.0);  // view 0 is the gauge
  Pose moved = room().poses[3];
  moved.t += Eigen::Vector3d(0.05, 0, 0);
  m.update_frontend_pose(3, moved);
  const Pose expect = moved * corr;
  EXPECT_LT((m.view_pose(1).t - expect.t).norm(), 1e-12);
  const std::vector<float> mean_before = m.model().mean;
  const Pose pose_before = m.view_pose(1);
  m.apply_scale(2.0);
  for (std::size_t i = 0; i < mean_before.size(); i += 97) EXPECT_FLOAT_EQ(m.model().mean[i], 2.0f * mean_before[i]);
  EXPECT_LT((m.view_pose(1).t - 2.0 * pose_before.t).norm(), 1e-9);
  EXPECT_LT(rotation_angle(m.view_pose(1).q, pose_before.q), 1e-12);
}

TEST(IncrementalMapper, PositionRateIsMeasuredInTheScenesDepth) {
  MapperOptions mo;
  ASSERT_TRUE(mo.mean_lr_per_range);  // the default
  IncrementalMapper m(mo, trainer_options(), make_rasterizer("cpu"));
  m.add_frame(frame_at(0, true));
  m.add_frame(frame_at(4, true));
  // The median over the views of the median range of the points each sees.
  const float depth = scene_depth(m.trainer().views());
  EXPECT_GT(depth, 0.5f);
  EXPECT_FLOAT_EQ(m.mean_lr_length(), depth);
  EXPECT_NE(m.mean_lr_length(), m.trainer().extent());  // not the camera spread
  m.apply_scale(2.0);  // metric scaling scales the views' points, and so the length
  EXPECT_NEAR(m.mean_lr_length(), 2.0f * depth, 1e-5f * depth);
  // Off: the extent, as the trainer's rate.
  mo.mean_lr_per_range = false;
  IncrementalMapper plain(mo, trainer_options(), make_rasterizer("cpu"));
  plain.add_frame(frame_at(0, true));
  plain.add_frame(frame_at(4, true));
  EXPECT_FLOAT_EQ(plain.mean_lr_length(), plain.trainer().extent());
}

// A camera 1 m above a floor (world = camera axes, y down: floor n = -y, d = 1) whose only
// points are 10 m away and all above the horizon: without the floor bound the downward rays
// get the coarse depth of those points (far below the floor); with it every Gaussian is on
// or above the floor, the downward rays without depth are placed on it.
struct FloorInsert {
  InsertStats stats;
  double lowest = 0;  // smallest signed height above the floor of any inserted mean
  double highest_below_horizon = -1e9;  // of the means of rays >= 10 deg below the horizon
  std::size_t on_floor = 0;             // means within 1 cm of the floor
};
// A grey 64x32 keyframe at the origin (world = camera axes) seeing 400 points 10 m away at
// latitudes lat0_deg, lat0_deg + 10, ... (`bands` of them) around the whole circle.
MapperFrame keyframe_with_far_points(const std::string& name, double lat0_deg, int bands) {
  MapperFrame f;
  f.name = name;
  f.camera = std::make_shared<Equirectangular>(64, 32);
  f.rgb.assign(64 * 32 * 3, 0.5f);
  f.keyframe = true;
  for (int k = 0; k < 400; ++k) {
    const double lon = 2 * M_PI * k / 400.0, lat = (lat0_deg + (k % bands) * 10) * M_PI / 180.0;
    f.points_w.emplace_back(10 * std::cos(lat) * std::sin(lon), -10 * std::sin(lat), 10 * std::cos(lat) * std::cos(lon));
    f.points_rgb.emplace_back(0.5f, 0.5f, 0.5f);
    f.points_new.push_back(0);
  }
  return f;
}

FloorInsert insert_over_floor(bool floor_bound, bool hand_floor, double floor_angle_deg = 0) {
  MapperOptions mo;
  mo.floor_bound = floor_bound;
  mo.coarse_depth_max_angle_deg = 60.0;  // reaches down from the upper hemisphere's points
  mo.floor_reach = 0;  // the plane holds everywhere (the reach has its own test)
  IncrementalMapper m(mo, trainer_options(), make_rasterizer("cpu"));
  MapperFrame f = keyframe_with_far_points("floor.png", 5, 7);  // 5..65 deg up
  // The floor, optionally tilted about x (a bad fit must still bound: the plane is the plane).
  const double a = floor_angle_deg * M_PI / 180.0;
  const Eigen::Vector3d n(0, -std::cos(a), std::sin(a));
  if (hand_floor) f.floor_w = Eigen::Vector4d(n.x(), n.y(), n.z(), 1.0);
  FloorInsert r;
  r.stats = m.add_frame(f);
  const GaussianModel& g = m.model();
  r.lowest = 1e9;
  for (std::size_t i = 0; i < g.size(); ++i) {
    const Eigen::Vector3d x(g.mean[3 * i], g.mean[3 * i + 1], g.mean[3 * i + 2]);
    const double h = n.dot(x) + 1.0;
    r.lowest = std::min(r.lowest, h);
    if (std::abs(h) < 0.01) ++r.on_floor;
    if (x.y() / x.norm() > std::sin(10 * M_PI / 180)) r.highest_below_horizon = std::max(r.highest_below_horizon, h);
  }
  return r;
}

TEST(IncrementalMapper, FloorBoundKeepsInsertedGaussiansOnOrAboveTheFloor) {
  const FloorInsert without = insert_over_floor(false, true);
  EXPECT_LT(without.lowest, -3.0) << "the test scene should put coarse-depth Gaussians under the floor";
  EXPECT_EQ(without.stats.from_floor + without.stats.floor_clamped, 0u);
  const FloorInsert no_plane = insert_over_floor(true, false);  // bound on, but no plane handed over
  EXPECT_LT(no_plane.lowest, -3.0);
  const FloorInsert with = insert_over_floor(true, true);
  EXPECT_GT(with.lowest, -1e-4);
  EXPECT_GT(with.stats.floor_clamped, 30u);   // coarse depths beyond the floor brought onto it
  EXPECT_GT(with.stats.from_floor, 4u);       // rays with no point within 60 deg: placed on the floor
  EXPECT_LT(with.highest_below_horizon, 0.01);  // every ray well below the horizon ends on the floor
  EXPECT_GE(with.on_floor, with.stats.floor_clamped + with.stats.from_floor);
  EXPECT_EQ(with.stats.added(), with.stats.from_point_depth + with.stats.from_coarse_depth + with.stats.from_floor);
  // A tilted plane bounds just the same.
  EXPECT_GT(insert_over_floor(true, true, 15.0).lowest, -1e-4);
}

// Two rings of points 10 m away at latitude +20 and -20 deg, nothing else, coarse depth
// reaching 40 deg: a ray within 15 deg of the equator sees both rings around it (its coarse
// depth interpolates), a ray more than 25 deg above (below) it has points only below (above)
// it: its depth extrapolates past the ring's edge, like the sky above a wall top. Returns the
// inserted Gaussians' alpha by latitude band of their mean as seen from the camera.
struct RingInsert {
  InsertStats stats;
  std::vector<float> alpha_between;  // |lat| < 15 deg
  std::vector<float> alpha_beyond;   // |lat| > 25 deg
};
RingInsert insert_between_rings(float extrapolated_opacity) {
  MapperOptions mo;
  mo.coarse_depth_max_angle_deg = 40.0;
  mo.insert_spacing_deg = 3 * 360.0 / 64;  // every 3rd pixel of the 64-px keyframe: rows at 14, -3, 31, 48 deg ...
  mo.extrapolated_opacity = extrapolated_opacity;
  IncrementalMapper m(mo, trainer_options(), make_rasterizer("cpu"));
  MapperFrame f = keyframe_with_far_points("rings.png", 0, 1);
  f.points_w.clear(), f.points_rgb.clear(), f.points_new.clear();
  for (int k = 0; k < 400; ++k) {
    const double lon = 2 * M_PI * (k / 2) / 200.0, lat = (k % 2 ? 20.0 : -20.0) * M_PI / 180.0;
    f.points_w.emplace_back(10 * std::cos(lat) * std::sin(lon), -10 * std::sin(lat), 10 * std::cos(lat) * std::cos(lon));
    f.points_rgb.emplace_back(0.5f, 0.5f, 0.5f);
    f.points_new.push_back(0);
  }
  RingInsert r;
  r.stats = m.add_frame(f);
  const GaussianModel& g = m.model();
  for (std::size_t i = 0; i < g.size(); ++i) {
    const Eigen::Vector3d x(g.mean[3 * i], g.mean[3 * i + 1], g.mean[3 * i + 2]);
    const double lat = std::asin(-x.y() / x.norm()) * 180.0 / M_PI;
    if (std::abs(lat) < 15) r.alpha_between.push_back(sigmoid(g.opacity[i]));
    if (std::abs(lat) > 25) r.alpha_beyond.push_back(sigmoid(g.opacity[i]));
  }
  return r;
}

TEST(IncrementalMapper, DepthsExtrapolatedPastThePointsGoInAsFaintSeeds) {
  const RingInsert faint = insert_between_rings(0.03f);
  ASSERT_GT(faint.alpha_between.size(), 30u);
  ASSERT_GT(faint.alpha_beyond.size(), 20u);
  for (float a : faint.alpha_between) EXPECT_NEAR(a, 0.5f, 1e-4f);  // surrounded: interpolated, insert_opacity
  for (float a : faint.alpha_beyond) EXPECT_NEAR(a, 0.03f, 1e-4f);  // one-sided: a faint seed
  EXPECT_EQ(faint.stats.coarse_extrapolated, faint.alpha_beyond.size() + 0u);
  EXPECT_LE(faint.stats.coarse_extrapolated, faint.stats.from_coarse_depth);
  // 0: not inserted at all (no depth); insert_opacity: like any other coarse depth.
  const RingInsert none = insert_between_rings(0.0f);
  EXPECT_EQ(none.alpha_beyond.size(), 0u);
  EXPECT_EQ(none.stats.coarse_extrapolated, 0u);
  EXPECT_EQ(none.alpha_between.size(), faint.alpha_between.size());
  EXPECT_EQ(none.stats.no_depth, faint.stats.no_depth + faint.stats.coarse_extrapolated);
  const RingInsert plain = insert_between_rings(0.5f);
  EXPECT_EQ(plain.alpha_beyond.size(), faint.alpha_beyond.size());
  for (float a : plain.alpha_beyond) EXPECT_NEAR(a, 0.5f, 1e-4f);
}

// The candidate spacing is an angle: a keyframe at 64, 128 or 256 px is sampled at the same
// rays per steradian (strides 1, 2, 4 px for 5.625 deg), not 4x as many per doubling.
TEST(IncrementalMapper, InsertionSamplesTheSphereAlikeAtAnyResolution) {
  std::vector<std::size_t> candidates;
  for (int w : {64, 128, 256}) {
    MapperOptions mo;
    mo.insert_spacing_deg = 5.625;
    IncrementalMapper m(mo, trainer_options(), make_rasterizer("cpu"));
    MapperFrame f;
    f.name = "grey.png";
    f.camera = std::make_shared<Equirectangular>(w, w / 2);
    f.rgb.assign(static_cast<std::size_t>(w) * (w / 2) * 3, 0.5f);
    f.keyframe = true;
    candidates.push_back(m.add_frame(f).candidates);
  }
  EXPECT_NEAR(double(candidates[0]), 64.0 * 32 * 2 / M_PI, 0.05 * candidates[0]);  // the sphere at one sample per pixel
  EXPECT_NEAR(double(candidates[1]), double(candidates[0]), 0.05 * candidates[0]);
  EXPECT_NEAR(double(candidates[2]), double(candidates[0]), 0.05 * candidates[0]);
}

// A pinhole keyframe's spacing is measured by its centre pixel's angle (1/32 rad for f = 32
// px): that spacing samples every pixel, twice it every second one in each direction.
TEST(IncrementalMapper, PinholeKeyframesAreSampledByTheirPixelAngle) {
  std::vector<std::size_t> candidates;
  for (double pixels : {1.0, 2.0}) {
    MapperOptions mo;
    mo.insert_spacing_deg = pixels * std::atan(1.0 / 32) * 180.0 / M_PI;
    IncrementalMapper m(mo, trainer_options(), make_rasterizer("cpu"));
    MapperFrame f;
    f.name = "pinhole.png";
    f.camera = std::make_shared<Pinhole>(32, 32, 32, 32, 64, 64);
    f.rgb.assign(64 * 64 * 3, 0.5f);
    f.keyframe = true;
    candidates.push_back(m.add_frame(f).candidates);
  }
  EXPECT_EQ(candidates[0], 64u * 64u);
  EXPECT_EQ(candidates[1], 32u * 32u);
}

// Gaussians inserted before the floor was known (or grown under it) are moved onto it along
// the nearest view's ray when a keyframe brings the plane, shrunk with the range.
TEST(IncrementalMapper, GaussiansUnderALaterFloorAreMovedOntoIt) {
  MapperOptions mo;
  mo.coarse_depth_max_angle_deg = 60.0;
  mo.floor_reach = 0;
  IncrementalMapper m(mo, trainer_options(), make_rasterizer("cpu"));
  // 10 m away in every direction (-65..65 deg): most downward rays end under the floor.
  MapperFrame f = keyframe_with_far_points("a.png", -65, 14);
  m.add_frame(f);  // no floor yet
  const Eigen::Vector3d n(0, -1, 0);  // 1 m under the camera (y down)
  auto lowest = [&] {
    double h = 1e9;
    for (std::size_t i = 0; i < m.model().size(); ++i)
      h = std::min(h, n.y() * m.model().mean[3 * i + 1] + 1.0);
    return h;
  };
  ASSERT_LT(lowest(), -3.0);
  const GaussianModel before = m.model();
  f.name = "b.png";
  f.frame_index = 1;
  f.floor_w = Eigen::Vector4d(0, -1, 0, 1.0);
  m.add_frame(f);
  EXPECT_GE(lowest(), -mo.floor_tolerance - 1e-5);
  EXPECT_GT(m.floor_moved(), 20u);
  // A moved Gaussian keeps its direction from the camera and shrinks with its range.
  std::size_t checked = 0;
  for (std::size_t i = 0; i < before.size(); ++i) {
    const Eigen::Vector3f x0(before.mean[3 * i], before.mean[3 * i + 1], before.mean[3 * i + 2]);
    const Eigen::Vector3f x1(m.model().mean[3 * i], m.model().mean[3 * i + 1], m.model().mean[3 * i + 2]);
    if ((x0 - x1).norm() < 1e-6f) continue;
    EXPECT_NEAR(x1.y(), 1.0f, 1e-4f);  // on the floor
    EXPECT_GT(x0.normalized().dot(x1.normalized()), 0.99999f);
    EXPECT_NEAR(m.model().log_scale[3 * i] - before.log_scale[3 * i], std::log(x1.norm() / x0.norm()), 1e-4);
    ++checked;
  }
  EXPECT_EQ(checked, m.floor_moved());
}

// floor_reach: the floor holds only near where the robot has stood. Gaussians under the
// floor whose ray meets it within the reach are moved onto it; the others (a lower level
// seen past a step) stay where they are, and insertion past the reach is not clamped.
TEST(IncrementalMapper, FloorRulesHoldOnlyWithinTheFloorReach) {
  const double reach = 2.0;  // view heights: the camera is 1 m above the floor
  const double min_depression = std::atan(1.0 / reach);  // rays steeper than this meet the floor within reach
  MapperOptions mo;
  mo.coarse_depth_max_angle_deg = 60.0;
  mo.floor_reach = reach;
  IncrementalMapper m(mo, trainer_options(), make_rasterizer("cpu"));
  MapperFrame f = keyframe_with_far_points("a.png", -65, 14);
  m.add_frame(f);  // no floor yet: Gaussians 10 m away, many under the later floor
  f.name = "b.png";
  f.frame_index = 1;
  f.floor_w = Eigen::Vector4d(0, -1, 0, 1.0);
  m.add_frame(f);
  EXPECT_GT(m.floor_moved(), 10u);
  std::size_t kept_below = 0, steep = 0;
  for (std::size_t i = 0; i < m.model().size(); ++i) {
    const Eigen::Vector3d x(m.model().mean[3 * i], m.model().mean[3 * i + 1], m.model().mean[3 * i + 2]);
    const double h = 1.0 - x.y(), depression = std::asin(x.y() / x.norm());  // y down
    if (depression > min_depression + 0.02) {
      ++steep;
      EXPECT_GE(h, -mo.floor_tolerance - 1e-5) << "a steep ray's Gaussian left under the floor within reach";
    } else if (depression < min_depression - 0.02 && h < -mo.floor_tolerance) {
      ++kept_below;  // beyond the reach: not pulled up
    }
  }
  EXPECT_GT(steep, 10u);
  EXPECT_GT(kept_below, 10u) << "Gaussians past the reach should stay below the plane";
  // Insertion: with the plane known from the first keyframe, rays meeting the floor past the
  // reach keep their (coarse) depth below it; steeper ones end on the floor.
  MapperOptions mi = mo;
  IncrementalMapper ins(mi, trainer_options(), make_rasterizer("cpu"));
  MapperFrame g = keyframe_with_far_points("c.png", 5, 7);  // points 5..65 deg up only
  g.floor_w = Eigen::Vector4d(0, -1, 0, 1.0);
  ins.add_frame(g);
  std::size_t past_reach_below = 0;
  for (std::size_t i = 0; i < ins.model().size(); ++i) {
    const Eigen::Vector3d x(ins.model().mean[3 * i], ins.model().mean[3 * i + 1], ins.model().mean[3 * i + 2]);
    const double depression = std::asin(x.y() / x.norm());
    if (depression > min_depression + 0.02) {
      EXPECT_LT(x.y(), 1.0 + 1e-4) << "inserted under the floor within reach";
    } else if (x.y() > 1.0 + 1e-3) {
      ++past_reach_below;
    }
  }
  EXPECT_GT(past_reach_below, 10u);
  MapperOptions bad = mo;
  bad.floor_reach = -1;
  EXPECT_THROW(bad.check(), InputError);
}

TEST(IncrementalMapper, ViewsStayWithinTheirBound) {
  MapperOptions mo;
  mo.max_views = 4;
  IncrementalMapper m(mo, trainer_options(), make_rasterizer("cpu"));
  m.add_frame(frame_at(0, true));
  for (int k = 1; k < 9; ++k) {
    m.add_frame(frame_at(k, k == 5));
    m.optimise(2);
  }
  // 4 views + keyframes beyond the bound are kept (they are never dropped).
  EXPECT_LE(m.num_views(), 5u);
  EXPECT_EQ(m.view_state(0).frame_index, 0);
  EXPECT_EQ(m.view_state(m.num_views() - 1).frame_index, 8);
  EXPECT_EQ(m.views_removed(), 9u - m.num_views());
}

TEST(IncrementalMapper, RefinePoseMovesAPerturbedHeldOutPoseOntoTheMap) {
  IncrementalMapper m(MapperOptions{}, trainer_options(), make_rasterizer("cpu"));
  m.add_frame(frame_at(0, true));
  m.add_frame(frame_at(2, true));
  m.add_frame(frame_at(4, true));
  m.optimise(300);
  const MapperFrame held = frame_at(3, false);
  Pose start = held.T_wc;
  start.t += Eigen::Vector3d(0.12, -0.06, 0.04);  // a few pixels at 128 x 64
  start.q = start.q * Eigen::Quaterniond(Eigen::AngleAxisd(0.04, Eigen::Vector3d(0.3, 1, 0.2).normalized()));
  PoseRefineOptions po;
  po.iterations = 80;
  po.downscale = 1;
  PoseRefineResult res;
  const Pose refined = m.refine_pose(*held.camera, held.rgb, start, po, &res);
  ASSERT_TRUE(res.accepted);
  EXPECT_LT(res.final_loss, res.initial_loss);
  const double err0 = (start.t - held.T_wc.t).norm(), err1 = (refined.t - held.T_wc.t).norm();
  EXPECT_LT(err1, 0.7 * err0) << "translation error " << err0 << " -> " << err1;
  EXPECT_LT(rotation_angle(refined.q, held.T_wc.q), rotation_angle(start.q, held.T_wc.q));
}

TEST(IncrementalMapper, ViewFromFrameChecksItsInput) {
  Frame f;
  f.name = "x.png";
  EXPECT_THROW(view_from_frame(f, Pose()), odgs::InputError);  // no camera
  f.camera = std::make_shared<Equirectangular>(64, 32);
  f.image = cv::Mat(32, 64, CV_8UC3, cv::Scalar(0, 128, 255));
  const View v = view_from_frame(f, Pose());
  EXPECT_EQ(v.width(), 64);
  EXPECT_FLOAT_EQ(v.rgb[0], 1.0f);  // BGR -> RGB
  f.image = cv::Mat(30, 64, CV_8UC3);
  EXPECT_THROW(view_from_frame(f, Pose()), odgs::InputError);  // size differs from the camera
  f.image = cv::Mat(32, 64, CV_8UC3);
  Pose bad;
  bad.t.x() = std::nan("");
  EXPECT_THROW(view_from_frame(f, bad), odgs::InputError);
}

}  // namespace
}  // namespace odgs::splat

namespace odgs::splat {
namespace {

std::vector<float> all_parameters(const GaussianModel& m) {
  std::vector<float> v;
  for (int p = 0; p < kNumParams; ++p) {
    const auto& b = m.buffer(static_cast<Param>(p));
    v.insert(v.end(), b.begin(), b.end());
  }
  return v;
}

void continue_mapping(IncrementalMapper* m) {
  m->add_frame(frame_at(5, false));
  m->optimise(25);
  m->add_frame(frame_at(6, true));
  m->optimise(25);
}

TEST(IncrementalMapper, ResumedFromItsCheckpointFileContinuesExactlyAsTheOriginal) {
  MapperOptions mo;
  mo.densify_interval = 20;  // densification rounds before and after the checkpoint
  mo.densify_start = 10;
  mo.recent_views = 2;  // replay of older views (the mapper's rng, the views' loss and age) after the checkpoint
  IncrementalMapper original(mo, trainer_options(), make_rasterizer("cpu"));
  for (int k : {0, 2, 4}) {
    original.add_frame(frame_at(k, k != 2));
    original.optimise(30);
  }
  const std::string path = (std::filesystem::temp_directory_path() /
                            ("odgs_mapper_resume_" + std::to_string(::getpid()) + ".odgs")).string();
  save_checkpoint(path, original.checkpoint());
  const MapCheckpoint loaded = load_checkpoint(path);
  std::filesystem::remove(path);
  ASSERT_TRUE(loaded.training.has_value());
  EXPECT_GT(loaded.training->adam_steps, 0);
  ASSERT_TRUE(loaded.views.front().state.has_value());

  IncrementalMapper resumed(mo, trainer_options(), make_rasterizer("cpu"));
  resumed.restore(loaded);
  EXPECT_EQ(resumed.trainer().optimizer().steps(), original.trainer().optimizer().steps());
  EXPECT_EQ(resumed.trainer().optimizer().exp_avg_sq(Param::kMean), original.trainer().optimizer().exp_avg_sq(Param::kMean));
  continue_mapping(&original);
  continue_mapping(&resumed);
  ASSERT_EQ(resumed.model().size(), original.model().size());
  EXPECT_TRUE(all_parameters(resumed.model()) == all_parameters(original.model()))
      << "the resumed mapper's model differs from the uninterrupted one's";
  for (std::size_t i = 0; i < original.num_views(); ++i)
    EXPECT_EQ(resumed.view_pose(i).t, original.view_pose(i).t) << "view " << i;

  // Without the optimiser state (an older checkpoint) Adam restarts: the run diverges, which
  // is what the state is for.
  MapCheckpoint old_format = loaded;
  old_format.training.reset();
  for (auto& v : old_format.views) v.state.reset();
  IncrementalMapper restarted(mo, trainer_options(), make_rasterizer("cpu"));
  restarted.restore(old_format);
  EXPECT_EQ(restarted.trainer().optimizer().steps(), 0);
  continue_mapping(&restarted);
  EXPECT_FALSE(all_parameters(restarted.model()) == all_parameters(original.model()));
}

}  // namespace
}  // namespace odgs::splat
