// Range samples from a point cloud (splat/range_samples.h): which of the cloud's points a
// view is given as samples of the sparse range term, against the cloud (cell test) and
// against the map's rendered median range.
#include <gtest/gtest.h>

#include <cmath>
#include <memory>

#include "odgs/capture/camera_model.h"
#include "odgs/capture/error.h"
#include "odgs/splat/init.h"
#include "odgs/splat/range_samples.h"
#include "odgs/splat/trainer.h"
#include "shell_scene.h"

using namespace odgs::splat;

namespace {

// A wall of points on the plane z = depth in front of a camera at `origin` looking along +z,
// one point per step over [-half, half]^2.
void add_wall(std::vector<Eigen::Vector3f>* pts, float depth, float half, float step, const Eigen::Vector3f& origin) {
  for (float x = -half; x <= half + 1e-6f; x += step)
    for (float y = -half; y <= half + 1e-6f; y += step) pts->push_back(origin + Eigen::Vector3f(x, y, depth));
}

}  // namespace

TEST(RangeSamples, TheBackOfAWallBehindATexturedOneIsDropped) {
  const odgs::Pinhole cam(64, 64, 64, 64, 128, 128);
  const Eigen::Vector3f o(1.0f, -2.0f, 0.5f);
  const odgs::Pose T_wc(Eigen::Quaterniond::Identity(), o.cast<double>());
  std::vector<Eigen::Vector3f> world;
  add_wall(&world, 2.0f, 0.5f, 0.1f, o);    // near wall: 11 x 11 points, 3.2 px apart: only their discs cover it
  const std::size_t near_count = world.size();
  add_wall(&world, 4.0f, 3.0f, 0.2f, o);    // far wall: 31 x 31, its centre hidden by the near one
  world.push_back(o + Eigen::Vector3f(0, 0, -3));  // behind the pinhole
  world.push_back(o + Eigen::Vector3f(0, 0, 0.1f));  // nearer than min_range
  RangeSampleOptions opt;
  const std::vector<Eigen::Vector3f> s = visible_range_samples(world, neighbour_spacing(world, 3), neighbour_normals(world, 8), cam, T_wc, opt);
  std::size_t near_kept = 0, far_kept = 0, far_hidden_kept = 0;
  for (const Eigen::Vector3f& p : s) {
    EXPECT_GT(p.z(), 0.2f);
    if (std::abs(p.z() - 2.0f) < 1e-4f) ++near_kept;
    if (std::abs(p.z() - 4.0f) < 1e-4f) {
      ++far_kept;
      // a far point whose direction falls on the near wall (with one cell of margin)
      if (std::abs(p.x()) < 0.5f * 2.0f - 0.1f && std::abs(p.y()) < 0.5f * 2.0f - 0.1f) ++far_hidden_kept;
    }
  }
  EXPECT_EQ(near_kept, near_count);    // every point of the front wall is a sample
  EXPECT_EQ(far_hidden_kept, 0u);      // none of the far wall behind it
  EXPECT_GT(far_kept, 800u);           // the far wall around it is (961 - 121 points outside)
  // Camera frame: the samples are relative to the view, not the world.
  EXPECT_NEAR(s.front().z(), 2.0f, 1e-4f);
}

TEST(RangeSamples, AnErpViewSeesAllAroundAndTheSeamIsNoBorder) {
  const odgs::Equirectangular erp(128, 64);
  const odgs::Pose T_wc(Eigen::Quaterniond(Eigen::AngleAxisd(0.7, Eigen::Vector3d::UnitY())), Eigen::Vector3d(3, 0, 0));
  std::vector<Eigen::Vector3f> world;
  for (int i = 0; i < 360; i += 10)
    for (int j = -80; j <= 80; j += 20) {
      const double lon = i * M_PI / 180, lat = j * M_PI / 180;
      const Eigen::Vector3d d(std::cos(lat) * std::sin(lon), -std::sin(lat), std::cos(lat) * std::cos(lon));
      world.push_back((T_wc * (3.0 * d)).cast<float>());
    }
  const std::vector<Eigen::Vector3f> s = visible_range_samples(world, neighbour_spacing(world, 3), neighbour_normals(world, 8), erp, T_wc, RangeSampleOptions{});
  EXPECT_EQ(s.size(), world.size());
  for (const Eigen::Vector3f& p : s) EXPECT_NEAR(p.norm(), 3.0f, 1e-4f);
}

// Behind an ERP camera the near wall straddles the longitude seam: its discs wrap around it
// and hide the far wall on both sides. The near wall's columns are 4 px apart (rows 2 px),
// one column just left of the seam, so the far points just right of it are covered only by
// that column's discs, across the seam.
TEST(RangeSamples, DiscsWrapAroundTheErpSeam) {
  const odgs::Equirectangular erp(512, 256);
  const odgs::Pose T_wc;
  std::vector<Eigen::Vector3f> world;
  for (int k = -4; k <= 5; ++k)
    for (float y = -0.5f; y <= 0.5001f; y += 0.05f) world.emplace_back(-0.01f + 0.1f * k, y, -2.0f);
  for (float x = -1.6f; x <= 1.6001f; x += 0.1f)
    for (float y = -0.8f; y <= 0.8001f; y += 0.05f) world.emplace_back(x + 0.04f, y, -4.0f);
  RangeSampleOptions opt;
  opt.surfel_scale = 0.87;  // disc radius ~2.5 px: the columns' discs just close the gaps between them
  const std::vector<Eigen::Vector3f> s =
      visible_range_samples(world, neighbour_spacing(world, 3), neighbour_normals(world, 8), erp, T_wc, opt);
  std::size_t hidden_kept = 0, far_kept = 0;
  for (const Eigen::Vector3f& p : s)
    if (p.z() < -3.0f) {
      ++far_kept;
      if (std::abs(p.x()) < 0.7f && std::abs(p.y()) < 0.9f) ++hidden_kept;  // inside the near wall's shadow
    }
  EXPECT_EQ(hidden_kept, 0u);
  EXPECT_GT(far_kept, 300u);
}

