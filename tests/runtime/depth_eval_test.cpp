// Map geometry evaluation (splat::DepthErrorAccumulator, `odgs eval depth` as library code):
// exact splits of known errors, and on a generated log a map of small Gaussians on the
// surfaces scores ~0 while the same map seen at a wrong scale scores that scale's error.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <unistd.h>

#include <cmath>
#include <filesystem>

#include "depth_json.h"
#include "map_depth_eval.h"
#include "odgs/capture/error.h"
#include "odgs/splat/gaussian_model.h"
#include "odgs/synth/synth.h"

namespace odgs::runtime {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;

// A render whose expected range is gt x (1 + e) with e set per row, alpha 0.8 (row 0: 0.3,
// an empty ray).
splat::RenderOutput fake_render(int W, int H, const cv::Mat& gt, const std::vector<float>& e_of_row) {
  splat::RenderOutput r;
  r.width = W, r.height = H;
  r.alpha.assign(static_cast<std::size_t>(W) * H, 0.8f);
  r.depth.assign(r.alpha.size(), 0.0f);
  for (int y = 0; y < H; ++y)
    for (int x = 0; x < W; ++x) {
      const std::size_t p = static_cast<std::size_t>(y) * W + x;
      if (y == 0) r.alpha[p] = 0.3f;
      r.depth[p] = r.alpha[p] * gt.at<float>(y, x) * (1.0f + e_of_row[y]);
    }
  return r;
}

TEST(DepthEval, SplitsByLatitudeAndRange) {
  const int W = 12, H = 6;  // rows at latitudes 75, 45, 15, -15, -45, -75 deg
  cv::Mat gt(H, W, CV_32F, cv::Scalar(3.0f));
  gt.row(3).setTo(1.0f);           // near rows
  gt.at<float>(2, 5) = 0.0f;       // no hit: never counted
  const std::vector<float> e = {0.5f, 0.02f, -0.04f, 0.08f, -0.16f, 0.32f};
  splat::DepthErrorAccumulator acc(0.5f, 2.0);
  acc.add(fake_render(W, H, gt, e), gt, 1.0, "f0");
  const splat::DepthErrorReport r = acc.report();
  EXPECT_EQ(r.frames, 1u);
  EXPECT_EQ(r.empty_rays, static_cast<std::size_t>(W));  // row 0, alpha 0.3
  EXPECT_EQ(r.all.pixels, static_cast<std::size_t>(5 * W - 1));
  EXPECT_NEAR(r.bands[int(splat::LatBand::kAbove30to60)].median, 0.02, 1e-6);
  EXPECT_EQ(r.bands[int(splat::LatBand::kAbove60)].pixels, 0u);
  // rows 2 (11 px at 0.04, one no-hit) and 3 (12 px at 0.08): the upper median is 0.08
  EXPECT_NEAR(r.bands[int(splat::LatBand::kEquator30)].median, 0.08, 1e-6);
  EXPECT_NEAR(r.bands[int(splat::LatBand::kEquator30)].p90, 0.08, 1e-6);
  EXPECT_NEAR(r.bands[int(splat::LatBand::kBelow30to60)].median, 0.16, 1e-6);
  EXPECT_NEAR(r.bands[int(splat::LatBand::kBelow30to60)].median_signed, -0.16, 1e-6);  // too near
  EXPECT_NEAR(r.bands[int(splat::LatBand::kBelow60)].median, 0.32, 1e-6);
  EXPECT_NEAR(r.bands[int(splat::LatBand::kBelow60)].median_signed, 0.32, 1e-6);  // too far
  // The bias keeps the sign the median error drops: all rays, signed -0.16 .. 0.32, sorted
  // -0.16 (12) -0.04 (11) 0.02 (12) 0.08 (12) 0.32 (12): the 30th of 59 is 0.02.
  EXPECT_NEAR(r.all.median_signed, 0.02, 1e-6);
  EXPECT_NEAR(r.all.median, 0.08, 1e-6);  // |e|: 0.02 (12) 0.04 (11) 0.08 (12) 0.16 (12) 0.32 (12)
  EXPECT_EQ(r.below_30.pixels, static_cast<std::size_t>(2 * W));
  EXPECT_NEAR(r.near.median, 0.08, 1e-6);
  EXPECT_EQ(r.near.pixels, static_cast<std::size_t>(W));
  // Depth edges: rows 2-4 (next to the near row 3) and row 1 around the no-hit pixel (2, 5).
  EXPECT_EQ(r.edges.pixels, static_cast<std::size_t>(3 + 11 + 12 + 12));
  EXPECT_EQ(r.edges.pixels + r.surfaces.pixels, r.all.pixels);
  EXPECT_NEAR(r.edges.median, 0.08, 1e-6);
  EXPECT_NEAR(r.surfaces.median, 0.32, 1e-6);  // 9 px of row 1 at 0.02, 12 of row 5 at 0.32
  ASSERT_EQ(r.per_frame.size(), 1u);
  EXPECT_EQ(r.per_frame[0].pixels, r.all.pixels);
  EXPECT_NEAR(r.per_frame[0].median, r.all.median, 0);
  // A scale multiplies every rendered range.
  splat::DepthErrorAccumulator scaled;
  const std::vector<float> zero(H, 0.0f);
  scaled.add(fake_render(W, H, gt, zero), gt, 1.25);
  EXPECT_NEAR(scaled.report().all.median, 0.25, 1e-6);
  // The JSON form carries every split.
  const Json j = depth_report_json(r, "test");
  EXPECT_EQ(j["latitude_bands"]["below_60"]["pixels"].get<std::size_t>(), static_cast<std::size_t>(W));
  EXPECT_TRUE(j["latitude_bands"]["above_60"]["median_rel_error"].is_null());
  EXPECT_TRUE(j["latitude_bands"]["above_60"]["median_signed_rel_error"].is_null());
  EXPECT_NEAR(j["latitude_bands"]["below_30_60"]["median_signed_rel_error"].get<double>(), -0.16, 1e-6);
  EXPECT_EQ(j["per_frame"][0]["frame"].get<std::string>(), "f0");
  EXPECT_EQ(j["statistic"].get<std::string>(), "expected");
  EXPECT_EQ(j["edges"]["pixels"].get<std::size_t>(), r.edges.pixels);
  // Size and type mismatches are refused.
  EXPECT_THROW(acc.add(fake_render(W, H, gt, e), cv::Mat(H, W + 1, CV_32F, cv::Scalar(1.0f)), 1.0),
               std::invalid_argument);
}

std::string generated_log(const fs::path& dir, bool depth) {
  synth::SynthOptions o;
  o.width = 128;
  o.num_frames = 9;
  o.trajectory = "roam";
  o.samples_per_axis = 1;
  o.persp_every = 0;
  o.sparse_points = 0;
  o.depth = depth;
  o.threads = 2;
  fs::remove_all(dir);
  synth::write_synth_log(dir.string(), o);
  return dir.string();
}

// Small opaque Gaussians on the generated room's surfaces.
splat::GaussianModel surface_model() {
  synth::SynthOptions o;
  o.trajectory = "roam";
  const auto scene = synth::make_scene(o);
  std::vector<Eigen::Vector3d> pts;
  std::vector<Eigen::Vector3f> rgb;
  scene->sample_surface(200000, 7, &pts, &rgb);
  splat::GaussianModel m;
  m.resize(pts.size());
  for (std::size_t i = 0; i < pts.size(); ++i) {
    for (int k = 0; k < 3; ++k) {
      m.mean[3 * i + k] = static_cast<float>(pts[i][k]);
      m.log_scale[3 * i + k] = std::log(0.015f);
    }
    m.quat[4 * i] = 1.0f;
    m.opacity[i] = 4.0f;  // sigmoid: 0.98
    m.set_rgb(i, rgb[i].x(), rgb[i].y(), rgb[i].z());
  }
  return m;
}

TEST(DepthEval, SurfaceMapScoresLowAndAScaleErrorShows) {
  const fs::path dir = fs::path(::testing::TempDir()) / ("odgs_depth_eval_" + std::to_string(::getpid()));
  const std::string log = generated_log(dir, true);
  const splat::GaussianModel model = surface_model();
  MapDepthEvalOptions o;
  o.progress = false;
  o.threads = 2;
  const splat::DepthErrorReports both = evaluate_map_depth(model, log, o);
  const splat::DepthErrorReport& exact = both.expected;
  // Median depth scores the same rays (alpha >= 0.5 is where transmittance crossed 0.5).
  EXPECT_EQ(both.median.all.pixels, exact.all.pixels);
  EXPECT_LT(both.median.all.median, 0.04);
  EXPECT_EQ(exact.frames, 2u);  // frames 0 and 8
  EXPECT_GT(exact.all.pixels, 2u * 128 * 64 * 8 / 10) << "the surface map should cover most rays";
  // Not 0: 1.5 cm Gaussians are sub-pixel on these 128-px frames beyond ~1 m, so a pixel
  // blends its surface with nearer neighbours (front to back); measured 2.9 % (walls at the
  // equator 5.6 %, the floor 1.5 %). A map off by 10 % in scale is told apart clearly.
  EXPECT_LT(exact.all.median, 0.04);
  o.scale = 1.1;
  const splat::DepthErrorReport off = evaluate_map_depth(model, log, o).expected;
  EXPECT_GT(off.all.median, 0.06);
  EXPECT_GT(off.all.median, exact.all.median + 0.03);
  // Bad input names what is wrong.
  o.every = -1;
  EXPECT_THROW(evaluate_map_depth(model, log, o), InputError);
  o.every = 8;
  o.poses_tum = (dir / "missing.tum").string();
  EXPECT_THROW(evaluate_map_depth(model, log, o), InputError);
  const std::string no_depth = generated_log(dir.string() + "_nodepth", false);
  o.poses_tum.clear();
  try {
    evaluate_map_depth(model, no_depth, o);
    ADD_FAILURE() << "a log without depth/ was accepted";
  } catch (const InputError& e) {
    EXPECT_THAT(e.what(), HasSubstr("no depth/"));
  }
  fs::remove_all(dir);
  fs::remove_all(dir.string() + "_nodepth");
}

}  // namespace
}  // namespace odgs::runtime
