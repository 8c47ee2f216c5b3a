// Initialisation (k-NN scales) and densification / pruning bookkeeping.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "odgs/splat/densify.h"
#include "odgs/splat/init.h"

using namespace odgs::splat;

namespace {

// A grid of points 0.1 m apart: every point's 3 nearest neighbours are at 0.1 m (interior).
PointCloud grid(int n) {
  PointCloud pc;
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j) {
      pc.xyz.emplace_back(0.1f * i, 0.1f * j, 0.0f);
      pc.rgb.emplace_back(0.2f, 0.4f, 0.6f);
    }
  return pc;
}

// Fakes one visible view where Gaussian i gets screen-space gradient g[i] (NDC units).
void feed(DensifyStats* stats, const std::vector<float>& g, const DensifyOptions& o, float latitude = 0.0f) {
  const std::size_t n = g.size();
  RenderOutput r;
  r.width = 200, r.height = 100;
  r.visible.assign(n, 1);
  r.radius_px.assign(n, 5.0f);
  r.radius_sphere_px.assign(n, 5.0f);
  r.latitude.assign(n, latitude);
  GaussianGradients gr;
  gr.mean2d_px.assign(2 * n, 0.0f);
  for (std::size_t i = 0; i < n; ++i) gr.mean2d_px[2 * i] = g[i] / (0.5f * r.width);
  stats->accumulate(r, gr, true, 0.1f, o);
}

// A 3x3 grid of Gaussians with fresh optimiser moments and densification statistics.
struct GridState {
  GaussianModel m = init_from_points(grid(3), InitOptions{});
  AdamOptimizer adam;
  DensifyStats stats;
  GridState() {
    adam.reset(m.size());
    stats.reset(m.size());
  }
};

}  // namespace

TEST(TrainInit, KnnScalesColoursAndOpacity) {
  const GaussianModel m = init_from_points(grid(6), InitOptions{});
  ASSERT_EQ(m.size(), 36u);
  EXPECT_TRUE(m.consistent());
  const std::size_t interior = 2 * 6 + 2;
  EXPECT_NEAR(std::exp(m.log_scale[interior * 3]), 0.1f, 1e-4);
  EXPECT_NEAR(sigmoid(m.opacity[0]), 0.1f, 1e-5);
  EXPECT_NEAR(sh_dc_to_rgb(m.sh[interior * kShFloats + 2]), 0.6f, 1e-5);
  EXPECT_EQ(m.quat[4], 1.0f);
  EXPECT_EQ(m.quat[5], 0.0f);
  // Random init stays inside its box and is deterministic.
  const Eigen::AlignedBox3f box(Eigen::Vector3f(-1, -2, -3), Eigen::Vector3f(1, 2, 3));
  const PointCloud a = random_points(box, 100, 7), b = random_points(box, 100, 7);
  for (const auto& p : a.xyz) EXPECT_TRUE(box.contains(p));
  EXPECT_EQ(a.xyz[50], b.xyz[50]);
}

TEST(TrainDensify, LatitudeAwareThreshold) {
  DensifyOptions o;
  EXPECT_FLOAT_EQ(latitude_threshold(0.0f, o), 1e-4f);
  EXPECT_NEAR(latitude_threshold(static_cast<float>(M_PI / 2), o), 2e-4f, 1e-9);
  EXPECT_NEAR(latitude_threshold(static_cast<float>(M_PI / 3), o), 1.5e-4f, 1e-9);
}