// A floor seen at grazing angles from 0.8 m: the discs' far edges keep it (a disc hides
// only what lies beyond its own extent), so nearly all of it stays.
TEST(RangeSamples, AGrazingFloorIsNotItsOwnOccluder) {
  const odgs::Equirectangular erp(256, 128);
  const odgs::Pose T_wc;
  std::vector<Eigen::Vector3f> world;
  for (float x = -8.0f; x <= 8.0001f; x += 0.2f)
    for (float z = -8.0f; z <= 8.0001f; z += 0.2f) world.emplace_back(x + 0.01f, 0.8f, z + 0.013f);  // y down: the floor
  const std::vector<Eigen::Vector3f> s = visible_range_samples(world, neighbour_spacing(world, 3), neighbour_normals(world, 8), erp, T_wc, RangeSampleOptions{});
  EXPECT_GT(static_cast<double>(s.size()), 0.97 * world.size()) << s.size() << " of " << world.size();
}

TEST(RangeSamples, PointsBehindTheMapsSurfaceAreDropped) {
  const odgs::Pinhole cam(8, 8, 8, 8, 16, 16);
  std::vector<float> median(16 * 16, 2.0f);
  for (int x = 0; x < 16; ++x) median[0 * 16 + x] = 0.0f;  // no surface in the top row
  const std::vector<Eigen::Vector3f> s = {
      {0, 0, 2.4f},        // centre: 2.4 <= 1.25 x 2: kept
      {0, 0, 2.6f},        // centre: behind the surface: dropped
      {0, -7.9f, 8.0f},    // top row (v = 0.1), no surface: kept at any range
      {0, 0, -1.0f},       // behind the camera: dropped
  };
  RangeSampleOptions opt;
  const std::vector<Eigen::Vector3f> kept = filter_by_rendered_range(s, cam, median.data(), opt);
  ASSERT_EQ(kept.size(), 2u);
  EXPECT_FLOAT_EQ(kept[0].z(), 2.4f);
  EXPECT_FLOAT_EQ(kept[1].z(), 8.0f);
  opt.map_margin = 0.1;
  EXPECT_EQ(filter_by_rendered_range(s, cam, median.data(), opt).size(), 1u);
}

TEST(RangeSamples, OptionsNameTheirKey) {
  RangeSampleOptions o;
  o.max_surfel_deg = 0;
  EXPECT_THROW(
      try { o.check(); } catch (const odgs::InputError& e) {
        EXPECT_NE(std::string(e.what()).find("train.range_samples.max_surfel_deg"), std::string::npos);
        throw;
      },
      odgs::InputError);
  o = RangeSampleOptions{};
  o.map_margin = std::nan("");
  EXPECT_THROW(o.check(), odgs::InputError);
}

// Through the Trainer: an opaque shell of Gaussians at range 2 around an ERP view; of the
// view's samples at 2.2 and 3.0, the check at map_check_iteration (scaled to the schedule)
// drops those behind the shell and keeps the others, once.
TEST(RangeSamples, TheTrainerChecksItsSamplesAgainstTheMapOnSchedule) {
  TrainerOptions to;
  to.render.threads = 1;
  to.loss.depth_weight = 0.1f;
  to.range_samples.map_check_iteration = 3000;  // of 30000: iteration 10 of a 100-iteration schedule
  to.densify.start_iteration = 0;
  to.densify.stop_iteration = 0;               // nothing else changes the shell
  to.weight_prune_interval = 0;
  auto trainer = odgs::splat::testing::shell_trainer(to, 1500, 0.95f);
  Trainer& tr = *trainer;
  tr.set_schedule_length(100);
  tr.add_view(odgs::splat::testing::shell_view(tr, "shell.png"));
  std::vector<Eigen::Vector3f> samples;
  for (int k = 0; k < 40; ++k) {
    const double lon = (k + 0.5) * 2 * M_PI / 40;  // none exactly on the seam
    samples.emplace_back(float(std::sin(lon)), 0.0f, float(std::cos(lon)));
    samples.back() *= (k % 2 == 0) ? 2.2f : 3.0f;
  }
  tr.set_view_depth_points(0, samples);
  for (int it = 1; it < 10; ++it) tr.step();
  EXPECT_EQ(tr.views()[0].depth_points.size(), 40u);  // not before its iteration
  tr.step();
  ASSERT_EQ(tr.views()[0].depth_points.size(), 20u);
  for (const Eigen::Vector3f& p : tr.views()[0].depth_points) EXPECT_NEAR(p.norm(), 2.2f, 1e-5f);
  EXPECT_EQ(tr.range_samples_dropped(), 20u);
  // Once: samples behind the shell given later stay.
  tr.set_view_depth_points(0, samples);
  for (int it = 0; it < 20; ++it) tr.step();
  EXPECT_EQ(tr.range_samples_dropped(), 20u);
  EXPECT_EQ(tr.views()[0].depth_points.size(), 40u);
}
