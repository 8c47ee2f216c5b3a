// The screen-size rule's error gate (DensifyOptions::screen_error_ratio): the pixel error
// table's box means, which Gaussians a view counts as large, and what the rule then splits.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "odgs/capture/camera_model.h"
#include "odgs/splat/densify.h"
#include "odgs/splat/init.h"
#include "odgs/splat/pixel_error_table.h"

using namespace odgs;
using namespace odgs::splat;

namespace {

// Mean error of the box by visiting its pixels (the definition in pixel_error_table.h).
double brute_box_mean(const std::vector<double>& e, int w, int h, double u, double v, double half, bool wrap) {
  const long long x0 = static_cast<long long>(std::floor(u - half)), x1 = static_cast<long long>(std::floor(u + half));
  const int y0 = std::max(0, static_cast<int>(std::floor(v - half))), y1 = std::min(h - 1, static_cast<int>(std::floor(v + half)));
  double sum = 0.0;
  long long n = 0;
  for (int y = y0; y <= y1; ++y) {
    if (wrap && x1 - x0 + 1 >= w) {
      for (int x = 0; x < w; ++x) sum += e[y * w + x], ++n;
      continue;
    }
    for (long long x = x0; x <= x1; ++x) {
      long long xx = x;
      if (wrap) xx = ((x % w) + w) % w;
      else if (x < 0 || x >= w) continue;
      sum += e[y * w + xx], ++n;
    }
  }
  return n ? sum / static_cast<double>(n) : 0.0;
}

}  // namespace

TEST(PixelErrorTable, BoxMeansMatchTheirPixels) {
  const int w = 37, h = 19;
  std::mt19937 rng(3);
  std::uniform_real_distribution<float> unit(0.0f, 1.0f);
  std::vector<float> render(w * h * 3), target(w * h * 3);
  for (auto& x : render) x = unit(rng);
  for (auto& x : target) x = unit(rng);
  std::vector<double> e(w * h);
  for (int p = 0; p < w * h; ++p)
    e[p] = (std::fabs(render[3 * p] - target[3 * p]) + std::fabs(render[3 * p + 1] - target[3 * p + 1]) +
            std::fabs(render[3 * p + 2] - target[3 * p + 2])) / 3.0;
  PixelErrorTable t;
  t.build(render.data(), target.data(), w, h);
  double mean = 0.0;
  for (const double x : e) mean += x;
  EXPECT_NEAR(t.view_mean(), mean / (w * h), 1e-12);
  std::uniform_real_distribution<double> pos(-45.0, 80.0), half(0.0, 25.0);
  for (int k = 0; k < 2000; ++k) {
    const double u = pos(rng), v = pos(rng) * 0.4, r = k % 10 == 0 ? 0.0 : half(rng);
    for (const bool wrap : {false, true})
      ASSERT_NEAR(t.box_mean(u, v, r, wrap), brute_box_mean(e, w, h, u, v, r, wrap), 1e-9)
          << "u " << u << " v " << v << " half " << r << " wrap " << wrap;
  }
  // Across the seam: columns 35, 36, 0, 1 of rows 4..7.
  double seam = 0.0;
  for (int y = 4; y <= 7; ++y)
    for (const int x : {35, 36, 0, 1}) seam += e[y * w + x] / 16.0;
  EXPECT_NEAR(t.box_mean(36.5, 5.5, 1.5, true), seam, 1e-12);
  EXPECT_THROW(t.build(render.data(), target.data(), 0, h), std::invalid_argument);
}