TEST(TrainDensify, CloneSplitPruneKeepBuffersAndMomentsConsistent) {
  GaussianModel m = init_from_points(grid(4), InitOptions{});  // 16 Gaussians, scale 0.1
  m.log_scale[3 * 3 + 0] = std::log(2.0f);                       // Gaussian 3 is big -> split
  m.opacity[5] = inverse_sigmoid(0.001f);                        // Gaussian 5 is transparent -> pruned
  AdamOptimizer adam;
  adam.reset(m.size());
  for (std::size_t i = 0; i < m.size(); ++i) adam.exp_avg(Param::kOpacity)[i] = static_cast<float>(i);
  DensifyStats stats;
  stats.reset(m.size());
  DensifyOptions o;
  std::vector<float> g(m.size(), 1e-5f);
  g[1] = 5e-4f;  // small + strong gradient -> clone
  g[3] = 5e-4f;  // big + strong gradient -> split
  feed(&stats, g, o);
  std::mt19937_64 rng(1);
  const DensifyResult r = densify_and_prune(&m, &adam, &stats, o, /*extent=*/20.0f, false, &rng);
  EXPECT_EQ(r.cloned, 1u);
  EXPECT_EQ(r.split, 1u);
  EXPECT_EQ(r.pruned, 1u);
  EXPECT_EQ(m.size(), 16u + 1 + 2 - 1 - 1);
  EXPECT_TRUE(m.consistent());
  EXPECT_TRUE(adam.consistent_with(m));
  EXPECT_EQ(stats.size(), m.size());
  // Survivors keep their moments in order (0 1 2 4 6 ...), new Gaussians start at zero.
  EXPECT_EQ(adam.exp_avg(Param::kOpacity)[2], 2.0f);
  EXPECT_EQ(adam.exp_avg(Param::kOpacity)[3], 4.0f);
  EXPECT_EQ(adam.exp_avg(Param::kOpacity)[4], 6.0f);
  for (std::size_t i = 14; i < m.size(); ++i) EXPECT_EQ(adam.exp_avg(Param::kOpacity)[i], 0.0f);
  // The split children are shrunk by 1 / (0.8 * 2).
  EXPECT_NEAR(std::exp(m.log_scale[15 * 3]), 2.0f / 1.6f, 1e-4);
  for (float d : stats.denom) EXPECT_EQ(d, 0.0f);  // statistics restart
}

TEST(TrainDensify, PolesNeedLargerGradientsAndBudgetCapsGrowth) {
  DensifyOptions o;
  GridState st;
  auto& [m, adam, stats] = st;
  std::vector<float> g(m.size(), 1.5e-4f);
  feed(&stats, g, o, static_cast<float>(M_PI / 2 * 0.95));  // near the pole: tau ~ 2e-4
  std::mt19937_64 rng(1);
  EXPECT_EQ(densify_and_prune(&m, &adam, &stats, o, 20.0f, false, &rng).cloned, 0u);
  feed(&stats, g, o, 0.0f);  // equator: tau = 1e-4
  o.max_gaussians = 12;
  const DensifyResult r = densify_and_prune(&m, &adam, &stats, o, 20.0f, false, &rng);
  EXPECT_EQ(r.cloned, 3u);
  EXPECT_EQ(r.skipped_budget, 6u);
  EXPECT_EQ(m.size(), 12u);
  EXPECT_TRUE(adam.consistent_with(m));
}

TEST(TrainDensify, BigPruningAndOpacityReset) {
  DensifyOptions o;
  o.max_world_size = 0.1f;  // 3DGS's value (off by default)
  o.screen_split = false;   // 3DGS's screen-size prune
  GaussianModel m = init_from_points(grid(3), InitOptions{});
  m.log_scale[4 * 3 + 1] = std::log(5.0f);  // world size 5 m > 0.1 * 20 m
  AdamOptimizer adam;
  adam.reset(m.size());
  DensifyStats stats;
  stats.reset(m.size());
  stats.max_radius[7] = 50.0f;  // screen radius above 20 px
  std::mt19937_64 rng(1);
  EXPECT_EQ(densify_and_prune(&m, &adam, &stats, o, 20.0f, false, &rng).pruned, 0u);
  stats.max_radius[7] = 50.0f;
  EXPECT_EQ(densify_and_prune(&m, &adam, &stats, o, 20.0f, true, &rng).pruned, 2u);
  EXPECT_EQ(m.size(), 7u);
  m.opacity[0] = inverse_sigmoid(0.9f);
  adam.exp_avg(Param::kOpacity)[0] = 3.0f;
  reset_opacity(&m, &adam, 0.01f);
  EXPECT_NEAR(sigmoid(m.opacity[0]), 0.01f, 1e-6);
  EXPECT_EQ(adam.exp_avg(Param::kOpacity)[0], 0.0f);
}

