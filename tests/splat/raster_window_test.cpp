// RenderOptions::window: the tiles inside the window render exactly as in the whole image
// (CPU and the CUDA backend's program), the rest is background with alpha 0, fewer Gaussian-
// pixel pairs are blended, ERP footprints that wrap over the seam are clipped right, and
// a window outside the image is refused. And the view through an ERP render reads only its
// window (erp_window_of_view): the same pixels as through the whole ERP render.
#include <gtest/gtest.h>

#include <cmath>
#include <string>

#include "odgs/capture/camera_model.h"
#include "odgs/splat/erp_view.h"
#include "odgs/splat/rasterizer.h"
#include "raster_test_util.h"

using namespace odgs;
using namespace odgs::splat;
namespace tu = odgs::splat::testing;

namespace {

// Every pixel of `part` equals `whole` inside the window's tiles and is background outside.
void expect_window_of(const RenderOutput& whole, const RenderOutput& part, const std::array<int, 4>& w,
                      const std::string& what) {
  ASSERT_EQ(part.width, whole.width);
  ASSERT_EQ(part.height, whole.height);
  const int tx0 = w[0] / kTileSize * kTileSize, tx1 = (w[2] + kTileSize - 1) / kTileSize * kTileSize;
  const int ty0 = w[1] / kTileSize * kTileSize, ty1 = (w[3] + kTileSize - 1) / kTileSize * kTileSize;
  int inside = 0;
  for (int y = 0; y < whole.height; ++y)
    for (int x = 0; x < whole.width; ++x) {
      const std::size_t k = static_cast<std::size_t>(y) * whole.width + x;
      const bool in = x >= tx0 && x < tx1 && y >= ty0 && y < ty1;
      inside += in;
      for (int c = 0; c < 3; ++c)
        ASSERT_EQ(part.rgb[3 * k + c], in ? whole.rgb[3 * k + c] : 0.0f) << what << " pixel " << x << "," << y;
      ASSERT_EQ(part.alpha[k], in ? whole.alpha[k] : 0.0f) << what << " pixel " << x << "," << y;
      ASSERT_EQ(part.depth[k], in ? whole.depth[k] : 0.0f) << what << " pixel " << x << "," << y;
    }
  ASSERT_GT(inside, 0);
}

}  // namespace

TEST(RasterWindow, TilesInsideRenderAsInTheWholeImageOnEveryBackend) {
  const Equirectangular erp(256, 128);
  const Pose base = tu::random_pose(5);
  tu::Params<float> p = tu::random_params<float>(300, 9, base, true, 1);
  // Footprints over the seam (lon = +-180 deg), one wide enough to wrap into both ends.
  for (int i = 0; i < 6; ++i)
    tu::place(&p, i, base, (i % 2 ? 1 : -1) * (3.14159 - 0.02 * i), 0.1 * (i - 3), 1.5 + 0.07 * i);
  p.log_scale[0] = p.log_scale[1] = p.log_scale[2] = std::log(0.6f);
  // Large ones anywhere (some just outside a window, reaching into it): the window's early
  // cull must keep every Gaussian that touches it.
  for (int i = 6; i < 60; ++i) p.log_scale[3 * i + (i % 3)] = std::log(0.1f + 0.01f * (i % 20));
  const GaussianModel model = p.to_model();
  for (const char* backend : {"cpu", "cuda-emulated"}) {
    auto rast = make_rasterizer(backend);
    RenderOptions opt;
    opt.threads = 2;
    RenderOutput whole;
    rast->forward(model, erp, base, opt, &whole);
    // Inside, off the tile grid; at the left edge (wrapped footprints' second piece); at the right.
    for (const std::array<int, 4>& w : {std::array<int, 4>{70, 20, 180, 101}, std::array<int, 4>{0, 0, 40, 128},
                                        std::array<int, 4>{200, 30, 256, 60}}) {
      opt.window = w;
      RenderOutput part;
      rast->forward(model, erp, base, opt, &part);
      const std::string what = std::string(backend) + " window " + std::to_string(w[0]) + "," + std::to_string(w[1]) +
                               "," + std::to_string(w[2]) + "," + std::to_string(w[3]);
      expect_window_of(whole, part, w, what);
      EXPECT_LT(part.stats.pairs_evaluated, whole.stats.pairs_evaluated) << what;
      EXPECT_LT(part.stats.visible, whole.stats.visible) << what;
    }
  }
  // A pinhole camera too (no wrap).
  const Pinhole pin(120, 120, 100, 80, 200, 160);
  tu::Params<float> q = tu::random_params<float>(200, 3, base, false, 0);
  const GaussianModel front = q.to_model();
  auto rast = make_cpu_rasterizer();
  RenderOptions opt;
  RenderOutput whole, part;
  rast->forward(front, pin, base, opt, &whole);
  opt.window = {50, 40, 150, 120};
  rast->forward(front, pin, base, opt, &part);
  expect_window_of(whole, part, opt.window, "pinhole");
}

