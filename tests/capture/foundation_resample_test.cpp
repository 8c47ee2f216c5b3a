// Resampling between ERP, pinhole and cube-map images (capture/resample.h): error bounds
// on a smooth synthetic sphere image, seam and pole handling of the ERP sampler.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>

#include "odgs/capture/camera_model.h"
#include "odgs/capture/conventions.h"
#include "odgs/capture/resample.h"

namespace odgs {
namespace {

// A smooth function on the sphere (low-frequency sinusoids in lon/lat, each term a
// low-degree spherical harmonic, so it is continuous over the poles and the seam).
// Channel c gets a different mix. Range about [8, 248].
float smooth_value(const Eigen::Vector3d& bearing, int c) {
  double lon, lat;
  bearing_to_lonlat(bearing.x(), bearing.y(), bearing.z(), &lon, &lat);
  const double cl = std::cos(lat);
  switch (c) {
    case 0: return static_cast<float>(128 + 60 * std::sin(lat) + 50 * cl * std::cos(lon - 0.3));
    case 1: return static_cast<float>(128 + 70 * cl * cl * std::sin(2 * lon) + 30 * std::sin(2 * lat) * std::cos(lon));
    default: return static_cast<float>(128 - 40 * cl * std::sin(lon) + 60 * (1.5 * std::sin(lat) * std::sin(lat) - 0.5));
  }
}

cv::Mat make_smooth_erp(int W) {
  const Equirectangular cam(W, W / 2);
  cv::Mat img(W / 2, W, CV_32FC3);
  for (int j = 0; j < img.rows; ++j)
    for (int i = 0; i < img.cols; ++i) {
      const Eigen::Vector3d b = cam.unproject({i + 0.5, j + 0.5});
      for (int c = 0; c < 3; ++c) img.ptr<float>(j)[3 * i + c] = smooth_value(b, c);
    }
  return img;
}

struct ErrorStats {
  double mean = 0, max = 0;
};

// Compares every pixel of `img` (CV_32FC3) rendered by `cam` (rotated by R into the ERP
// camera frame) with the analytic function.
ErrorStats analytic_error(const cv::Mat& img, const CameraModel& cam, const Eigen::Matrix3d& R) {
  ErrorStats s;
  double sum = 0;
  for (int j = 0; j < img.rows; ++j)
    for (int i = 0; i < img.cols; ++i) {
      const Eigen::Vector3d b = R * cam.unproject({i + 0.5, j + 0.5});
      for (int c = 0; c < 3; ++c) {
        const double e = std::abs(img.ptr<float>(j)[3 * i + c] - smooth_value(b, c));
        sum += e;
        s.max = std::max(s.max, e);
      }
    }
  s.mean = sum / (3.0 * img.total());
  return s;
}

TEST(FoundationResample, ErpToCubemapToErpErrorBound) {
  // 256x128 ERP (1.41 deg/px), 64 px faces (1.41 deg/px at face centre).
  const int W = 256, S = 64;
  const cv::Mat erp = make_smooth_erp(W);
  const auto faces = erp_to_cubemap(erp, S);
  for (int f = 0; f < kNumCubeFaces; ++f) {
    ASSERT_EQ(faces[f].rows, S);
    ASSERT_EQ(faces[f].cols, S);
    ASSERT_EQ(faces[f].type(), CV_32FC3);
    const ErrorStats e = analytic_error(faces[f], cube_face_camera(S), cube_face_rotation(static_cast<CubeFace>(f)));
    RecordProperty(std::string("face_") + to_string(static_cast<CubeFace>(f)) + "_max", std::to_string(e.max));
    // Stated bound for one bilinear ERP lookup (measured max 0.033):
    // mean < 0.02, max < 0.1 grey levels.
    EXPECT_LT(e.mean, 0.02) << to_string(static_cast<CubeFace>(f));
    EXPECT_LT(e.max, 0.1) << to_string(static_cast<CubeFace>(f));
  }
  const cv::Mat back = cubemap_to_erp(faces, W);
  ASSERT_EQ(back.cols, W);
  ASSERT_EQ(back.rows, W / 2);
  ASSERT_EQ(back.type(), CV_32FC3);
  const ErrorStats round = analytic_error(back, Equirectangular(W, W / 2), Eigen::Matrix3d::Identity());
  double sum = 0, mx = 0;
  for (int j = 0; j < back.rows; ++j)
    for (int i = 0; i < 3 * back.cols; ++i) {
      const double e = std::abs(back.ptr<float>(j)[i] - erp.ptr<float>(j)[i]);
      sum += e;
      mx = std::max(mx, e);
    }
  const double mean_vs_input = sum / (3.0 * back.total());
  // Stated bound for ERP -> cubemap -> ERP (two bilinear lookups, values 8..248; measured
  // mean 0.013, max 0.060): mean abs error < 0.03 and max < 0.15 grey levels, against the
  // input and the analytic image. The max bound needs cubemap_to_erp to sample across
  // face borders (clamping at the face edge gave max 0.81 here).
  EXPECT_LT(mean_vs_input, 0.03);
  EXPECT_LT(mx, 0.15);
  EXPECT_LT(round.mean, 0.03);
  EXPECT_LT(round.max, 0.15);
  std::printf("ERP->cube->ERP %dx%d, faces %d: mean %.4f max %.4f (vs input), mean %.4f max %.4f (vs analytic)\n", W,
              W / 2, S, mean_vs_input, mx, round.mean, round.max);
}

TEST(FoundationResample, ErpToCubemapToErp8Bit) {
  // 8-bit images: values are rounded on each store, so the bound includes 2 x 0.5 rounding.
  const int W = 128, S = 32;
  cv::Mat erp8;
  make_smooth_erp(W).convertTo(erp8, CV_8UC3);
  const auto faces = erp_to_cubemap(erp8, S);
  ASSERT_EQ(faces[0].type(), CV_8UC3);
  const cv::Mat back = cubemap_to_erp(faces, W);
  ASSERT_EQ(back.type(), CV_8UC3);
  cv::Mat diff;
  cv::absdiff(back, erp8, diff);
  double mx;
  cv::minMaxLoc(diff.reshape(1), nullptr, &mx);
  EXPECT_LT(cv::mean(diff)[0], 0.6);
  EXPECT_LE(mx, 3.0);
}

TEST(FoundationResample, ErpToPinholeMatchesAnalytic) {
  const int W = 512;
  const cv::Mat erp = make_smooth_erp(W);
  const Pinhole cam = Pinhole::from_fov(70.0 * kPi<double> / 180.0, 80, 60);
  // Look 100 deg to the right and 30 deg up (a view crossing no seam) and straight back
  // (a view centred on the seam) and straight up (over the pole).
  const Eigen::Matrix3d yaw_pitch =
      (Eigen::AngleAxisd(100.0 * kPi<double> / 180.0, Eigen::Vector3d::UnitY()) *
       Eigen::AngleAxisd(30.0 * kPi<double> / 180.0, Eigen::Vector3d::UnitX()))
          .toRotationMatrix();
  for (const Eigen::Matrix3d& R : {yaw_pitch, cube_face_rotation(CubeFace::kBack), cube_face_rotation(CubeFace::kUp)}) {
    const cv::Mat view = erp_to_camera(erp, cam, R);
    ASSERT_EQ(view.size(), cv::Size(80, 60));
    const ErrorStats e = analytic_error(view, cam, R);
    std::printf("ERP %dx%d -> pinhole 80x60: mean %.4f max %.4f\n", W, W / 2, e.mean, e.max);
    // Stated bound at 0.7 deg/px ERP (measured mean <= 0.002, max <= 0.008):
    // mean < 0.005, max < 0.03 grey levels.
    EXPECT_LT(e.mean, 0.005);
    EXPECT_LT(e.max, 0.03);
  }
  // The view's optical axis pixel shows the ERP pixel it points at: the ERP of a
  // right-looking face at its centre equals the ERP sample at u = 3W/4.
  const cv::Mat right = erp_to_camera(erp, cube_face_camera(2), cube_face_rotation(CubeFace::kRight));
  float expect[3];
  // Pixel (0,0) of a 2x2 face has centre (0.5, 0.5): direction (-0.5, -0.5, 1) in the face.
  Eigen::Vector2d p;
  Equirectangular(W, W / 2).project(cube_face_rotation(CubeFace::kRight) * Eigen::Vector3d(-0.5, -0.5, 1), &p);
  sample_erp_bilinear(erp, p.x(), p.y(), expect);
  for (int c = 0; c < 3; ++c) EXPECT_FLOAT_EQ(right.ptr<float>(0)[c], expect[c]);
}

TEST(FoundationResample, BilinearSeamAndPoles) {
  // 8x4 single-channel float ERP, value = 10 * row + column.
  cv::Mat img(4, 8, CV_32FC1);
  for (int j = 0; j < 4; ++j)
    for (int i = 0; i < 8; ++i) img.at<float>(j, i) = 10.0f * j + i;
  float v;
  // Pixel centres return the pixel exactly.
  sample_erp_bilinear(img, 3.5, 2.5, &v);
  EXPECT_FLOAT_EQ(v, 23.0f);
  // u = 0.2 lies between the centres of column W-1 (u = -0.5 == 7.5) and column 0 (0.5).
  sample_erp_bilinear(img, 0.2, 2.5, &v);
  EXPECT_NEAR(v, 20 + 0.3 * 7 + 0.7 * 0, 1e-5);
  sample_erp_bilinear(img, 7.8, 2.5, &v);
  EXPECT_NEAR(v, 20 + 0.7 * 7 + 0.3 * 0, 1e-5);
  sample_erp_bilinear(img, 8.2, 2.5, &v);  // u + W is the same pixel
  EXPECT_NEAR(v, 20 + 0.3 * 7, 1e-5);
  sample_erp_bilinear(img, -7.8, 2.5, &v);
  EXPECT_NEAR(v, 20 + 0.3 * 7, 1e-5);
  // Above the top row centre the sphere continues on the opposite meridian (u + W/2).
  sample_erp_bilinear(img, 2.5, 0.2, &v);  // rows "-1" (= row 0 at column 6) and 0
  EXPECT_NEAR(v, 0.3 * 6 + 0.7 * 2, 1e-5);
  sample_erp_bilinear(img, 2.5, 3.8, &v);  // rows 3 and "4" (= row 3 at column 6)
  EXPECT_NEAR(v, 0.7 * 32 + 0.3 * 36, 1e-5);
  // Exactly at the pole every column pair averages the two opposite meridians.
  sample_erp_bilinear(img, 2.5, 0.0, &v);
  EXPECT_NEAR(v, 0.5 * 6 + 0.5 * 2, 1e-5);

  // 8-bit, 3 channels: the seam blends per channel.
  cv::Mat c3(4, 8, CV_8UC3, cv::Scalar(0, 0, 0));
  for (int j = 0; j < 4; ++j) {
    c3.at<cv::Vec3b>(j, 7) = cv::Vec3b(100, 200, 50);
    c3.at<cv::Vec3b>(j, 0) = cv::Vec3b(0, 100, 250);
  }
  float out[3];
  sample_erp_bilinear(c3, 0.0, 1.5, out);  // halfway between columns 7 and 0
  EXPECT_NEAR(out[0], 50.0f, 1e-4);
  EXPECT_NEAR(out[1], 150.0f, 1e-4);
  EXPECT_NEAR(out[2], 150.0f, 1e-4);
}

TEST(FoundationResample, UnsupportedImagesAreRejected) {
  EXPECT_THROW(erp_to_camera(cv::Mat(), cube_face_camera(4), Eigen::Matrix3d::Identity()), std::invalid_argument);
  EXPECT_THROW(erp_to_camera(cv::Mat(4, 8, CV_16UC1, cv::Scalar(0)), cube_face_camera(4), Eigen::Matrix3d::Identity()),
               std::invalid_argument);
  float out[4];
  EXPECT_THROW(sample_erp_bilinear(cv::Mat(4, 8, CV_64FC1, cv::Scalar(0)), 1.0, 1.0, out), std::invalid_argument);
  std::array<cv::Mat, kNumCubeFaces> faces;
  for (auto& f : faces) f = cv::Mat(4, 4, CV_8UC3, cv::Scalar::all(0));
  faces[3] = cv::Mat(4, 5, CV_8UC3, cv::Scalar::all(0));
  EXPECT_THROW(cubemap_to_erp(faces, 16), std::invalid_argument);
}

}  // namespace
}  // namespace odgs

