// Pinhole views of an ERP-trained model through its own ERP projection
// (TrainerOptions::pinhole_via_erp): the ERP render at the view's pose resampled into the
// view, the same scene as the direct pinhole projection, and the option's bounds.
#include <gtest/gtest.h>

#include <cmath>

#include "odgs/capture/camera_model.h"
#include "odgs/capture/error.h"
#include "odgs/capture/resample.h"
#include "odgs/splat/dataset.h"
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
  // view's pose, resampled bilinearly.
  const odgs::Equirectangular erp(404, 202);
  RenderOptions ro = via->options().render;
  ro.dilation = matched_dilation(*via->views().front().camera, erp, ro.dilation);
  RenderOutput out;
  auto rasterizer = make_cpu_rasterizer();
  rasterizer->forward(via->model(), erp, turned, ro, &out);
  const cv::Mat expected =
      odgs::erp_to_camera(rgb_to_mat32(out.rgb.data(), 404, 202), view, Eigen::Matrix3d::Identity());
  const std::vector<float> got = via->render_rgb(view, turned);
  for (int y = 0; y < 64; ++y)
    for (int x = 0; x < 64 * 3; ++x) ASSERT_EQ(got[y * 64 * 3 + x], expected.ptr<float>(y)[x]) << "pixel " << x / 3 << ", " << y;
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
