// The low-pass dilation of the projected covariance (RenderOptions::dilation) and the
// helper that matches it across resolutions (perspective renders of an ERP-trained model).
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <array>
#include <cmath>
#include <numeric>
#include <stdexcept>

#include "odgs/capture/camera_model.h"
#include "odgs/splat/projection.h"
#include "odgs/splat/raster_engine.h"
#include "odgs/splat/rasterizer.h"

using namespace odgs;
using namespace odgs::splat;

namespace {

// One small Gaussian 2 m in front of the camera.
GaussianModel one_small_gaussian() {
  GaussianModel m;
  m.resize(1);
  m.mean = {0.0f, 0.0f, 2.0f};
  m.log_scale = {std::log(0.001f), std::log(0.001f), std::log(0.001f)};
  m.quat = {1, 0, 0, 0};
  m.opacity = {inverse_sigmoid(0.9f)};
  m.set_rgb(0, 1.0f, 1.0f, 1.0f);
  return m;
}

double total_alpha(const RenderOutput& out) { return std::accumulate(out.alpha.begin(), out.alpha.end(), 0.0); }

}  // namespace

TEST(RasterDilation, MatchedDilationScalesWithTheSquaredPixelRatio) {
  const Equirectangular erp(512, 256);
  const Pinhole persp(128, 128, 128, 128, 256, 256);
  const double erp_px_per_rad = 512 / (2 * M_PI);
  EXPECT_NEAR(matched_dilation(erp, persp), 0.3 * std::pow(128 / erp_px_per_rad, 2), 1e-5);
  EXPECT_NEAR(matched_dilation(erp, persp), 0.740, 1e-3);
  // Rendering at the same or a coarser angular resolution keeps the usual 0.3.
  EXPECT_FLOAT_EQ(matched_dilation(erp, erp), 0.3f);
  EXPECT_FLOAT_EQ(matched_dilation(erp, Equirectangular(256, 128)), 0.3f);
  EXPECT_FLOAT_EQ(matched_dilation(persp, Pinhole(32, 32, 32, 32, 64, 64), 0.5f), 0.5f);
  // Against a map's fitted pixel density: the same, and the base when it is unknown.
  EXPECT_NEAR(pixels_per_radian(erp), erp_px_per_rad, 1e-9);
  EXPECT_NEAR(pixels_per_radian(Pinhole(100, 64, 0, 0, 8, 8)), 80.0, 1e-9);  // sqrt(fx fy)
  EXPECT_FLOAT_EQ(matched_dilation(erp_px_per_rad, persp), matched_dilation(erp, persp));
  for (double unknown : {0.0, -1.0, std::nan("")}) EXPECT_FLOAT_EQ(matched_dilation(unknown, persp, 0.4f), 0.4f);
}

TEST(RasterDilation, LargerDilationWidensTheFootprintAndIsChecked) {
  const GaussianModel m = one_small_gaussian();
  const Pinhole cam(100, 100, 32, 32, 64, 64);
  auto raster = make_cpu_rasterizer();
  RenderOptions ro;
  ro.threads = 1;
  RenderOutput narrow, wide;
  raster->forward(m, cam, Pose(), ro, &narrow);
  ro.dilation = 2.0f;
  raster->forward(m, cam, Pose(), ro, &wide);
  // A sub-pixel Gaussian is all dilation: ~7x the variance gives a larger radius and more coverage.
  EXPECT_GT(wide.radius_px[0], narrow.radius_px[0]);
  EXPECT_GT(total_alpha(wide), 2.0 * total_alpha(narrow));
  ro.dilation = -1.0f;
  EXPECT_THROW(raster->forward(m, cam, Pose(), ro, &wide), std::invalid_argument);
}

// ---------------------------------------------------------------------------------------
// Reference (per-Gaussian) dilation: RenderOptions::ref_erp_width.
namespace {

// Sigma2D of a (nearly) point-like Gaussian at camera-frame `pos`, through a pinhole camera
// with identity pose whose reference ERP (width 512) has `up` in camera coordinates.
std::array<double, 3> point_cov2d(const Pinhole& pin, const Eigen::Vector3d& pos, const Eigen::Vector3d& up,
                                  double floor = 0.3) {
  auto cam = make_camera_params<double>(pin, Pose());
  cam.dilation = floor;
  cam.ref_erp_width = 512;
  cam.ref_dilation = 0.3;
  for (int i = 0; i < 3; ++i) cam.ref_up[i] = up[i];
  const double mean[3] = {pos.x(), pos.y(), pos.z()}, log_scale[3] = {-20, -20, -20}, quat[4] = {1, 0, 0, 0};
  raster::Projected<double> p;
  EXPECT_EQ(raster::project_gaussian(cam, mean, log_scale, quat, 0.1, &p), raster::ProjectStatus::kOk);
  return {p.cov2d[0], p.cov2d[1], p.cov2d[2]};
}

}  // namespace

