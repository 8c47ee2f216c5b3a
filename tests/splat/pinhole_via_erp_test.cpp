// Pinhole views of an ERP-trained model through its own ERP projection
// (TrainerOptions::pinhole_via_erp, splat/erp_view.h): the ERP render at the view's pose
// resampled into the view, the same scene as the direct pinhole projection, the option's
// bounds, the ERP's size and what the resampling does to each buffer.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "odgs/capture/camera_model.h"
#include "odgs/capture/error.h"
#include "odgs/capture/resample.h"
#include "odgs/splat/dataset.h"
#include "odgs/splat/erp_view.h"
#include "odgs/splat/metrics.h"
#include "odgs/splat/trainer.h"
#include "shell_scene.h"

using namespace odgs::splat;
using odgs::splat::testing::shell_trainer;
using odgs::splat::testing::shell_view;

namespace {

// A colour that varies smoothly over the sphere, so that a wrong rotation shows.
Eigen::Vector3f direction_colour(const Eigen::Vector3f& d) {
  return Eigen::Vector3f(0.5f + 0.4f * d.x(), 0.5f + 0.4f * d.y(), 0.5f + 0.4f * d.z());
}

std::unique_ptr<Trainer> shell_with_view(float via_erp) {
  TrainerOptions to;
  to.pinhole_via_erp = via_erp;
  auto tr = shell_trainer(to, 1500, 0.95f, direction_colour);
  tr->add_view(shell_view(*tr, "shell.png"));
  return tr;
}

}  // namespace

TEST(PinholeViaErp, RendersTheSameSceneAsThePinholeProjection) {
  auto direct = shell_with_view(0.0f), via = shell_with_view(2.0f);
  const odgs::Pinhole view(32.0, 32.0, 32.0, 32.0, 64, 64);  // 90 degrees
  const odgs::Pose turned(Eigen::Quaterniond(Eigen::AngleAxisd(0.6, Eigen::Vector3d(0.3, 1.0, 0.2).normalized())),
                          Eigen::Vector3d::Zero());
  for (const odgs::Pose& T : {odgs::Pose(), turned}) {
    const std::vector<float> a = direct->render_rgb(view, T), b = via->render_rgb(view, T);
    ASSERT_EQ(a.size(), b.size());
    EXPECT_GT(psnr(a.data(), b.data(), 64, 64), 30.0) << "the two projections of the same shell";
  }
  // What it is: the ERP render at 2 x 32 px per radian (height ceil(2 pi 32 / 2) = 202) at the
  // view's pose, resampled (colour bicubic, clamped to [0, 1]).
  const odgs::Equirectangular erp(404, 202);
  RenderOptions ro = via->options().render;
  ro.dilation = matched_dilation(*via->views().front().camera, erp, ro.dilation);
  RenderOutput out;
  auto rasterizer = make_cpu_rasterizer();
  rasterizer->forward(via->model(), erp, turned, ro, &out);
  const cv::Mat erp_rgb = rgb_to_mat32(out.rgb.data(), 404, 202);
  const std::vector<float> got = via->render_rgb(view, turned);
  for (int y = 0; y < 64; ++y)
    for (int x = 0; x < 64; ++x) {
      Eigen::Vector2d p;
      ASSERT_TRUE(erp.project(view.unproject({x + 0.5, y + 0.5}), &p));
      float c[3];
      odgs::sample_erp_bicubic(erp_rgb, p.x(), p.y(), c);
      for (int ch = 0; ch < 3; ++ch)
        ASSERT_EQ(got[(y * 64 + x) * 3 + ch], std::clamp(c[ch], 0.0f, 1.0f)) << "pixel " << x << ", " << y;
    }
  // ERP views are rendered directly whatever the option.
  const odgs::Equirectangular frame(64, 32);
  EXPECT_EQ(direct->render_rgb(frame, turned), via->render_rgb(frame, turned));
}

TEST(PinholeViaErp, OptionIsChecked) {
  TrainerOptions to;
  to.pinhole_via_erp = 9.0f;
  EXPECT_THROW(to.check(), odgs::InputError);
  to.pinhole_via_erp = -1.0f;
  EXPECT_THROW(to.check(), odgs::InputError);
  to.pinhole_via_erp = 2.0f;
  EXPECT_NO_THROW(to.check());
}

