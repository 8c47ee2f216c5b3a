// Median depth (RenderOptions::render_median_depth): the depth of the Gaussian whose blend
// takes a pixel's transmittance below 0.5. Checked against a hand-computed two-layer case,
// across kernels (scalar / AVX2 / AVX-512) and against the other outputs it must not change.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

#include "odgs/capture/error.h"
#include "odgs/splat/rasterizer.h"
#include "raster_test_util.h"

namespace odgs::splat {
namespace {

using testing::Params;

std::vector<BlendKernel> available_kernels() {
  std::vector<BlendKernel> ks = {BlendKernel::kScalar};
  if (__builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma")) ks.push_back(BlendKernel::kAvx2);
  if (best_blend_kernel() == BlendKernel::kAvx512) ks.push_back(BlendKernel::kAvx512);
  return ks;
}

float logit(double p) { return static_cast<float>(std::log(p / (1 - p))); }

// Two large round Gaussians straight ahead: a front layer of opacity `front_opacity` at 2 m
// and an almost opaque one at 4 m. At the image point of their common direction each has
// alpha = its opacity (the Gaussian's peak).
GaussianModel two_layers(double front_opacity) {
  Params<float> p;
  p.resize(2);
  testing::place(&p, 0, Pose(), 0.0, 0.0, 2.0);
  testing::place(&p, 1, Pose(), 0.0, 0.0, 4.0);
  for (int i = 0; i < 2; ++i) {
    for (int k = 0; k < 3; ++k) p.log_scale[3 * i + k] = std::log(i == 0 ? 0.3f : 0.6f);
    p.quat[4 * i] = 1.0f;
    p.sh[kShFloats * i] = 0.5f;
  }
  p.opacity[0] = logit(front_opacity);
  p.opacity[1] = logit(0.98);
  return p.to_model();
}

std::size_t centre_pixel(const CameraModel& cam) {
  Eigen::Vector2d px;
  EXPECT_TRUE(cam.project(Eigen::Vector3d(0, 0, 1), &px));
  return static_cast<std::size_t>(std::floor(px.y())) * cam.width() + static_cast<std::size_t>(std::floor(px.x()));
}

TEST(RasterMedianDepth, TwoLayersGiveTheLayerWhereTransmittanceCrossesHalf) {
  const Equirectangular erp(256, 128);
  const Pinhole pin = Pinhole::from_fov(1.2, 96, 64);
  for (const CameraModel* cam : {static_cast<const CameraModel*>(&erp), static_cast<const CameraModel*>(&pin)}) {
    const std::size_t c = centre_pixel(*cam);
    for (BlendKernel k : available_kernels()) {
      auto rast = make_cpu_rasterizer();
      RenderOptions opt;
      opt.kernel = k;
      opt.render_median_depth = true;
      RenderOutput out;
      // A thin front layer (0.3): transmittance 0.7 after it, below 0.5 only after the wall.
      rast->forward(two_layers(0.3), *cam, Pose(), opt, &out);
      ASSERT_EQ(out.median_depth.size(), out.alpha.size());
      const double expected = out.depth[c] / out.alpha[c];
      EXPECT_NEAR(out.median_depth[c], 4.0, 0.02) << cam->describe() << " " << to_string(k);
      // The expected depth mixes the layers: (0.3 * 2 + 0.7 * 0.98 * 4) / (1 - 0.7 * 0.02).
      EXPECT_NEAR(expected, (0.3 * 2 + 0.7 * 0.98 * 4) / (1 - 0.7 * 0.02), 0.03) << cam->describe();
      EXPECT_LT(expected, 3.5);
      // A front layer more opaque than not (0.7) is the surface.
      rast->forward(two_layers(0.7), *cam, Pose(), opt, &out);
      EXPECT_NEAR(out.median_depth[c], 2.0, 0.02) << cam->describe() << " " << to_string(k);
      // Rays the map leaves below alpha 0.5 have no median depth; rays above it have one.
      std::size_t above = 0;
      for (std::size_t i = 0; i < out.alpha.size(); ++i) {
        if (out.alpha[i] <= 0.5f) {
          ASSERT_EQ(out.median_depth[i], 0.0f) << "pixel " << i << " alpha " << out.alpha[i];
        } else {
          ASSERT_GT(out.median_depth[i], 1.5f) << "pixel " << i << " alpha " << out.alpha[i];
          ++above;
        }
      }
      EXPECT_GT(above, 20u);
    }
  }
}

// The median output changes nothing else (bit-identical colour, alpha, expected depth) and
// agrees across kernels except at pixels whose transmittance sits at 0.5 within the SIMD
// exp's rounding.
TEST(RasterMedianDepth, AddsNothingElseAndKernelsAgree) {
  const Equirectangular erp(200, 100);
  const Pinhole pin = Pinhole::from_fov(1.4, 100, 70);
  const GaussianModel model = testing::room_params<float>(6000, 7, 1, 0.0).to_model();
  for (const CameraModel* cam : {static_cast<const CameraModel*>(&erp), static_cast<const CameraModel*>(&pin)}) {
    std::vector<float> ref;
    for (BlendKernel k : available_kernels()) {
      auto rast = make_cpu_rasterizer();
      RenderOptions opt;
      opt.kernel = k;
      opt.threads = 2;
      RenderOutput plain, with;
      rast->forward(model, *cam, Pose(), opt, &plain);
      EXPECT_TRUE(plain.median_depth.empty());
      opt.render_median_depth = true;
      rast->forward(model, *cam, Pose(), opt, &with);
      EXPECT_EQ(plain.rgb, with.rgb);
      EXPECT_EQ(plain.alpha, with.alpha);
      EXPECT_EQ(plain.depth, with.depth);
      EXPECT_EQ(plain.n_contrib, with.n_contrib);
      // Median depth is the depth of one Gaussian: inside the room's range of distances.
      std::size_t with_median = 0;
      for (float d : with.median_depth)
        if (d > 0) {
          ++with_median;
          ASSERT_GT(d, 0.9f);
          ASSERT_LT(d, 4.5f);
        }
      EXPECT_GT(with_median, with.median_depth.size() / 2) << cam->describe();
      if (k == BlendKernel::kScalar) {
        ref = with.median_depth;
        continue;
      }
      std::size_t differ = 0;
      for (std::size_t i = 0; i < ref.size(); ++i) differ += ref[i] != with.median_depth[i];
      std::printf("  %-34s %-6s vs scalar: %zu of %zu median depths differ\n", cam->describe().c_str(), to_string(k),
                  differ, ref.size());
      EXPECT_LE(differ, ref.size() / 1000 + 2);
    }
  }
}

TEST(RasterMedianDepth, ViewDepthSelectsTheStatisticAndChecksTheBuffers) {
  const Equirectangular erp(128, 64);
  auto rast = make_cpu_rasterizer();
  RenderOptions opt;
  RenderOutput out;
  rast->forward(two_layers(0.3), erp, Pose(), opt, &out);
  EXPECT_THROW(view_depth(out, DepthStatistic::kMedian, 0.5f), std::invalid_argument);
  request_depth(DepthStatistic::kMedian, &opt);
  rast->forward(two_layers(0.3), erp, Pose(), opt, &out);
  const std::size_t c = centre_pixel(erp);
  EXPECT_NEAR(view_depth(out, DepthStatistic::kMedian, 0.5f)[c], 4.0f, 0.02f);
  EXPECT_NEAR(view_depth(out, DepthStatistic::kExpected, 0.5f)[c], out.depth[c] / out.alpha[c], 1e-6f);
  EXPECT_EQ(view_depth(out, DepthStatistic::kMedian, 1.0f)[c], 0.0f);  // alpha below min_alpha
  EXPECT_EQ(parse_depth_statistic("median", "--depth-statistic"), DepthStatistic::kMedian);
  EXPECT_EQ(parse_depth_statistic("expected", "--depth-statistic"), DepthStatistic::kExpected);
  try {
    parse_depth_statistic("mean", "--depth-statistic");
    ADD_FAILURE() << "no error";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("--depth-statistic"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace odgs::splat