TEST(RasterReferenceDilation, ViewCentreAtTheEquatorEqualsMatchedDilation) {
  const Pinhole pin(128, 128, 128, 128, 256, 256);
  const auto c = point_cov2d(pin, {0, 0, 2}, {0, -1, 0});
  const double expected = matched_dilation(Equirectangular(512, 256), pin);
  EXPECT_NEAR(c[0], expected, 1e-5);
  EXPECT_NEAR(c[2], expected, 1e-5);
  EXPECT_NEAR(c[1], 0.0, 1e-12);
}

TEST(RasterReferenceDilation, LatitudeNarrowsTheEastFilterByCosLat) {
  const Pinhole pin(128, 128, 128, 128, 256, 256);
  const double lat = 40 * M_PI / 180, sf2 = std::pow(128 * 2 * M_PI / 512, 2);
  // The view centre at latitude 40 deg: up = (0, -cos, sin) in camera coordinates.
  const auto c = point_cov2d(pin, {0, 0, 3}, {0, -std::cos(lat), std::sin(lat)});
  EXPECT_NEAR(c[0], 0.3 * sf2 * std::cos(lat) * std::cos(lat), 1e-6);  // east = image x
  EXPECT_NEAR(c[2], 0.3 * sf2, 1e-6);                                  // north = image -y
  EXPECT_NEAR(c[1], 0.0, 1e-9);
  // Near the pole the east filter falls under the floor and is clamped to it.
  const double high = 88 * M_PI / 180;
  const auto p = point_cov2d(pin, {0, 0, 3}, {0, -std::cos(high), std::sin(high)});
  EXPECT_NEAR(p[0], 0.3, 1e-9);
  EXPECT_NEAR(p[2], 0.3 * sf2, 1e-6);
  // A camera coarser than the reference gets the floor in both directions.
  const auto coarse = point_cov2d(Pinhole(20, 20, 16, 16, 32, 32), {0, 0, 3}, {0, -1, 0});
  EXPECT_NEAR(coarse[0], 0.3, 1e-12);
  EXPECT_NEAR(coarse[2], 0.3, 1e-12);
}

// Off the view centre the filter is the ERP arc covariance pushed through the pinhole
// projection; checked against finite differences of the projection of rotated bearings.
TEST(RasterReferenceDilation, OffCentreIsThePushForwardOfTheArcFilter) {
  const Pinhole pin(128, 128, 128, 128, 256, 256);
  const Eigen::Vector3d up = Eigen::Vector3d(0.1, -1.0, 0.2).normalized();
  const Eigen::Vector3d pos(1.3, -0.9, 2.0);  // near a corner of the 90-degree view
  const auto c = point_cov2d(pin, pos, up, 0.0);
  const Eigen::Vector3d b = pos.normalized();
  const Eigen::Vector3d e = up.cross(b).normalized(), n = b.cross(e);
  const double cos_lat = std::sqrt(1 - std::pow(b.dot(up), 2)), s = 2 * M_PI / 512;
  auto project = [&](const Eigen::Vector3d& d) {
    Eigen::Vector2d px;
    EXPECT_TRUE(pin.project(d, &px));
    return px;
  };
  const double h = 1e-6;
  Eigen::Matrix2d A;
  for (int k = 0; k < 2; ++k) {
    const Eigen::Vector3d axis = b.cross(k == 0 ? e : n);  // rotating b about this axis moves it along e / n
    const Eigen::Vector3d plus = Eigen::AngleAxisd(h, axis) * b, minus = Eigen::AngleAxisd(-h, axis) * b;
    A.col(k) = (project(plus) - project(minus)) / (2 * h);
  }
  const Eigen::Matrix2d arc = Eigen::Vector2d(0.3 * s * s * cos_lat * cos_lat, 0.3 * s * s).asDiagonal();
  const Eigen::Matrix2d expected = A * arc * A.transpose();
  EXPECT_NEAR(c[0], expected(0, 0), 1e-6 * expected(0, 0));
  EXPECT_NEAR(c[1], expected(0, 1), 1e-6 * expected(0, 0));
  EXPECT_NEAR(c[2], expected(1, 1), 1e-6 * expected(1, 1));
}

TEST(RasterReferenceDilation, ForwardOnlyAndIgnoredForErpCameras) {
  const GaussianModel m = one_small_gaussian();
  auto raster = make_cpu_rasterizer();
  RenderOptions ro;
  ro.threads = 1;
  RenderOutput plain, ref;
  const Equirectangular erp(64, 32);
  raster->forward(m, erp, Pose(), ro, &plain);
  ro.ref_erp_width = 32;
  raster->forward(m, erp, Pose(), ro, &ref);
  EXPECT_EQ(plain.rgb, ref.rgb);  // ERP renders use the scalar dilation
  raster->forward(m, Pinhole(100, 100, 32, 32, 64, 64), Pose(), ro, &ref);
  GaussianGradients g;
  ImageGradients ig;
  std::vector<float> d(64 * 64 * 3, 1.0f);
  ig.dL_drgb = d.data();
  EXPECT_THROW(raster->backward(m, ig, &g), std::logic_error);
  ro.ref_up_world = {0, 0, 0};
  EXPECT_THROW(raster->forward(m, Pinhole(100, 100, 32, 32, 64, 64), Pose(), ro, &ref), std::invalid_argument);
}