namespace odgs {

// Bicubic ERP sampling: pixel centres exactly, a linear ramp reproduced between them (Keys'
// kernel reproduces linear functions), the same taps as bilinear over the seam and the poles
// (a constant image stays constant everywhere, a column ramp wraps), sharper than bilinear on
// a step, and the same value through the fast interior path and the wrapped one.
TEST(FoundationResample, BicubicCentresRampsSeamAndPoles) {
  cv::Mat img(16, 32, CV_32FC1);
  for (int j = 0; j < 16; ++j)
    for (int i = 0; i < 32; ++i) img.at<float>(j, i) = 10.0f * j + 0.5f * i;
  float v;
  sample_erp_bicubic(img, 7.5, 5.5, &v);
  EXPECT_FLOAT_EQ(v, 53.5f);
  sample_erp_bicubic(img, 7.9, 5.25, &v);  // interior: the ramp 10 (v - 0.5) + 0.5 (u - 0.5)
  EXPECT_NEAR(v, 10 * 4.75 + 0.5 * 7.4, 1e-4);
  // A constant image is constant everywhere, over the seam and past the poles.
  const cv::Mat flat(16, 32, CV_32FC3, cv::Scalar(0.25, 0.5, 0.75));
  float c[3];
  for (double u : {0.1, 31.9, 16.0})
    for (double vv : {0.05, 8.0, 15.95}) {
      sample_erp_bicubic(flat, u, vv, c);
      EXPECT_NEAR(c[0], 0.25, 1e-6) << u << "," << vv;
      EXPECT_NEAR(c[2], 0.75, 1e-6) << u << "," << vv;
    }
  // Over the seam: a picture shifted by half a lap samples the same as the shifted point.
  cv::Mat shifted(16, 32, CV_32FC1);
  for (int j = 0; j < 16; ++j)
    for (int i = 0; i < 32; ++i) shifted.at<float>(j, i) = img.at<float>(j, (i + 16) % 32);
  float a, b;
  sample_erp_bicubic(img, 0.3, 6.7, &a);         // the wrapped path (taps in columns 30..1)
  sample_erp_bicubic(shifted, 16.3, 6.7, &b);    // the interior path, the same taps
  EXPECT_NEAR(a, b, 1e-5);
  // A vertical step: bicubic rises steeper than bilinear between the two columns.
  cv::Mat step(16, 32, CV_32FC1, cv::Scalar(0));
  step.colRange(16, 32).setTo(1.0);
  float lin, cub;
  sample_erp_bilinear(step, 15.75, 8.0, &lin);  // a quarter of the way from column 15 to 16
  sample_erp_bicubic(step, 15.75, 8.0, &cub);
  EXPECT_NEAR(lin, 0.25, 1e-6);
  EXPECT_NEAR(cub, 0.203125, 1e-6);  // Catmull-Rom: 0.2266 - 0.0234 (the lobe beyond the step)
  EXPECT_THROW(sample_erp_bicubic(cv::Mat(4, 8, CV_16UC1), 1, 1, &v), std::invalid_argument);
}

}  // namespace odgs