// Three Gaussians 2 m from an ERP camera: #0 large over the only pixels the map gets wrong,
// #1 as large over pixels it explains, #2 small there. Only #1 is not counted as large; with
// ratio 0 every view counts (3DGS). A box across the longitude seam reads both edges.
TEST(ScreenErrorGate, ALargeGaussianCountsOnlyOverPoorlyExplainedPixels) {
  const Equirectangular camera(64, 32);
  const int w = 64, h = 32;
  std::vector<float> target(w * h * 3, 0.5f), render = target;
  for (int y = 12; y < 20; ++y)  // wrong pixels: columns 60..63 and 0..3 (across the seam), rows 12..19
    for (int x : {60, 61, 62, 63, 0, 1, 2, 3})
      for (int c = 0; c < 3; ++c) render[(y * w + x) * 3 + c] = 0.9f;
  PixelErrorTable errors;
  errors.build(render.data(), target.data(), w, h);
  GaussianModel m;
  m.resize(3);
  const Eigen::Vector2d at[3] = {{0.2, 16.0}, {32.0, 16.0}, {32.0, 16.0}};  // #0 right at the seam
  for (int i = 0; i < 3; ++i) {
    const Eigen::Vector3d p = 2.0 * camera.unproject(at[i]);
    for (int a = 0; a < 3; ++a) m.mean[3 * i + a] = static_cast<float>(p[a]);
  }
  RenderOutput r;
  r.width = w, r.height = h;
  r.radius_px = {6.0f, 6.0f, 3.0f};
  r.radius_sphere_px = {6.0f, 6.0f, 3.0f};
  const float radius = 4.0f;  // the rule's radius: #0 and #1 are above it
  EXPECT_EQ(screen_radius_counts(r, errors, m, camera, Pose(), 1.0f, radius), (std::vector<std::uint8_t>{1, 0, 1}));
  EXPECT_EQ(screen_radius_counts(r, errors, m, camera, Pose(), 0.0f, radius), (std::vector<std::uint8_t>{1, 1, 1}));
  // Moving the camera 2 m along the first Gaussian's direction puts it behind: ERP still
  // projects it, now at the opposite longitude, over explained pixels.
  const Pose moved(Eigen::Quaterniond::Identity(), Eigen::Vector3d(m.mean[0], m.mean[1], m.mean[2]) * 2.0);
  EXPECT_EQ(screen_radius_counts(r, errors, m, camera, moved, 1.0f, radius)[0], 0);
  RenderOutput bad = r;
  bad.radius_px.pop_back();
  EXPECT_THROW(screen_radius_counts(bad, errors, m, camera, Pose(), 1.0f, radius), std::invalid_argument);
}

// What the statistics keep: a view that does not count a Gaussian leaves its max radius, so
// the screen-size rule splits the large Gaussian over wrong pixels and not the other.
TEST(ScreenErrorGate, TheRuleSplitsOnlyWhatTheGateCounts) {
  PointCloud pc;
  for (int i = 0; i < 3; ++i) pc.xyz.emplace_back(0.1f * i, 0.0f, 0.0f), pc.rgb.emplace_back(0.5f, 0.5f, 0.5f);
  GaussianModel m = init_from_points(pc, InitOptions{});
  for (int i = 0; i < 3; ++i) m.log_scale[i * 3] = std::log(2.0f);  // split size
  AdamOptimizer adam;
  adam.reset(m.size());
  DensifyStats stats;
  stats.reset(m.size());
  DensifyOptions o;
  RenderOutput r;
  r.width = 200, r.height = 100;
  r.visible.assign(3, 1);
  r.radius_px.assign(3, 50.0f);
  r.radius_sphere_px.assign(3, 50.0f);  // all above max_screen_radius (20 px)
  r.latitude.assign(3, 0.0f);
  GaussianGradients g;
  g.mean2d_px.assign(6, 0.0f);
  const std::vector<std::uint8_t> counts = {1, 0, 1};
  stats.accumulate(r, g, true, 0.1f, o, &counts);
  EXPECT_EQ(stats.max_radius, (std::vector<float>{50.0f, 0.0f, 50.0f}));
  EXPECT_EQ(stats.denom, (std::vector<float>{1.0f, 1.0f, 1.0f})) << "visibility is still counted";
  std::mt19937_64 rng(1);
  const DensifyResult res = densify_and_prune(&m, &adam, &stats, o, 20.0f, true, &rng);
  EXPECT_EQ(res.screen_large, 2u);
  EXPECT_EQ(res.split, 2u);
  EXPECT_EQ(m.size(), 5u);
  const std::vector<std::uint8_t> wrong_size = {1, 0};
  EXPECT_THROW(stats.accumulate(r, g, true, 0.1f, o, &wrong_size), std::invalid_argument);
}

// The run's totals (metrics.json "densify") add every field of every round.
TEST(DensifyResult, TotalsAddEveryField) {
  DensifyResult a, b;
  a.cloned = 1, a.split = 2, a.pruned = 3, a.skipped_explained = 4, a.skipped_budget = 5, a.exchanged = 6, a.screen_large = 7;
  b.cloned = 10, b.split = 20, b.pruned = 30, b.skipped_explained = 40, b.skipped_budget = 50, b.exchanged = 60,
  b.screen_large = 70;
  a += b;
  a += b;
  EXPECT_EQ(a.cloned, 21u);
  EXPECT_EQ(a.split, 42u);
  EXPECT_EQ(a.pruned, 63u);
  EXPECT_EQ(a.skipped_explained, 84u);
  EXPECT_EQ(a.skipped_budget, 105u);
  EXPECT_EQ(a.exchanged, 126u);
  EXPECT_EQ(a.screen_large, 147u);
}