TEST(RasterWindow, WindowsOutsideTheImageOrEmptyAreRefused) {
  const Equirectangular erp(64, 32);
  GaussianModel m = tu::random_params<float>(4, 1, Pose(), true, 0).to_model();
  auto rast = make_cpu_rasterizer();
  RenderOutput out;
  for (const std::array<int, 4>& w : {std::array<int, 4>{0, 0, 65, 32}, std::array<int, 4>{0, 0, 64, 33},
                                      std::array<int, 4>{10, 5, 10, 9}, std::array<int, 4>{-1, 0, 8, 8}}) {
    RenderOptions opt;
    opt.window = w;
    EXPECT_THROW(rast->forward(m, erp, Pose(), opt, &out), std::invalid_argument) << w[0] << "," << w[2] << "," << w[3];
  }
  RenderOptions whole;
  whole.window = {0, 0, 64, 32};  // the whole image, spelled out
  EXPECT_NO_THROW(rast->forward(m, erp, Pose(), whole, &out));
}

// The view through its window of the ERP is the view through the whole ERP render, exactly,
// and the window is a fraction of the ERP (a 90-degree view: about an eighth).
TEST(RasterWindow, AViewThroughItsErpWindowIsTheViewThroughTheWholeErp) {
  const Pose base = tu::random_pose(8);
  const GaussianModel model = tu::random_params<float>(400, 12, base, true, 1).to_model();
  auto rast = make_cpu_rasterizer();
  for (const Pinhole& view : {Pinhole(32, 32, 32, 32, 64, 64), Pinhole(40, 30, 10, 50, 80, 60),
                              Pinhole(12, 12, 40, 30, 80, 60)}) {  // 90 deg; off-centre; 146 deg across
    const Equirectangular erp = via_erp_camera(view, 2.0);
    const std::array<int, 4> w = erp_window_of_view(erp, view);
    RenderOptions opt;  // the filter in the view's pixels (the model does not say what it was fitted at)
    RenderOptions whole = opt;
    whole.dilation = matched_dilation(pixels_per_radian(view), erp, opt.dilation);
    RenderOutput whole_erp;
    rast->forward(model, erp, base, whole, &whole_erp);
    const RenderOutput expected = erp_render_to_pinhole(whole_erp, view);
    RenderOutput got;
    render_pinhole_via_erp(*rast, model, view, base, 2.0, opt, &got);
    ASSERT_EQ(got.rgb, expected.rgb) << view.describe();
    ASSERT_EQ(got.alpha, expected.alpha) << view.describe();
    ASSERT_EQ(got.depth, expected.depth) << view.describe();
    const double share = double(w[2] - w[0]) * (w[3] - w[1]) / (double(erp.width()) * erp.height());
    std::printf("[ window   ] %s: ERP %d x %d, window %d..%d x %d..%d (%.1f %% of its pixels)\n", view.describe().c_str(),
                erp.width(), erp.height(), w[0], w[2], w[1], w[3], 100 * share);
    if (view.fx() == 32) {
      EXPECT_LT(share, 0.16);  // 90 x 90 deg of 360 x 180, plus margins
    }
  }
}
