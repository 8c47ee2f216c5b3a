// Fisheye models beyond 90 degrees and the dual-fisheye -> ERP stitcher.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <opencv2/imgproc.hpp>

#include "capture_test_util.h"
#include "odgs/capture/conventions.h"
#include "odgs/capture/dual_fisheye.h"
#include "odgs/capture/error.h"

namespace odgs {
namespace {

constexpr double kDeg = kPi<double> / 180.0;

std::string preset_path() {
  const std::string here = __FILE__;  // tests/capture/stitcher_test.cpp
  return here.substr(0, here.rfind("/tests/")) + "/config/cameras/theta_s_dual_fisheye.yaml";
}

// A smooth scene on the sphere (continuous across the ERP border and the poles).
cv::Mat sphere_scene(int W) {
  const int H = W / 2;
  cv::Mat img(H, W, CV_8UC3);
  for (int v = 0; v < H; ++v)
    for (int u = 0; u < W; ++u) {
      double lon, lat, x, y, z;
      erp_pixel_to_lonlat(u + 0.5, v + 0.5, W, H, &lon, &lat);
      lonlat_to_bearing(lon, lat, &x, &y, &z);
      img.at<cv::Vec3b>(v, u) = cv::Vec3b(static_cast<uchar>(128 + 100 * std::sin(12.0 * x + 5.0 * y)),
                                          static_cast<uchar>(128 + 100 * std::sin(10.0 * y - 8.0 * z + 0.5)),
                                          static_cast<uchar>(128 + 100 * std::cos(9.0 * z + 11.0 * x)));
    }
  return img;
}

double psnr_masked(const cv::Mat& a, const cv::Mat& b, const cv::Mat& mask) {
  cv::Mat d;
  cv::absdiff(a, b, d);
  d.convertTo(d, CV_64FC3);
  d = d.mul(d);
  const cv::Scalar s = cv::mean(d, mask);
  const double mse = (s[0] + s[1] + s[2]) / 3.0;
  return 10.0 * std::log10(255.0 * 255.0 / std::max(mse, 1e-12));
}

// Pixels whose ray is more than `margin_deg` away from the seam (90 deg off both axes).
cv::Mat away_from_seam(const DualFisheyeRig& rig, int W, double margin_deg, bool inside = false) {
  const int H = W / 2;
  cv::Mat mask(H, W, CV_8U);
  for (int v = 0; v < H; ++v)
    for (int u = 0; u < W; ++u) {
      double lon, lat, x, y, z;
      erp_pixel_to_lonlat(u + 0.5, v + 0.5, W, H, &lon, &lat);
      lonlat_to_bearing(lon, lat, &x, &y, &z);
      const Eigen::Vector3d d0 = rig.lenses[0].R_rig_lens.transpose() * Eigen::Vector3d(x, y, z);
      const double off = std::fabs(std::acos(std::clamp(d0.z(), -1.0, 1.0)) / kDeg - 90.0);
      mask.at<uchar>(v, u) = (inside ? off <= margin_deg : off > margin_deg) ? 255 : 0;
    }
  return mask;
}

TEST(Fisheye, KannalaBrandtRoundTripsBeyond90Degrees) {
  const KannalaBrandt kb(170, 171, 320, 360, Eigen::Vector4d(0.02, -0.003, 0.0005, 0), 100 * kDeg);
  double last_r = 0;
  for (double deg : {0.0, 30.0, 89.0, 90.0, 95.0, 99.5}) {
    const double t = deg * kDeg;
    const Eigen::Vector3d d(std::sin(t) * std::cos(0.7), std::sin(t) * std::sin(0.7), std::cos(t));
    Eigen::Vector2d px;
    ASSERT_TRUE(kb.project(d, &px)) << deg;
    const double r = std::hypot((px.x() - 320) / 170, (px.y() - 360) / 171);
    if (deg > 0) {
      EXPECT_GT(r, last_r) << "image radius must keep growing past 90 deg";
    }
    last_r = r;
    Eigen::Vector3d back;
    ASSERT_TRUE(kb.unproject(px, &back)) << deg;
    EXPECT_LT((back - d).norm(), 1e-9) << deg;
  }
  Eigen::Vector2d px;
  EXPECT_FALSE(kb.project(Eigen::Vector3d(std::sin(101 * kDeg), 0, std::cos(101 * kDeg)), &px));
  EXPECT_FALSE(kb.project(Eigen::Vector3d(0, 0, -1), &px));
}

TEST(Fisheye, DoubleSphereRoundTripsBeyond90Degrees) {
  const DoubleSphere ds(150, 150, 256, 256, -0.15, 0.58, 100 * kDeg);
  for (double deg : {0.0, 45.0, 90.0, 97.0, 99.9}) {
    const double t = deg * kDeg;
    const Eigen::Vector3d d(std::sin(t) * std::cos(-2.0), std::sin(t) * std::sin(-2.0), std::cos(t));
    Eigen::Vector2d px;
    ASSERT_TRUE(ds.project(d, &px)) << deg;
    Eigen::Vector3d back;
    ASSERT_TRUE(ds.unproject(px, &back)) << deg;
    EXPECT_LT((back - d).norm(), 1e-9) << deg;
  }
}

// Reference values: pixels of both lens models written out from their published formulas
// (Kannala & Brandt 2006: r = f theta (1 + k1 theta^2 + k2 theta^4 + k3 theta^6 + k4 theta^8);
// Usenko et al. 2018, double sphere: u = f x / (alpha d2 + (1 - alpha)(xi d1 + z)) + c),
// evaluated independently (Python, double precision) for directions at (theta, phi):
// the round-trip and stitcher tests below use the same model both ways, so only these
// catch a formula that is wrong consistently.
Eigen::Vector3d direction(double theta_deg, double phi_deg, double length = 1.0) {
  const double t = theta_deg * kDeg, p = phi_deg * kDeg;
  return length * Eigen::Vector3d(std::sin(t) * std::cos(p), std::sin(t) * std::sin(p), std::cos(t));
}

TEST(Fisheye, KannalaBrandtMatchesPublishedFormulaValues) {
  const KannalaBrandt kb(310, 305, 640, 360, Eigen::Vector4d(0.08, -0.012, 0.0025, -0.0003), 110 * kDeg);
  const struct { double theta, phi, u, v; } ref[] = {
      {30, 20, 795.7421070946959, 415.7712090881689},
      {90, 135, 243.7628730290986, 749.8462055681449},
      {100, -60, 958.4572539392926, -182.68762541233616},
  };
  for (const auto& r : ref) {
    Eigen::Vector2d px;
    ASSERT_TRUE(kb.project(direction(r.theta, r.phi), &px)) << r.theta;
    EXPECT_NEAR(px.x(), r.u, 1e-9) << r.theta;
    EXPECT_NEAR(px.y(), r.v, 1e-9) << r.theta;
  }
}

TEST(Fisheye, DoubleSphereMatchesPublishedFormulaValues) {
  const DoubleSphere ds(250, 252, 256, 255, -0.15, 0.58, 110 * kDeg);
  const struct { double theta, phi, u, v; } ref[] = {
      {30, 20, 401.50690018107025, 308.3838619906231},
      {90, 135, -81.68960805215448, 595.3911249165718},
      {100, -60, 520.5562576521695, -206.8906787515507},
  };
  for (const auto& r : ref) {
    Eigen::Vector2d px;
    ASSERT_TRUE(ds.project(direction(r.theta, r.phi, 2.0), &px)) << r.theta;  // not unit: scale-free
    EXPECT_NEAR(px.x(), r.u, 1e-9) << r.theta;
    EXPECT_NEAR(px.y(), r.v, 1e-9) << r.theta;
  }
}

TEST(Fisheye, RejectsANonMonotonicPolynomial) {
  EXPECT_THROW(KannalaBrandt(100, 100, 0, 0, Eigen::Vector4d(-0.5, 0, 0, 0), 100 * kDeg), InputError);
}

TEST(Stitcher, PresetLoadsAndRejectsBrokenFiles) {
  const DualFisheyeRig rig = load_dual_fisheye_rig(preset_path());
  EXPECT_EQ(rig.image_width, 1280);
  EXPECT_EQ(rig.image_height, 720);
  EXPECT_NEAR(rig.lenses[1].R_rig_lens(0, 0), -1.0, 1e-12);
  EXPECT_NEAR(rig.lenses[0].lens->max_theta(), 100 * kDeg, 1e-12);
  test::ScopedDir dir("rig");
  std::ifstream in(preset_path());
  std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  std::string broken = text;
  broken.replace(broken.find("model: kannala_brandt"), 21, "model: fisheye_magic");
  test::write_bytes(dir / "a.yaml", broken);
  try {
    load_dual_fisheye_rig(dir / "a.yaml");
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("lenses[0]: model 'fisheye_magic' is unknown"), std::string::npos) << e.what();
  }
  broken = text;
  broken.replace(broken.find("fx: 171.9"), 9, "fxx: 1");
  test::write_bytes(dir / "b.yaml", broken);
  try {
    load_dual_fisheye_rig(dir / "b.yaml");
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("missing field 'fx'"), std::string::npos) << e.what();
  }
  EXPECT_THROW(load_dual_fisheye_rig(dir / "none.yaml"), InputError);
}