// The prune's radius is the one on the view sphere: a floor Gaussian below the camera that is
// 50 px wide in ERP u but 5 px on the sphere (sec(lat) stretch) stays.
TEST(TrainDensify, ScreenSizePruneMeasuresOnTheSphere) {
  DensifyOptions o;
  o.screen_split = false;  // the prune (the split reads the same radius)
  GridState st;
  auto& [m, adam, stats] = st;
  RenderOutput r;
  r.width = 200, r.height = 100;
  r.visible.assign(m.size(), 1);
  r.radius_px.assign(m.size(), 50.0f);  // above max_screen_radius in ERP pixels
  r.radius_sphere_px.assign(m.size(), 5.0f);
  r.radius_sphere_px[4] = 30.0f;  // truly large: pruned
  r.latitude.assign(m.size(), -1.4f);
  GaussianGradients gr;
  gr.mean2d_px.assign(2 * m.size(), 0.0f);
  stats.accumulate(r, gr, true, 0.1f, o);
  std::mt19937_64 rng(1);
  EXPECT_EQ(densify_and_prune(&m, &adam, &stats, o, 20.0f, true, &rng).pruned, 1u);
  EXPECT_EQ(m.size(), 8u);
}

// Under a budget the screen-size prune is off unless screen_rule_with_budget; the world-size
// and opacity prunes stay on either way.
TEST(TrainDensify, ScreenSizePruneOnlyWithoutABudgetUnlessAsked) {
  for (const bool with_budget_flag : {false, true}) {
    DensifyOptions o;
    o.max_gaussians = 100;  // a budget the 9 Gaussians are far below
    o.screen_split = false;
    o.screen_rule_with_budget = with_budget_flag;
    GridState st;
    auto& [m, adam, stats] = st;
    m.opacity[2] = inverse_sigmoid(0.001f);  // below min_opacity: pruned in both cases
    stats.max_radius[7] = 50.0f;  // above max_screen_radius (20 px)
    std::mt19937_64 rng(1);
    EXPECT_EQ(densify_and_prune(&m, &adam, &stats, o, 20.0f, true, &rng).pruned, with_budget_flag ? 2u : 1u);
  }
}

// With screen_split, a Gaussian above max_screen_radius is split (not pruned) once prune_big,
// under a budget (with screen_rule_with_budget) ahead of a gradient candidate when the room
// holds one split only; a clone-sized one with the same radius is left alone; without
// prune_big, or under a budget without screen_rule_with_budget, nothing happens.
TEST(TrainDensify, ScreenLargeGaussiansAreSplitWhenAsked) {
  const std::pair<bool, bool> split_and_rule[] = {{false, false}, {true, false}, {true, true}};
  for (const auto& [split_flag, rule_with_budget] : split_and_rule)
    for (const bool prune_big : {false, true}) {
      DensifyOptions o;
      o.max_gaussians = 10;  // room for one split (net +1)
      o.screen_split = split_flag;
      o.screen_rule_with_budget = rule_with_budget;
      GridState st;
      auto& [m, adam, stats] = st;
      m.log_scale[7 * 3] = std::log(2.0f);  // > percent_dense x extent (0.2 m): would split
      m.log_scale[1 * 3] = std::log(2.0f);  // a gradient split candidate of the same size
      std::vector<float> g(m.size(), 0.0f);
      g[1] = 5e-4f;
      feed(&stats, g, o);
      stats.max_radius[7] = 50.0f;  // above max_screen_radius (20 px), no gradient
      stats.max_radius[0] = 50.0f;  // as large on screen, but of clone size (k-NN scale 0.115 m)
      const float clone_sized = m.log_scale[0];
      std::mt19937_64 rng(1);
      const DensifyResult r = densify_and_prune(&m, &adam, &stats, o, 20.0f, prune_big, &rng);
      const bool active = split_flag && rule_with_budget && prune_big;
      SCOPED_TRACE(testing::Message() << "split " << split_flag << ", with budget " << rule_with_budget << ", prune_big "
                                      << prune_big);
      EXPECT_EQ(r.screen_large, active ? 1u : 0u);
      EXPECT_EQ(r.split, 1u);
      EXPECT_EQ(r.pruned, 0u) << "never the screen-size prune under a budget";
      EXPECT_EQ(r.skipped_budget, active ? 1u : 0u) << "the gradient candidate waits when the large one goes first";
      EXPECT_EQ(m.size(), 10u);
      EXPECT_TRUE(adam.consistent_with(m));
      // Which one was split: the one left keeps its 2 m scale at its own place.
      std::vector<float> kept_at_x;  // x of the unsplit 2 m Gaussians (grid x: 0 for #1, 0.2 m for #7)
      for (std::size_t i = 0; i < m.size(); ++i)
        if (std::abs(std::exp(m.log_scale[i * 3]) - 2.0f) < 1e-4f) kept_at_x.push_back(m.mean[i * 3]);
      ASSERT_EQ(kept_at_x.size(), 1u);
      EXPECT_NEAR(kept_at_x[0], active ? 0.0f : 0.2f, 1e-6f) << (active ? "#7 split first" : "#1 split (gradient)");
      EXPECT_EQ(m.log_scale[0], clone_sized) << "the clone-sized one is left as it was (#0 keeps its place)";
    }
}