TEST(ViaErpCamera, HasScaleTimesTheLongerFocalLengthInPixelsPerRadian) {
  const odgs::Pinhole view(32.0, 40.0, 32.0, 24.0, 64, 48);
  const odgs::Equirectangular erp = via_erp_camera(view, 2.0);
  EXPECT_EQ(erp.height(), 252);  // ceil(pi * 2 * 40)
  EXPECT_EQ(erp.width(), 504);
  EXPECT_EQ(via_erp_camera(view, 0.5).height(), 63);  // ceil(pi * 20)
  for (double bad : {0.0, -1.0, 8.5, std::nan("")}) EXPECT_THROW(via_erp_camera(view, bad), odgs::InputError) << bad;
  // 8 x 3000 px per radian: a 150k-pixel-wide ERP, refused by name rather than allocated.
  const odgs::Pinhole tele(3000.0, 3000.0, 320.0, 240.0, 640, 480);
  try {
    via_erp_camera(tele, 8.0);
    ADD_FAILURE() << "accepted a 150k-pixel ERP";
  } catch (const odgs::InputError& e) {
    EXPECT_NE(std::string(e.what()).find("lower the scale"), std::string::npos) << e.what();
  }
}

// The resampling on a synthetic ERP render: colour bilinear (a smooth function of the
// direction comes back), the blend-weighted depth sum bilinear (blends across a step) and the
// median depth nearest (never a value between the two surfaces).
TEST(ErpRenderToPinhole, ColourAndDepthSumsBilinearMedianDepthNearest) {
  const odgs::Equirectangular erp_cam(400, 200);
  RenderOutput erp;
  erp.width = 400, erp.height = 200;
  const std::size_t n = 400 * 200;
  erp.rgb.resize(3 * n), erp.alpha.assign(n, 1.0f), erp.depth.resize(n), erp.median_depth.resize(n);
  erp.radius_px.assign(7, 1.0f);
  erp.stats.visible = 7;
  for (int v = 0; v < 200; ++v)
    for (int u = 0; u < 400; ++u) {
      const std::size_t k = static_cast<std::size_t>(v) * 400 + u;
      const Eigen::Vector3f d = erp_cam.unproject({u + 0.5, v + 0.5}).cast<float>();
      const Eigen::Vector3f c = direction_colour(d);
      for (int ch = 0; ch < 3; ++ch) erp.rgb[3 * k + ch] = c[ch];
      erp.depth[k] = erp.median_depth[k] = d.x() < 0.1f ? 2.0f : 5.0f;  // two surfaces, left and right
    }
  const odgs::Pinhole view(40.0, 40.0, 32.0, 24.0, 64, 48);
  const RenderOutput out = erp_render_to_pinhole(erp, view);
  ASSERT_EQ(out.width, 64);
  ASSERT_EQ(out.height, 48);
  ASSERT_EQ(out.rgb.size(), 64u * 48 * 3);
  EXPECT_TRUE(out.depth_sq.empty());  // not rendered, not made up
  EXPECT_TRUE(out.radius_px.empty());
  EXPECT_EQ(out.stats.visible, 7u);
  int blended = 0, near_left = 0, near_right = 0;
  for (int y = 0; y < 48; ++y)
    for (int x = 0; x < 64; ++x) {
      const std::size_t k = static_cast<std::size_t>(y) * 64 + x;
      const Eigen::Vector3f c = direction_colour(view.unproject({x + 0.5, y + 0.5}).cast<float>());
      for (int ch = 0; ch < 3; ++ch) ASSERT_NEAR(out.rgb[3 * k + ch], c[ch], 2e-3) << x << "," << y;
      ASSERT_FLOAT_EQ(out.alpha[k], 1.0f);
      const float m = out.median_depth[k];
      ASSERT_TRUE(m == 2.0f || m == 5.0f) << "median depth " << m << " at " << x << "," << y;
      near_left += m == 2.0f, near_right += m == 5.0f;
      blended += out.depth[k] > 2.0f && out.depth[k] < 5.0f;
    }
  EXPECT_GT(near_left, 1000);
  EXPECT_GT(near_right, 1000);
  EXPECT_GT(blended, 0);  // the depth sum is interpolated at the step
}