// The stated accuracy: a dual-fisheye pair rendered from a known ERP by the inverse model,
// stitched back, reproduces the ERP with PSNR >= 55 dB away from the seam band and >= 53 dB
// inside it (measured 59.8 / 57.6 dB for the Theta preset, 58.3 / 56.8 for the stacked
// double sphere pair; printed below).
void check_round_trip(const DualFisheyeRig& rig, int W) {
  const cv::Mat scene = sphere_scene(W);
  const cv::Mat dual = render_dual_fisheye(rig, scene);
  ASSERT_EQ(dual.cols, rig.image_width);
  const DualFisheyeStitcher stitcher(rig, W);
  const cv::Mat erp = stitcher.stitch(dual);
  ASSERT_EQ(erp.size(), scene.size());
  const double away = psnr_masked(erp, scene, away_from_seam(rig, W, 0.5 * rig.blend_band_deg + 1.0));
  const double band = psnr_masked(erp, scene, away_from_seam(rig, W, 0.5 * rig.blend_band_deg, true));
  std::printf("[stitcher] %s -> %dx%d ERP: PSNR %.2f dB away from the seam band, %.2f dB inside it\n",
              rig.name.c_str(), W, W / 2, away, band);
  EXPECT_GE(away, 55.0);
  EXPECT_GE(band, 53.0);
  // Every ERP pixel is seen by at least one lens (200 + 200 degrees cover the sphere).
  cv::Mat wsum = stitcher.lens0_weight().clone();
  EXPECT_GT(cv::countNonZero(wsum > 0.999f), 0);
  cv::Mat black;
  cv::cvtColor(erp, black, cv::COLOR_BGR2GRAY);
  EXPECT_EQ(cv::countNonZero(black == 0), 0);
  // The check can fail: a stitcher whose back lens is misaligned by 2 degrees does not pass.
  DualFisheyeRig wrong = rig;
  wrong.lenses[1].R_rig_lens = wrong.lenses[1].R_rig_lens * Eigen::AngleAxisd(2 * kDeg, Eigen::Vector3d::UnitY());
  const double wrong_psnr =
      psnr_masked(DualFisheyeStitcher(wrong, W).stitch(dual), scene, away_from_seam(rig, W, 0.5 * rig.blend_band_deg + 1.0));
  EXPECT_LT(wrong_psnr, 30.0);
}