TEST(TrainDensify, NoDensificationWhereTheErrorIsExplained) {
  DensifyOptions o;
  o.explained_l1 = 0.2f;  // the fed views have L1 0.1: already explained
  GridState st;
  auto& [m, adam, stats] = st;
  feed(&stats, std::vector<float>(m.size(), 5e-4f), o);
  std::mt19937_64 rng(1);
  DensifyResult r = densify_and_prune(&m, &adam, &stats, o, 20.0f, false, &rng);
  EXPECT_EQ(r.cloned + r.split, 0u);
  EXPECT_EQ(r.skipped_explained, 9u);
  o.explained_l1 = 0.05f;
  feed(&stats, std::vector<float>(m.size(), 5e-4f), o);
  r = densify_and_prune(&m, &adam, &stats, o, 20.0f, false, &rng);
  EXPECT_EQ(r.cloned, 9u);
}

namespace {

// At the budget (split_by_exchange): a large, opaque split candidate left out by the budget
// replaces the least opaque Gaussian that is no candidate, never a more opaque one, and the
// count stays at the budget.
TEST(TrainDensify, SplitAtTheBudgetReplacesALessOpaqueGaussian) {
  for (const bool exchange : {false, true}) {
    DensifyOptions o;
    o.max_gaussians = 9;  // the grid's count: no room
    o.split_by_exchange = exchange;
    GridState st;
    auto& [m, adam, stats] = st;
    for (std::size_t i = 0; i < m.size(); ++i) m.opacity[i] = inverse_sigmoid(0.5f);
    m.opacity[3] = inverse_sigmoid(0.05f);  // the least opaque: the one to give way
    m.opacity[6] = inverse_sigmoid(0.1f);
    m.opacity[4] = inverse_sigmoid(0.9f);   // the split parent
    m.log_scale[4 * 3] = std::log(2.0f);    // > percent_dense x extent (0.2 m): a split
    m.opacity[5] = inverse_sigmoid(0.02f);  // a second split candidate, less opaque than every other
    m.log_scale[5 * 3] = std::log(2.0f);
    std::vector<float> g(m.size(), 0.0f);
    g[4] = g[5] = 5e-4f;  // both above the threshold, no room for either
    feed(&stats, g, o);
    std::mt19937_64 rng(1);
    const DensifyResult r = densify_and_prune(&m, &adam, &stats, o, 20.0f, false, &rng);
    EXPECT_EQ(m.size(), 9u);
    EXPECT_TRUE(adam.consistent_with(m));
    EXPECT_EQ(r.exchanged, exchange ? 1u : 0u);
    EXPECT_EQ(r.split, exchange ? 1u : 0u);
    EXPECT_EQ(r.skipped_budget, exchange ? 1u : 2u);
    std::vector<float> alphas;
    for (std::size_t i = 0; i < m.size(); ++i) alphas.push_back(sigmoid(m.opacity[i]));
    auto count_near = [&](float a) {
      return std::count_if(alphas.begin(), alphas.end(), [a](float x) { return std::abs(x - a) < 1e-4f; });
    };
    EXPECT_EQ(count_near(0.05f), exchange ? 0 : 1) << "the least opaque non-candidate gives way";
    EXPECT_EQ(count_near(0.1f), 1) << "only one";
    EXPECT_EQ(count_near(0.02f), 1) << "the weak split candidate does not split (nothing less opaque to replace)";
    EXPECT_EQ(count_near(0.9f), exchange ? 2 : 1) << "the parent's two children";
  }
}

}  // namespace
