#include <gtest/gtest.h>

#include <opencv2/imgproc.hpp>
#include <random>

#include "odgs/capture/conventions.h"
#include "odgs/slam/features.h"

namespace odgs::slam {
namespace {

// Random blocky texture: plenty of corners everywhere, including the seam columns.
cv::Mat textured(int W, int H, unsigned seed) {
  std::mt19937 rng(seed);
  cv::Mat small(H / 4, W / 4, CV_8UC3);
  for (int y = 0; y < small.rows; ++y)
    for (int x = 0; x < small.cols; ++x) small.at<cv::Vec3b>(y, x) = cv::Vec3b(rng() % 256, rng() % 256, rng() % 256);
  cv::Mat img;
  cv::resize(small, img, cv::Size(W, H), 0, 0, cv::INTER_NEAREST);
  return img;
}

TEST(Features, ErpDetectorFindsKeypointsAtTheSeam) {
  const int W = 512, H = 256;
  const Equirectangular cam(W, H);
  FeatureOptions o;
  const FrameFeatures f = extract_features(textured(W, H, 1), cam, o);
  ASSERT_GT(f.size(), 500u);
  int near_seam = 0;
  for (const auto& p : f.pixels) near_seam += p.x < 12 || p.x > W - 12;
  EXPECT_GT(near_seam, 5);  // plain ORB drops a 19+ px border here
  for (std::size_t i = 0; i < f.size(); ++i) {
    EXPECT_NEAR(f.bearings[i].norm(), 1.0, 1e-9);
    const Eigen::Vector3d b = cam.unproject(Eigen::Vector2d(f.pixels[i].x, f.pixels[i].y));
    EXPECT_LT((b - f.bearings[i]).norm(), 1e-9);
  }
  EXPECT_EQ(f.descriptors.rows, static_cast<int>(f.size()));
}

TEST(Features, PolesAndBodyRowsAreMasked) {
  const int W = 512, H = 256;
  const Equirectangular cam(W, H);
  FeatureOptions o;
  o.max_abs_lat_deg = 60;
  o.mask_bottom_fraction = 0.3;  // robot body below the camera
  const FrameFeatures f = extract_features(textured(W, H, 2), cam, o);
  ASSERT_GT(f.size(), 200u);
  for (const auto& p : f.pixels) {
    const double lat = (0.5 - p.y / H) * 180.0;
    EXPECT_LE(std::abs(lat), 60.0 + 1e-6);
    EXPECT_LT(p.y, 0.7 * H);
  }
}

TEST(Features, CubeDetectorMapsBackToBearings) {
  const int W = 512, H = 256;
  const Equirectangular cam(W, H);
  FeatureOptions o;
  o.detector = FeatureDetector::kCube;
  const FrameFeatures f = extract_features(textured(W, H, 3), cam, o);
  ASSERT_GT(f.size(), 300u);
  for (std::size_t i = 0; i < f.size(); ++i) {
    Eigen::Vector2d px;
    ASSERT_TRUE(cam.project(f.bearings[i], &px));
    EXPECT_LT(std::abs(wrap_erp_dx(px.x() - f.pixels[i].x, W)), 0.01);
    EXPECT_NEAR(px.y(), f.pixels[i].y, 0.01);
  }
}

TEST(Features, MatchingIsSeamFreeUnderYaw) {
  // A pure yaw of a quarter turn moves the seam through the image content: descriptors
  // still match globally and the matches agree with the rotation.
  const int W = 512, H = 256;
  const Equirectangular cam(W, H);
  const cv::Mat a = textured(W, H, 4);
  cv::Mat b;
  cv::hconcat(a.colRange(W / 4, W), a.colRange(0, W / 4), b);  // content shifted left by W/4
  FeatureOptions o;
  const FrameFeatures fa = extract_features(a, cam, o), fb = extract_features(b, cam, o);
  const auto m = match_descriptors(fa.descriptors, fb.descriptors, 50, 0.8, true);
  ASSERT_GT(m.size(), 200u);
  int consistent = 0, across_seam = 0;
  for (const auto& x : m) {
    const double du = wrap_erp_dx(static_cast<double>(fb.pixels[x.b].x) - (fa.pixels[x.a].x - W / 4.0), W);
    consistent += std::abs(du) < 1.5 && std::abs(fb.pixels[x.b].y - fa.pixels[x.a].y) < 1.5;
    across_seam += fa.pixels[x.a].x < W / 4.0;  // moved across the seam
  }
  EXPECT_GT(consistent, 0.95 * m.size());
  EXPECT_GT(across_seam, 20);
}

TEST(Features, GridQueryWrapsInU) {
  FrameFeatures f;
  f.width = 256;
  f.height = 128;
  f.pixels = {{1.0f, 64.0f}, {254.5f, 64.0f}, {128.0f, 64.0f}};
  KeypointGrid grid(f, 8);
  std::vector<int> out;
  grid.query(255.5, 64.0, 3.0, &out);
  std::sort(out.begin(), out.end());
  EXPECT_EQ(out, (std::vector<int>{0, 1}));
  grid.query(0.5, 63.0, 1.5, &out);  // 254.5 is 2.2 px away (wrapped)
  EXPECT_EQ(out, (std::vector<int>{0}));
}

TEST(Features, BadOptionsThrow) {
  FeatureOptions o;
  o.max_abs_lat_deg = 5;
  EXPECT_THROW(o.check(), std::exception);
  EXPECT_THROW(parse_feature_detector("sift"), std::exception);
}

}  // namespace
}  // namespace odgs::slam