TEST(Stitcher, ThetaPresetReproducesTheErpAwayFromTheSeam) {
  check_round_trip(load_dual_fisheye_rig(preset_path()), 1024);
}

TEST(Stitcher, DoubleSphereStackedLensesWithMisalignment) {
  DualFisheyeRig rig;
  rig.name = "stacked double sphere";
  rig.image_width = 512;
  rig.image_height = 1024;
  rig.blend_band_deg = 8;
  // Scale f so that 100 degrees lands at radius 245 px.
  const DoubleSphere unit(1, 1, 0, 0, -0.15, 0.58, 100 * kDeg);
  Eigen::Vector2d px;
  unit.project(Eigen::Vector3d(std::sin(100 * kDeg), 0, std::cos(100 * kDeg)), &px);
  const double f = 245.0 / px.x();
  const Eigen::Matrix3d tilt = Eigen::AngleAxisd(1.5 * kDeg, Eigen::Vector3d::UnitX()).toRotationMatrix();
  rig.lenses[0] = {"top", std::make_shared<DoubleSphere>(f, f, 256, 256, -0.15, 0.58, 100 * kDeg),
                   Eigen::Matrix3d::Identity(), cv::Rect(0, 0, 512, 512)};
  rig.lenses[1] = {"bottom", std::make_shared<DoubleSphere>(f, f, 256, 768, -0.15, 0.58, 100 * kDeg),
                   Eigen::AngleAxisd(kPi<double>, Eigen::Vector3d::UnitY()).toRotationMatrix() * tilt,
                   cv::Rect(0, 512, 512, 512)};
  check_round_trip(rig, 1024);
}

TEST(Stitcher, StitchedFrameKeepsTimingAndBecomesErp) {
  const DualFisheyeStitcher stitcher(load_dual_fisheye_rig(preset_path()), 256);
  Frame f;
  f.image = cv::Mat(720, 1280, CV_8UC3, cv::Scalar(10, 20, 30));
  f.timestamp = 12.5;
  f.sequence = 7;
  f.gap_before = true;
  const Frame e = stitcher.stitch(f);
  EXPECT_EQ(e.image.cols, 256);
  EXPECT_EQ(e.image.rows, 128);
  ASSERT_TRUE(e.camera);
  EXPECT_EQ(e.camera->type(), CameraType::kEquirectangular);
  EXPECT_EQ(e.timestamp, 12.5);
  EXPECT_EQ(e.sequence, 7);
  EXPECT_TRUE(e.gap_before);
  EXPECT_THROW(stitcher.stitch(cv::Mat(100, 100, CV_8UC3)), InputError);
  EXPECT_GT(DualFisheyeStitcher(load_dual_fisheye_rig(preset_path())).erp_width(), 1000);  // keeps the seam resolution
}

}  // namespace
}  // namespace odgs
