// `odgs eval persp` as library code (erp_resampling_ceiling): a log whose perspective views
// are exactly their ERP frames resampled scores near-exactly (the view / frame rotation is
// composed the right way round), the ray-traced views of a generated log score lower the
// more pixels per degree they have, and a view naming a frame the log lacks is refused.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <unistd.h>

#include <cmath>
#include <random>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "odgs/capture/error.h"
#include "odgs/capture/log_io.h"
#include "odgs/capture/resample.h"
#include "odgs/capture/trajectory_io.h"
#include "odgs/splat/dataset.h"
#include "odgs/splat/init.h"
#include "odgs/synth/synth.h"
#include "persp_ceiling.h"
#include "view_render.h"

namespace odgs::runtime {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;

std::string make_log(const std::string& name, int width, int persp_size) {
  const fs::path dir = fs::path(::testing::TempDir()) / ("odgs_persp_ceiling_" + name + std::to_string(::getpid()));
  fs::remove_all(dir);
  synth::SynthOptions o;
  o.width = width;
  o.num_frames = 11;
  o.threads = 2;
  o.samples_per_axis = 2;
  o.depth = false;
  o.sparse_points = 0;
  o.persp_every = 10;  // frames 0 and 10, four views each
  o.persp_size = persp_size;
  synth::write_synth_log(dir.string(), o);
  return dir.string();
}

TEST(PerspCeiling, ViewsResampledFromTheirFramesScoreNearExactly) {
  const std::string log_dir = make_log("exact", 128, 48);
  // Overwrite every view with its frame resampled at the view's relative rotation (8-bit).
  LogReadOptions ro;
  ro.require_poses = true;
  const Log360 log = read_log(log_dir, ro);
  ASSERT_EQ(log.views.size(), 8u);
  for (const PerspectiveView& pv : log.views) {
    const LogFrame& f = log.frames[static_cast<std::size_t>(pv.frame_id)];
    const cv::Mat erp = cv::imread(f.image_path, cv::IMREAD_COLOR);
    const Eigen::Matrix3d R = f.T_wc->rotation().transpose() * pv.T_wc.rotation();
    ASSERT_TRUE(cv::imwrite(pv.image_path, erp_to_camera(erp, pv.camera, R)));
  }
  const PerspCeiling c = erp_resampling_ceiling(log_dir, 8);
  ASSERT_EQ(c.views.size(), 8u);
  // What is left is the 8-bit rounding of the written views (<= 0.5 / 255: >= 54 dB).
  for (const PerspCeilingView& v : c.views) {
    EXPECT_GT(v.psnr, 50.0) << v.name;
    EXPECT_NEAR(v.centre_offset_m, 0.0, 1e-9) << v.name;
  }
  EXPECT_EQ(c.held_out, 4u);  // frame 0 is held out (every 8th), frame 10 is not
  EXPECT_EQ(c.trained, 4u);
  EXPECT_NEAR(c.views.front().pixels_per_degree_ratio, (48 / 2.0) * (M_PI / 180.0) / (128 / 360.0), 1e-9);
  fs::remove_all(log_dir);
}

TEST(PerspCeiling, MorePixelsPerDegreeThanTheFramesCostTheResampling) {
  // Ray-traced views at 0.49 and 1.96 x the ERP frame's pixels per degree at their centre
  // (size / 2 px per radian against 256 / 360 px per degree); measured 22.9 / 19.8 dB.
  const std::string coarse_dir = make_log("coarse", 256, 40), fine_dir = make_log("fine", 256, 160);
  const PerspCeiling coarse = erp_resampling_ceiling(coarse_dir, 8), fine = erp_resampling_ceiling(fine_dir, 8);
  EXPECT_GT(coarse.mean_psnr, fine.mean_psnr + 1.0) << "coarse " << coarse.mean_psnr << " fine " << fine.mean_psnr;
  EXPECT_GT(coarse.mean_ssim, fine.mean_ssim);
  EXPECT_LT(fine.mean_psnr, 30.0);  // the frames cannot hold the fine views' detail
  EXPECT_NEAR(fine.views.front().pixels_per_degree_ratio, 80.0 * (M_PI / 180.0) / (256 / 360.0), 1e-9);
  fs::remove_all(coarse_dir);
  fs::remove_all(fine_dir);
}

// 3000 opaque random-coloured Gaussians in a box of +-4 m around the log's cameras.
splat::GaussianModel random_map(unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> pos(-4.0f, 4.0f), unit(0.0f, 1.0f);
  splat::PointCloud cloud;
  for (int i = 0; i < 3000; ++i) {
    cloud.xyz.emplace_back(pos(rng), pos(rng), pos(rng));
    cloud.rgb.emplace_back(unit(rng), unit(rng), unit(rng));
  }
  splat::InitOptions io;
  io.initial_opacity = 0.9f;
  io.max_sh_degree = 0;
  return splat::init_from_points(cloud, io);
}

// `odgs eval persp --map`: views written as a map's ERP renders (at 2x the frames' width, at
// their frames' poses) resampled into them score near-exactly against that map and poorly
// against another; the width defaults to the frames' and must be even.
TEST(PerspCeiling, ViewsResampledFromAMapsErpRendersScoreThatMap) {
  const std::string log_dir = make_log("map", 128, 48);
  LogReadOptions ro;
  ro.require_poses = true;
  const Log360 log = read_log(log_dir, ro);
  const splat::GaussianModel map = random_map(1), other = random_map(2);
  auto rasterizer = splat::make_cpu_rasterizer();
  const Equirectangular frames(log.width, log.height), render(256, 128);
  splat::RenderOptions opt;
  opt.dilation = splat::matched_dilation(frames, render);
  for (const PerspectiveView& pv : log.views) {
    const LogFrame& f = log.frames[static_cast<std::size_t>(pv.frame_id)];
    splat::RenderOutput out;
    rasterizer->forward(map, render, *f.T_wc, opt, &out);
    cv::Mat erp = splat::rgb_to_mat32(out.rgb.data(), 256, 128), bgr8;
    const Eigen::Matrix3d R = f.T_wc->rotation().transpose() * pv.T_wc.rotation();
    erp_to_camera(erp, pv.camera, R).convertTo(bgr8, CV_8UC3, 255.0);
    cv::cvtColor(bgr8, bgr8, cv::COLOR_RGB2BGR);
    ASSERT_TRUE(cv::imwrite(pv.image_path, bgr8));
  }
  int width = 0;
  const PerspCeiling own = map_erp_resampling(log_dir, 8, map, *rasterizer, 256, 1, &width);
  EXPECT_EQ(width, 256);
  ASSERT_EQ(own.views.size(), 8u);
  for (const PerspCeilingView& v : own.views) EXPECT_GT(v.psnr, 45.0) << v.name;
  const PerspCeiling wrong = map_erp_resampling(log_dir, 8, other, *rasterizer, 256);
  EXPECT_LT(wrong.mean_psnr, own.mean_psnr - 15.0);
  map_erp_resampling(log_dir, 8, map, *rasterizer, 0, 1, &width);
  EXPECT_EQ(width, 128) << "0: the frames' width";
  EXPECT_THROW(map_erp_resampling(log_dir, 8, map, *rasterizer, 255), InputError);
  fs::remove_all(log_dir);
}

// A map in a frame of its own (a node's: rotated, moved) scored at its trajectory gives what
// the same map in the world gives at gt.txt: the views follow their frames onto the map.
TEST(PerspCeiling, AMapInItsOwnFrameIsScoredAtItsTrajectory) {
  const std::string log_dir = make_log("traj", 128, 32);
  LogReadOptions ro;
  ro.require_poses = true;
  const Log360 log = read_log(log_dir, ro);
  const splat::GaussianModel world = random_map(5);
  // x_map = R x_world + t, and the Gaussians' orientations turned by R.
  const Eigen::Quaterniond qR(Eigen::AngleAxisd(0.7, Eigen::Vector3d(0.2, 1.0, -0.3).normalized()));
  const Eigen::Vector3d t(1.5, -0.4, 2.0);
  const Pose S(qR, t);
  splat::GaussianModel mapped = world;
  for (std::size_t i = 0; i < world.size(); ++i) {
    const Eigen::Vector3d x(world.mean[3 * i], world.mean[3 * i + 1], world.mean[3 * i + 2]);
    const Eigen::Vector3d y = S * x;
    for (int k = 0; k < 3; ++k) mapped.mean[3 * i + k] = static_cast<float>(y[k]);
    const Eigen::Quaterniond q(world.quat[4 * i], world.quat[4 * i + 1], world.quat[4 * i + 2], world.quat[4 * i + 3]);
    const Eigen::Quaterniond r = qR * q;
    mapped.quat[4 * i] = static_cast<float>(r.w()), mapped.quat[4 * i + 1] = static_cast<float>(r.x());
    mapped.quat[4 * i + 2] = static_cast<float>(r.y()), mapped.quat[4 * i + 3] = static_cast<float>(r.z());
  }
  auto rasterizer = splat::make_cpu_rasterizer();
  ViewRenderOptions vo;
  vo.threads = 1;
  vo.via_erp = 3.0f;  // the views' images: the world map through a 3x ERP (finite scores for 0 and 2)
  for (const PerspectiveView& pv : log.views)
    ASSERT_TRUE(cv::imwrite(pv.image_path, render_view(*rasterizer, world, pv.camera, pv.T_wc, vo).bgr));
  std::vector<StampedPose> traj;
  for (const LogFrame& f : log.frames) traj.push_back({f.timestamp, S * *f.T_wc});
  const std::string tum = (fs::path(log_dir) / "map_frame.tum").string();
  write_tum(tum, traj);
  MapPoses on_map;
  on_map.tum = tum;
  for (float via : {0.0f, 2.0f}) {
    vo.via_erp = via;
    const PerspCeiling at_gt = map_view_renders(log_dir, 8, world, *rasterizer, vo);
    const PerspCeiling at_traj = map_view_renders(log_dir, 8, mapped, *rasterizer, vo, on_map);
    const PerspCeiling wrong = map_view_renders(log_dir, 8, mapped, *rasterizer, vo);  // gt poses, map frame
    ASSERT_EQ(at_traj.views.size(), at_gt.views.size());
    for (std::size_t k = 0; k < at_gt.views.size(); ++k)
      EXPECT_NEAR(at_traj.views[k].psnr, at_gt.views[k].psnr, 0.3) << at_gt.views[k].name << " via " << via;
    // Through the ERP the map reproduces the views; directly it does not: a random cloud around
    // the cameras is all near-camera Gaussians, which the two projections draw differently.
    if (via > 0) {
      EXPECT_GT(at_gt.mean_psnr, 30.0);
      EXPECT_LT(wrong.mean_psnr, at_gt.mean_psnr - 10.0);
    }
    std::printf("[ persp    ] via %.0f: %.2f dB at gt.txt, %.2f dB in the map's frame at its trajectory, %.2f at gt.txt\n",
                via, at_gt.mean_psnr, at_traj.mean_psnr, wrong.mean_psnr);
  }
  // The ERP resampling takes the same poses.
  const PerspCeiling erp_gt = map_erp_resampling(log_dir, 8, world, *rasterizer, 256, 1);
  const PerspCeiling erp_traj = map_erp_resampling(log_dir, 8, mapped, *rasterizer, 256, 1, nullptr, on_map);
  EXPECT_GT(erp_gt.mean_psnr, 25.0);
  EXPECT_NEAR(erp_traj.mean_psnr, erp_gt.mean_psnr, 0.3);
  // A trajectory without a view's frame is refused, naming the file and the frame.
  write_tum(tum, {traj.front()});
  try {
    map_view_renders(log_dir, 8, mapped, *rasterizer, vo, on_map);
    ADD_FAILURE() << "a trajectory without the views' frames was accepted";
  } catch (const InputError& e) {
    EXPECT_THAT(e.what(), HasSubstr("map_frame.tum"));
    EXPECT_THAT(e.what(), HasSubstr("no pose within"));
  }
  on_map.scale = 0.0;
  EXPECT_THROW(on_map.check(), InputError);
  fs::remove_all(log_dir);
}

TEST(PerspCeiling, AViewOfAFrameTheLogLacksIsRefused) {
  const std::string log_dir = make_log("bad", 128, 16);
  const fs::path views = fs::path(log_dir) / "persp" / "views.txt";
  std::ifstream in(views);
  std::stringstream text;
  text << in.rdbuf();
  in.close();
  std::string s = text.str();
  // The first data row's frame id (second field) becomes 999.
  std::size_t row = 0;
  while (row < s.size() && s[row] == '#') row = s.find('\n', row) + 1;
  const std::size_t a = s.find(' ', row) + 1, b = s.find(' ', a);
  s.replace(a, b - a, "999");
  std::ofstream(views) << s;
  try {
    erp_resampling_ceiling(log_dir, 8);
    ADD_FAILURE() << "no error";
  } catch (const InputError& e) {
    EXPECT_THAT(e.what(), HasSubstr("views.txt"));
    EXPECT_THAT(e.what(), HasSubstr("999"));
  }
  fs::remove_all(log_dir);
}

}  // namespace
}  // namespace odgs::runtime
