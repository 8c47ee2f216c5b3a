// Camera models and the ERP convention (capture/include/odgs/capture/conventions.h,
// camera_model.h; docs/conventions.md): round trips, hand-computed pixels, cube faces,
// seam wrapping.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "foundation_test_util.h"
#include "odgs/capture/camera_model.h"
#include "odgs/capture/conventions.h"
#include "odgs/capture/error.h"
#include "odgs/capture/resample.h"

namespace odgs {
namespace {

using foundation_test::input_error_message;
using ::testing::HasSubstr;

constexpr double kPiD = kPi<double>;
constexpr int kW = 1024;
constexpr int kH = 512;

// Distance between two ERP u values on the periodic image (u and u +- W are the same pixel).
double erp_u_distance(double a, double b) { return std::abs(wrap_erp_dx(a - b, kW)); }

TEST(FoundationErp, PixelBearingPixelRoundTripRandom) {
  const Equirectangular cam(kW, kH);
  std::mt19937_64 rng(12345);
  std::uniform_real_distribution<double> uu(0.0, kW);
  std::uniform_real_distribution<double> vv(1e-6, kH - 1e-6);
  for (int k = 0; k < 20000; ++k) {
    const Eigen::Vector2d p(uu(rng), vv(rng));
    const Eigen::Vector3d b = cam.unproject(p);
    ASSERT_NEAR(b.norm(), 1.0, 1e-12);
    Eigen::Vector2d q;
    ASSERT_TRUE(cam.project(b, &q));
    EXPECT_LT(erp_u_distance(q.x(), p.x()), 1e-7) << "u " << p.x() << " v " << p.y();
    EXPECT_NEAR(q.y(), p.y(), 1e-7) << "u " << p.x() << " v " << p.y();
  }
}

TEST(FoundationErp, PixelBearingPixelRoundTripNearPolesAndSeam) {
  const Equirectangular cam(kW, kH);
  // |lat| > 89 deg <=> v < H/180 or v > H - H/180.
  const double polar_band = kH / 180.0;
  std::mt19937_64 rng(777);
  std::uniform_real_distribution<double> uu(0.0, kW);
  std::uniform_real_distribution<double> band(1e-4, polar_band);
  int polar = 0;
  for (int k = 0; k < 5000; ++k) {
    const double v = (k % 2 == 0) ? band(rng) : kH - band(rng);
    const Eigen::Vector2d p(uu(rng), v);
    double lon, lat;
    erp_pixel_to_lonlat(p.x(), p.y(), kW, kH, &lon, &lat);
    ASSERT_GT(std::abs(lat), 89.0 * kPiD / 180.0);
    ++polar;
    Eigen::Vector2d q;
    ASSERT_TRUE(cam.project(cam.unproject(p), &q));
    // Near the pole a longitude error is divided by cos(lat) >= 1.7e-6 rad: still tiny in px.
    EXPECT_LT(erp_u_distance(q.x(), p.x()), 1e-6) << "u " << p.x() << " v " << p.y();
    EXPECT_NEAR(q.y(), p.y(), 1e-7);
  }
  EXPECT_EQ(polar, 5000);
  // lon = +-180 deg: the seam columns u = 0 and u = W, at several latitudes.
  for (double u : {0.0, static_cast<double>(kW), 1e-9, kW - 1e-9}) {
    for (double v : {0.5, 1.0, 100.25, kH / 2.0, kH - 0.5}) {
      Eigen::Vector2d q;
      ASSERT_TRUE(cam.project(cam.unproject({u, v}), &q));
      EXPECT_LT(erp_u_distance(q.x(), u), 1e-7) << "u " << u << " v " << v;
      EXPECT_GE(q.x(), 0.0);
      EXPECT_LE(q.x(), kW);
      EXPECT_NEAR(q.y(), v, 1e-7);
    }
  }
}

TEST(FoundationErp, BearingPixelBearingRoundTrip) {
  const Equirectangular cam(kW, kH);
  std::mt19937_64 rng(4242);
  std::normal_distribution<double> n(0.0, 1.0);
  std::vector<Eigen::Vector3d> dirs;
  for (int k = 0; k < 20000; ++k) dirs.emplace_back(n(rng), n(rng), n(rng));
  // Near the poles, on the seam (lon = +-pi from either side), and unnormalised.
  dirs.emplace_back(1e-3, -1, 2e-3);
  dirs.emplace_back(-1e-4, 1, 1e-4);
  dirs.emplace_back(0, 0.3, -1);
  dirs.emplace_back(1e-12, 0.3, -1);
  dirs.emplace_back(-1e-12, -0.3, -1);
  dirs.emplace_back(0, 0, -5);
  dirs.emplace_back(0.0, 0.0, 7.0);
  for (const Eigen::Vector3d& d : dirs) {
    Eigen::Vector2d p;
    ASSERT_TRUE(cam.project(d, &p));
    EXPECT_GE(p.x(), 0.0);
    EXPECT_LE(p.x(), kW);
    EXPECT_GE(p.y(), 0.0);
    EXPECT_LE(p.y(), kH);
    const Eigen::Vector3d b = cam.unproject(p);
    EXPECT_LT((b - d.normalized()).norm(), 1e-12) << d.transpose();
  }
}

TEST(FoundationErp, HandComputedDirections) {
  const int W = 512, H = 256;
  const Equirectangular cam(W, H);
  Eigen::Vector2d p;
  ASSERT_TRUE(cam.project({0, 0, 1}, &p));  // forward -> image centre
  EXPECT_NEAR(p.x(), W / 2.0, 1e-12);
  EXPECT_NEAR(p.y(), H / 2.0, 1e-12);
  ASSERT_TRUE(cam.project({2, 0, 0}, &p));  // right -> u = 3W/4
  EXPECT_NEAR(p.x(), 3.0 * W / 4.0, 1e-12);
  EXPECT_NEAR(p.y(), H / 2.0, 1e-12);
  ASSERT_TRUE(cam.project({-1, 0, 0}, &p));  // left -> u = W/4
  EXPECT_NEAR(p.x(), W / 4.0, 1e-12);
  ASSERT_TRUE(cam.project({0, -3, 0}, &p));  // up (-y) -> top row
  EXPECT_NEAR(p.y(), 0.0, 1e-12);
  ASSERT_TRUE(cam.project({0, 1, 0}, &p));  // down (+y) -> bottom row
  EXPECT_NEAR(p.y(), H, 1e-12);
  ASSERT_TRUE(cam.project({0, 0, -1}, &p));  // backward -> the seam, u = 0 or W
  EXPECT_TRUE(std::abs(p.x()) < 1e-12 || std::abs(p.x() - W) < 1e-12) << p.x();
  EXPECT_NEAR(p.y(), H / 2.0, 1e-12);
  // 45 deg up-right: lon = pi/2, lat = +pi/4 -> (3W/4, H/4).
  ASSERT_TRUE(cam.project({1, -1, 0}, &p));
  EXPECT_NEAR(p.x(), 3.0 * W / 4.0, 1e-12);
  EXPECT_NEAR(p.y(), H / 4.0, 1e-12);

  // Unproject: image centre = +z; pixel (0, 0) centre (0.5, 0.5) follows the formula.
  EXPECT_LT((cam.unproject({W / 2.0, H / 2.0}) - Eigen::Vector3d(0, 0, 1)).norm(), 1e-15);
  EXPECT_LT((cam.unproject({3.0 * W / 4.0, H / 2.0}) - Eigen::Vector3d(1, 0, 0)).norm(), 1e-15);
  EXPECT_LT((cam.unproject({W / 2.0, 0.0}) - Eigen::Vector3d(0, -1, 0)).norm(), 1e-15);
  const double lon = (0.5 / W - 0.5) * 2 * kPiD, lat = (0.5 - 0.5 / H) * kPiD;
  const Eigen::Vector3d b00 = cam.unproject({0.5, 0.5});
  EXPECT_NEAR(b00.x(), std::cos(lat) * std::sin(lon), 1e-15);
  EXPECT_NEAR(b00.y(), -std::sin(lat), 1e-15);
  EXPECT_NEAR(b00.z(), std::cos(lat) * std::cos(lon), 1e-15);
  EXPECT_NEAR(cam.pixels_per_radian(), W / (2 * kPiD), 1e-12);

  // Degenerate directions do not project.
  EXPECT_FALSE(cam.project({0, 0, 0}, &p));
  EXPECT_FALSE(cam.project({NAN, 0, 1}, &p));
}

TEST(FoundationErp, WidthMustBeTwiceHeight) {
  EXPECT_THAT(input_error_message([] { Equirectangular(500, 256); }), HasSubstr("W = 2H"));
  EXPECT_THAT(input_error_message([] { Equirectangular(512, 512); }), HasSubstr("512x512"));
  EXPECT_THAT(input_error_message([] { Equirectangular(0, 0); }), HasSubstr("W = 2H"));
  EXPECT_THAT(input_error_message([] { Equirectangular(-2, -1); }), HasSubstr("W = 2H"));
  EXPECT_NO_THROW(Equirectangular(2, 1));
  EXPECT_THAT(input_error_message([] { make_camera(CameraType::kEquirectangular, 300, 200); }),
              HasSubstr("300x200"));
}

TEST(FoundationErp, LonLatHelpersAgreeWithFormulas) {
  // lat uses the atan2 form of -asin(y/|b|); it must agree with asin away from the poles.
  std::mt19937_64 rng(9);
  std::normal_distribution<double> n(0.0, 1.0);
  for (int k = 0; k < 1000; ++k) {
    const Eigen::Vector3d b(n(rng), n(rng), n(rng));
    double lon, lat;
    bearing_to_lonlat(b.x(), b.y(), b.z(), &lon, &lat);
    EXPECT_NEAR(lon, std::atan2(b.x(), b.z()), 1e-15);
    EXPECT_NEAR(lat, -std::asin(b.y() / b.norm()), 1e-12);
    double u, v;
    lonlat_to_erp_pixel(lon, lat, kW, kH, &u, &v);
    EXPECT_NEAR(u, kW * (0.5 + lon / (2 * kPiD)), 1e-9);
    EXPECT_NEAR(v, kH * (0.5 - lat / kPiD), 1e-9);
  }
  // Float instantiation (the rasterizer's) matches double to float precision.
  float lonf, latf;
  bearing_to_lonlat(0.3f, -0.4f, 0.5f, &lonf, &latf);
  double lond, latd;
  bearing_to_lonlat(0.3, -0.4, 0.5, &lond, &latd);
  EXPECT_NEAR(lonf, lond, 1e-6);
  EXPECT_NEAR(latf, latd, 1e-6);
}

TEST(FoundationWrap, WrapErpDx) {
  EXPECT_DOUBLE_EQ(wrap_erp_dx(0.0, 512), 0.0);
  EXPECT_DOUBLE_EQ(wrap_erp_dx(300.0, 512), -212.0);
  EXPECT_DOUBLE_EQ(wrap_erp_dx(-300.0, 512), 212.0);
  EXPECT_DOUBLE_EQ(wrap_erp_dx(255.5, 512), 255.5);
  EXPECT_DOUBLE_EQ(wrap_erp_dx(256.0, 512), -256.0);  // range is [-W/2, W/2)
  EXPECT_DOUBLE_EQ(wrap_erp_dx(-256.0, 512), -256.0);
  EXPECT_DOUBLE_EQ(wrap_erp_dx(1029.0, 512), 5.0);
  EXPECT_DOUBLE_EQ(wrap_erp_dx(-1029.0, 512), -5.0);
  // Just below -W/2 with W not a power of two (e.g. 3840): fmod gives a tiny negative
  // whose + W rounds up to W; the result must still lie in [-W/2, W/2).
  for (int width : {500, 600, 3840}) {
    const double half = width / 2.0;
    const double wd = wrap_erp_dx(std::nextafter(-half, -1e9), width);
    EXPECT_GE(wd, -half) << width;
    EXPECT_LT(wd, half) << width;
    const float wf = wrap_erp_dx(std::nextafter(static_cast<float>(-half), -1e9f), width);
    EXPECT_GE(wf, static_cast<float>(-half)) << width;
    EXPECT_LT(wf, static_cast<float>(half)) << width;
  }
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> d(-5000, 5000);
  for (int k = 0; k < 10000; ++k) {
    const double x = d(rng);
    const double r = wrap_erp_dx(x, 512);
    ASSERT_GE(r, -256.0) << x;
    ASSERT_LT(r, 256.0) << x;
    const double laps = (x - r) / 512.0;
    ASSERT_NEAR(laps, std::round(laps), 1e-9) << x;
    const float rf = wrap_erp_dx(static_cast<float>(x), 512);
    ASSERT_GE(rf, -256.0f) << x;
    ASSERT_LT(rf, 256.0f) << x;
  }
}

TEST(FoundationWrap, WrapErpU) {
  EXPECT_DOUBLE_EQ(wrap_erp_u(-0.5, 512), 511.5);
  EXPECT_DOUBLE_EQ(wrap_erp_u(512.0, 512), 0.0);
  EXPECT_DOUBLE_EQ(wrap_erp_u(1024.25, 512), 0.25);
  EXPECT_DOUBLE_EQ(wrap_erp_u(100.0, 512), 100.0);
  EXPECT_DOUBLE_EQ(wrap_erp_u(-1e-20, 512), 0.0);  // rounds to W, must come back as 0
  EXPECT_LT(wrap_erp_u(-1e-7f, 512), 512.0f);
  std::mt19937_64 rng(6);
  std::uniform_real_distribution<double> d(-5000, 5000);
  for (int k = 0; k < 10000; ++k) {
    const double x = d(rng);
    const double r = wrap_erp_u(x, 512);
    ASSERT_GE(r, 0.0);
    ASSERT_LT(r, 512.0);
    const double laps = (x - r) / 512.0;
    ASSERT_NEAR(laps, std::round(laps), 1e-9) << x;
  }
}

TEST(FoundationPinhole, ProjectUnprojectHandComputed) {
  const Pinhole cam(200, 210, 160.5, 120.25, 320, 240);
  EXPECT_EQ(cam.type(), CameraType::kPinhole);
  EXPECT_EQ(cam.width(), 320);
  EXPECT_EQ(cam.height(), 240);
  Eigen::Vector2d p;
  ASSERT_TRUE(cam.project({1, -2, 4}, &p));
  EXPECT_NEAR(p.x(), 200 * 0.25 + 160.5, 1e-12);
  EXPECT_NEAR(p.y(), 210 * -0.5 + 120.25, 1e-12);
  const Eigen::Vector3d b = cam.unproject({210.5, 15.25});
  EXPECT_LT((b - Eigen::Vector3d(1, -2, 4).normalized()).norm(), 1e-15);
  // The principal point (cx, cy) is the optical axis; with cx = W/2 that is the boundary
  // between pixels W/2-1 and W/2 (pixel centres at +0.5).
  EXPECT_LT((cam.unproject({160.5, 120.25}) - Eigen::Vector3d(0, 0, 1)).norm(), 1e-15);
  // z <= 0 (and non-finite) does not project.
  EXPECT_FALSE(cam.project({0.1, 0.2, 0.0}, &p));
  EXPECT_FALSE(cam.project({0.1, 0.2, -1.0}, &p));
  EXPECT_FALSE(cam.project({0.0, 0.0, -1e-300}, &p));
  EXPECT_FALSE(cam.project({NAN, 0.0, 1.0}, &p));
  EXPECT_TRUE(cam.project({0.0, 0.0, 1e-300}, &p));
  // Points outside the image still project; in_image says whether they fall inside.
  ASSERT_TRUE(cam.project({10, 0, 1}, &p));
  EXPECT_FALSE(cam.in_image(p));
  EXPECT_TRUE(cam.in_image({0.0, 0.0}));
  EXPECT_FALSE(cam.in_image({320.0, 10.0}));
  EXPECT_THAT(cam.describe(), HasSubstr("fx=200"));
}

TEST(FoundationPinhole, RandomRoundTrips) {
  const Pinhole cam(300, 280, 150, 100, 300, 200);
  std::mt19937_64 rng(31);
  std::uniform_real_distribution<double> uu(-50, 350), vv(-50, 250);
  for (int k = 0; k < 5000; ++k) {
    const Eigen::Vector2d p(uu(rng), vv(rng));
    const Eigen::Vector3d b = cam.unproject(p);
    ASSERT_NEAR(b.norm(), 1.0, 1e-12);
    ASSERT_GT(b.z(), 0.0);
    Eigen::Vector2d q;
    ASSERT_TRUE(cam.project(b * 3.7, &q));
    EXPECT_LT((q - p).norm(), 1e-9);
  }
}

TEST(FoundationPinhole, FromFovAndInvalid) {
  const Pinhole cam = Pinhole::from_fov(kPiD / 2, 256, 256);  // the benchmark's persp views
  EXPECT_NEAR(cam.fx(), 128.0, 1e-12);
  EXPECT_NEAR(cam.fy(), 128.0, 1e-12);
  EXPECT_NEAR(cam.cx(), 128.0, 1e-12);
  EXPECT_NEAR(cam.cy(), 128.0, 1e-12);
  Eigen::Vector2d p;
  ASSERT_TRUE(cam.project({1, 0, 1}, &p));  // 45 deg right -> right image border
  EXPECT_NEAR(p.x(), 256.0, 1e-12);
  EXPECT_THAT(input_error_message([] { Pinhole(0, 1, 0, 0, 10, 10); }), HasSubstr("fx=0"));
  EXPECT_THAT(input_error_message([] { Pinhole(1, NAN, 0, 0, 10, 10); }), HasSubstr("fx, fy > 0"));
  EXPECT_THAT(input_error_message([] { Pinhole(1, 1, 0, 0, 0, 10); }), HasSubstr("size=0x10"));
  EXPECT_THAT(input_error_message([] { Pinhole(1, 1, INFINITY, 0, 10, 10); }), HasSubstr("cx=inf"));
  auto clone = cam.clone();
  Eigen::Vector2d q;
  ASSERT_TRUE(clone->project({1, 0, 1}, &q));
  EXPECT_EQ(q, p);
}

TEST(FoundationCube, FaceRotationsAreProperAndAxesAsDocumented) {
  const Eigen::Vector3d axis[kNumCubeFaces] = {{0, 0, 1},  {1, 0, 0}, {0, 0, -1},
                                               {-1, 0, 0}, {0, -1, 0}, {0, 1, 0}};
  const char* names[kNumCubeFaces] = {"front", "right", "back", "left", "up", "down"};
  for (int f = 0; f < kNumCubeFaces; ++f) {
    const CubeFace face = static_cast<CubeFace>(f);
    SCOPED_TRACE(names[f]);
    EXPECT_STREQ(to_string(face), names[f]);
    const Eigen::Matrix3d R = cube_face_rotation(face);
    EXPECT_LT((R.transpose() * R - Eigen::Matrix3d::Identity()).norm(), 1e-15);
    EXPECT_NEAR(R.determinant(), 1.0, 1e-15);
    // Optical axis of the face camera (its +z) in the ERP camera frame.
    EXPECT_EQ(R.col(2), axis[f]);
    if (f <= static_cast<int>(CubeFace::kLeft)) {
      EXPECT_EQ(R.col(1), Eigen::Vector3d(0, 1, 0));  // y stays down
    }
  }
  // Up face: image down (+y) points forward; down face: image down points backward,
  // so the front face's top edge meets the up face's bottom edge, and its bottom edge the
  // down face's top edge.
  EXPECT_EQ(cube_face_rotation(CubeFace::kUp).col(1), Eigen::Vector3d(0, 0, 1));
  EXPECT_EQ(cube_face_rotation(CubeFace::kDown).col(1), Eigen::Vector3d(0, 0, -1));
  // Side faces go clockwise seen from above: front -> right -> back -> left.
  EXPECT_EQ(cube_face_rotation(CubeFace::kRight).col(0), Eigen::Vector3d(0, 0, -1));
  EXPECT_EQ(cube_face_rotation(CubeFace::kBack).col(0), Eigen::Vector3d(-1, 0, 0));
  EXPECT_EQ(cube_face_rotation(CubeFace::kLeft).col(0), Eigen::Vector3d(0, 0, 1));
}

TEST(FoundationCube, FaceCameraAndFaceLookup) {
  const int S = 64;
  const Pinhole cam = cube_face_camera(S);
  EXPECT_EQ(cam.width(), S);
  EXPECT_EQ(cam.height(), S);
  EXPECT_DOUBLE_EQ(cam.fx(), S / 2.0);
  EXPECT_DOUBLE_EQ(cam.cx(), S / 2.0);
  for (int f = 0; f < kNumCubeFaces; ++f) {
    const CubeFace face = static_cast<CubeFace>(f);
    const Eigen::Matrix3d R = cube_face_rotation(face);
    Eigen::Vector2d p;
    EXPECT_EQ(cube_face_of(R.col(2), S, &p), face);
    EXPECT_NEAR(p.x(), S / 2.0, 1e-12);
    EXPECT_NEAR(p.y(), S / 2.0, 1e-12);
    // A direction slightly off-axis stays on the face and its pixel matches the face camera.
    const Eigen::Vector3d d = R * Eigen::Vector3d(0.3, -0.2, 1.0);
    EXPECT_EQ(cube_face_of(d, S, &p), face);
    Eigen::Vector2d q;
    ASSERT_TRUE(cam.project({0.3, -0.2, 1.0}, &q));
    EXPECT_LT((p - q).norm(), 1e-12);
  }
  // Every direction lands on the face whose pixel lies inside [0, S]^2.
  std::mt19937_64 rng(8);
  std::normal_distribution<double> n(0.0, 1.0);
  for (int k = 0; k < 5000; ++k) {
    const Eigen::Vector3d d(n(rng), n(rng), n(rng));
    Eigen::Vector2d p;
    const CubeFace face = cube_face_of(d, S, &p);
    ASSERT_GE(p.x(), -1e-9);
    ASSERT_LE(p.x(), S + 1e-9);
    ASSERT_GE(p.y(), -1e-9);
    ASSERT_LE(p.y(), S + 1e-9);
    EXPECT_LT((cam.unproject(p) - cube_face_rotation(face).transpose() * d.normalized()).norm(), 1e-12);
  }
  // Front's right border is the right face's left border (same direction).
  for (double y : {-0.9, -0.3, 0.0, 0.5}) {
    const Eigen::Vector3d d(1.0, y, 1.0);
    Eigen::Vector2d pf, pr;
    ASSERT_TRUE(cam.project(cube_face_rotation(CubeFace::kFront).transpose() * d, &pf));
    ASSERT_TRUE(cam.project(cube_face_rotation(CubeFace::kRight).transpose() * d, &pr));
    EXPECT_NEAR(pf.x(), S, 1e-12);
    EXPECT_NEAR(pr.x(), 0.0, 1e-12);
    EXPECT_NEAR(pf.y(), pr.y(), 1e-12);
  }
  // Front's top edge is up's bottom edge; front's bottom edge is down's top edge.
  for (double x : {-0.9, -0.3, 0.0, 0.5}) {
    Eigen::Vector2d pf, pu, pd;
    ASSERT_TRUE(cam.project(Eigen::Vector3d(x, -1.0, 1.0), &pf));
    ASSERT_TRUE(cam.project(cube_face_rotation(CubeFace::kUp).transpose() * Eigen::Vector3d(x, -1.0, 1.0), &pu));
    EXPECT_NEAR(pf.y(), 0.0, 1e-12);
    EXPECT_NEAR(pu.y(), S, 1e-12);
    EXPECT_NEAR(pf.x(), pu.x(), 1e-12);
    ASSERT_TRUE(cam.project(Eigen::Vector3d(x, 1.0, 1.0), &pf));
    ASSERT_TRUE(cam.project(cube_face_rotation(CubeFace::kDown).transpose() * Eigen::Vector3d(x, 1.0, 1.0), &pd));
    EXPECT_NEAR(pf.y(), S, 1e-12);
    EXPECT_NEAR(pd.y(), 0.0, 1e-12);
    EXPECT_NEAR(pf.x(), pd.x(), 1e-12);
  }
}

TEST(FoundationCamera, MakeCameraAndClone) {
  auto erp = make_camera(CameraType::kEquirectangular, 64, 32);
  EXPECT_EQ(erp->type(), CameraType::kEquirectangular);
  EXPECT_EQ(erp->width(), 64);
  EXPECT_EQ(erp->height(), 32);
  EXPECT_EQ(erp->describe(), "equirectangular 64x32");
  auto copy = erp->clone();
  EXPECT_EQ(copy->unproject({10.25, 3.5}), erp->unproject({10.25, 3.5}));
  auto pin = make_camera(CameraType::kPinhole, 40, 30);
  EXPECT_EQ(pin->type(), CameraType::kPinhole);
  Eigen::Vector2d p;
  ASSERT_TRUE(pin->project({1, 0, 1}, &p));  // 90 deg hfov
  EXPECT_NEAR(p.x(), 40.0, 1e-12);
}

}  // namespace
}  // namespace odgs
