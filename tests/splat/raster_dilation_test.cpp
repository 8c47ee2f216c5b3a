// The low-pass dilation of the projected covariance (RenderOptions::dilation) and the
// helper that matches it across resolutions (perspective renders of an ERP-trained model).
#include <gtest/gtest.h>

#include <cmath>
#include <numeric>
#include <stdexcept>

#include "odgs/capture/camera_model.h"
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
