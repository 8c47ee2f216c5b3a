// Sparse range supervision (LossOptions::depth_weight): the samples' pixels, the loss and
// its gradients against finite differences, and its effect through the Trainer (it moves
// the rendered range toward the samples; with weight 0 nothing changes).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>

#include "odgs/capture/camera_model.h"
#include "odgs/capture/error.h"
#include "odgs/splat/init.h"
#include "odgs/splat/loss.h"
#include "odgs/splat/trainer.h"
#include "shell_scene.h"

using namespace odgs::splat;
using odgs::splat::testing::shell_trainer;
using odgs::splat::testing::shell_view;
using odgs::splat::testing::sphere_directions;

namespace {

LossOptions depth_options(float weight) {
  LossOptions o;
  o.depth_weight = weight;
  o.depth_min_alpha = 0.5f;
  return o;
}

}  // namespace

TEST(DepthLoss, SamplesAreThePixelsThePointsProjectInto) {
  const odgs::Equirectangular erp(64, 32);
  const float nan = std::nanf("");
  const std::vector<Eigen::Vector3f> pts = {
      {0, 0, 2},        // forward: the ERP centre, pixel (32, 16)
      {3, 0, 0},        // right: u = 3W/4 = 48
      {0, 0, 0.1f},     // closer than min_range: left out
      {nan, 0, 1},      // not finite: left out
  };
  const std::vector<DepthSample> s = depth_samples(erp, pts, 0.2f);
  ASSERT_EQ(s.size(), 2u);
  EXPECT_EQ(s[0].pixel, 16 * 64 + 32);
  EXPECT_FLOAT_EQ(s[0].range, 2.0f);
  EXPECT_EQ(s[1].pixel, 16 * 64 + 48);
  EXPECT_FLOAT_EQ(s[1].range, 3.0f);
}

TEST(DepthLoss, GradientsMatchFiniteDifferences) {
  const std::size_t np = 50;
  std::mt19937 rng(3);
  std::uniform_real_distribution<float> U(0.0f, 1.0f);
  std::vector<float> D(np), A(np);
  for (std::size_t p = 0; p < np; ++p) {
    A[p] = 0.55f + 0.44f * U(rng);
    D[p] = A[p] * (1.0f + 4.0f * U(rng));
  }
  std::vector<DepthSample> s;
  for (int k = 0; k < 20; ++k) s.push_back({static_cast<std::int32_t>(k * 2), 1.0f + 4.0f * U(rng)});
  s.push_back({7, 2.0f});  // two samples in one pixel: their gradients add
  s.push_back({7, 3.0f});
  const LossOptions o = depth_options(0.3f);
  std::vector<float> gD(np, 0.0f), gA(np, 0.0f);
  const DepthLossValue v = sparse_depth_loss(s, D.data(), A.data(), np, o, gD.data(), gA.data());
  ASSERT_EQ(v.used, s.size());
  EXPECT_NEAR(v.loss, 0.3 * v.mean_rel_error, 1e-7);
  std::vector<float> dummy(np);
  auto loss_at = [&](const std::vector<float>& d, const std::vector<float>& a) {
    std::vector<float> g1(np, 0.0f), g2(np, 0.0f);
    return sparse_depth_loss(s, d.data(), a.data(), np, o, g1.data(), g2.data()).loss;
  };
  const float h = 1e-3f;
  for (std::size_t p = 0; p < np; ++p) {
    std::vector<float> dp = D, dm = D, ap = A, am = A;
    dp[p] += h, dm[p] -= h, ap[p] += h, am[p] -= h;
    const double fd_D = (loss_at(dp, A) - loss_at(dm, A)) / (2.0 * h);
    const double fd_A = (loss_at(D, ap) - loss_at(D, am)) / (2.0 * h);
    EXPECT_NEAR(gD[p], fd_D, 2e-3 * std::max(1.0, std::abs(fd_D))) << "pixel " << p;
    EXPECT_NEAR(gA[p], fd_A, 2e-3 * std::max(1.0, std::abs(fd_A))) << "pixel " << p;
  }
}

// The per-layer form: gradients against finite differences (D, M2, A as independent
// channels, as the rasterizer's backward takes them), and its value on hand-made rays.
TEST(DepthLoss, PerLayerGradientsMatchFiniteDifferences) {
  const std::size_t np = 40;
  std::mt19937 rng(5);
  std::uniform_real_distribution<float> U(0.0f, 1.0f);
  std::vector<float> D(np), M2(np), A(np);
  for (std::size_t p = 0; p < np; ++p) {
    A[p] = 0.55f + 0.44f * U(rng);
    // two layers at ranges a < b with weights splitting A: M2 >= D^2 / A always
    const float a = 1.0f + 2.0f * U(rng), b = a + 2.0f * U(rng), wa = A[p] * U(rng);
    D[p] = wa * a + (A[p] - wa) * b;
    M2[p] = wa * a * a + (A[p] - wa) * b * b;
  }
  std::vector<DepthSample> s;
  for (int k = 0; k < 18; ++k) s.push_back({static_cast<std::int32_t>(k * 2), 1.0f + 4.0f * U(rng)});
  s.push_back({7, 2.0f});
  s.push_back({7, 3.0f});
  LossOptions o = depth_options(0.7f);
  o.depth_per_layer = true;
  std::vector<float> gD(np, 0.0f), gM(np, 0.0f), gA(np, 0.0f);
  const DepthLossValue v = sparse_layer_depth_loss(s, D.data(), M2.data(), A.data(), np, o, gD.data(), gM.data(), gA.data());
  ASSERT_EQ(v.used, s.size());
  auto loss_at = [&](const std::vector<float>& d, const std::vector<float>& m, const std::vector<float>& a) {
    std::vector<float> g1(np, 0.0f), g2(np, 0.0f), g3(np, 0.0f);
    return sparse_layer_depth_loss(s, d.data(), m.data(), a.data(), np, o, g1.data(), g2.data(), g3.data()).loss;
  };
  const float h = 1e-3f;
  for (std::size_t p = 0; p < np; ++p) {
    auto fd = [&](int which) {
      std::vector<float> dp = D, dm = D, mp = M2, mm = M2, ap = A, am = A;
      if (which == 0) dp[p] += h, dm[p] -= h;
      if (which == 1) mp[p] += h, mm[p] -= h;
      if (which == 2) ap[p] += h, am[p] -= h;
      return (loss_at(dp, mp, ap) - loss_at(dm, mm, am)) / (2.0 * h);
    };
    const double fD = fd(0), fM = fd(1), fA = fd(2);
    EXPECT_NEAR(gD[p], fD, 2e-3 * std::max(1.0, std::abs(fD))) << "pixel " << p;
    EXPECT_NEAR(gM[p], fM, 2e-3 * std::max(1.0, std::abs(fM))) << "pixel " << p;
    EXPECT_NEAR(gA[p], fA, 2e-3 * std::max(1.0, std::abs(fA))) << "pixel " << p;
  }
  // One opaque layer at 2.2 against a sample at 2: l = sqrt(0.1^2 + eps^2) - eps. Two layers of
  // weight 0.5 at 1.6 and 2.4 have the right mean (the expected-range form pays nothing) but
  // pay per layer: q = 0.5 (0.2^2 + 0.2^2) = 0.04.
  const std::vector<float> D1 = {2.2f, 0.5f * 1.6f + 0.5f * 2.4f}, M21 = {2.2f * 2.2f, 0.5f * 1.6f * 1.6f + 0.5f * 2.4f * 2.4f},
                           A1 = {1.0f, 1.0f};
  std::vector<float> z(2, 0.0f), z2(2, 0.0f), z3(2, 0.0f);
  const double eps = kLayerDepthEps;
  EXPECT_NEAR(sparse_layer_depth_loss({{0, 2.0f}}, D1.data(), M21.data(), A1.data(), 2, o, z.data(), z2.data(), z3.data()).mean_rel_error,
              std::sqrt(0.01 + eps * eps) - eps, 1e-5);
  EXPECT_NEAR(sparse_layer_depth_loss({{1, 2.0f}}, D1.data(), M21.data(), A1.data(), 2, o, z.data(), z2.data(), z3.data()).mean_rel_error,
              std::sqrt(0.04 + eps * eps) - eps, 1e-5);
  o.depth_per_layer = false;
  EXPECT_NEAR(sparse_depth_loss({{1, 2.0f}}, D1.data(), A1.data(), 2, o, z.data(), z3.data()).mean_rel_error, 0.0, 1e-6);
}

TEST(DepthLoss, OffOrLowAlphaMeansNoTerm) {
  std::vector<float> D = {1.0f, 0.2f}, A = {1.0f, 0.3f}, gD(2, 0.0f), gA(2, 0.0f);
  const std::vector<DepthSample> s = {{0, 2.0f}, {1, 2.0f}};
  DepthLossValue v = sparse_depth_loss(s, D.data(), A.data(), 2, depth_options(0.0f), gD.data(), gA.data());
  EXPECT_EQ(v.used, 0u);
  EXPECT_EQ(gD[0], 0.0f);
  v = sparse_depth_loss(s, D.data(), A.data(), 2, depth_options(1.0f), gD.data(), gA.data());
  EXPECT_EQ(v.used, 1u);  // pixel 1 has alpha 0.3 < 0.5
  EXPECT_NEAR(v.mean_rel_error, 0.5, 1e-6);
  EXPECT_EQ(gD[1], 0.0f);
  EXPECT_EQ(gA[1], 0.0f);
  EXPECT_LT(gD[0], 0.0f);  // rendered too near: more range lowers the loss
  // Out-of-image sample pixels are ignored, never read.
  const std::vector<DepthSample> bad = {{-1, 1.0f}, {2, 1.0f}};
  EXPECT_EQ(sparse_depth_loss(bad, D.data(), A.data(), 2, depth_options(1.0f), gD.data(), gA.data()).used, 0u);
}

// depth_hidden_margin: a sample farther than (1 + margin) x the rendered range is behind
// what the map shows (hidden: no loss, no gradient); one nearer than the render, however far
// off, is used (the ray is free up to it). Both forms of the term.
TEST(DepthLoss, SamplesBehindTheRenderedSurfaceAreSkipped) {
  // Pixel 0 renders range 2 (D = 2, A = 1), pixel 1 range 4, pixel 2 range 3.
  const std::vector<float> D = {2.0f, 4.0f, 3.0f}, M2 = {4.0f, 16.0f, 9.0f}, A = {1.0f, 1.0f, 1.0f};
  const std::vector<DepthSample> s = {{0, 3.0f},    // 50 % behind the render at pixel 0: hidden
                                      {1, 2.0f},    // in front of the render by half: used
                                      {2, 3.2f}};   // 6.7 % behind: within the margin, used
  for (const bool per_layer : {false, true}) {
    SCOPED_TRACE(per_layer ? "per layer" : "expected range");
    LossOptions o = depth_options(1.0f);
    auto run = [&](float margin, std::vector<float>* gD) {
      o.depth_hidden_margin = margin;
      gD->assign(3, 0.0f);
      std::vector<float> gM(3, 0.0f), gA(3, 0.0f);
      return per_layer ? sparse_layer_depth_loss(s, D.data(), M2.data(), A.data(), 3, o, gD->data(), gM.data(), gA.data())
                       : sparse_depth_loss(s, D.data(), A.data(), 3, o, gD->data(), gA.data());
    };
    std::vector<float> g_all, g_gated;
    const DepthLossValue all = run(0.0f, &g_all), gated = run(0.1f, &g_gated);
    EXPECT_EQ(all.used, 3u);
    EXPECT_EQ(all.hidden, 0u);
    EXPECT_EQ(gated.used, 2u);
    EXPECT_EQ(gated.hidden, 1u);
    EXPECT_NE(g_all[0], 0.0f);
    EXPECT_EQ(g_gated[0], 0.0f);
    EXPECT_NE(g_gated[1], 0.0f);
    EXPECT_NE(g_gated[2], 0.0f);
    // Errors 1/3 (|2 - 3| / 3), 1 (|4 - 2| / 2) and 1/16 (|3 - 3.2| / 3.2, single layers):
    // the gated mean drops the first.
    const double e1 = per_layer ? std::sqrt(1.0 / 9.0 + 1e-4) - 0.01 : 1.0 / 3.0;
    const double e2 = per_layer ? std::sqrt(1.0 + 1e-4) - 0.01 : 1.0;
    const double e3 = per_layer ? std::sqrt(1.0 / 256.0 + 1e-4) - 0.01 : 1.0 / 16.0;
    EXPECT_NEAR(all.mean_rel_error, (e1 + e2 + e3) / 3.0, 1e-5);
    EXPECT_NEAR(gated.mean_rel_error, (e2 + e3) / 2.0, 1e-5);
  }
}

TEST(DepthLoss, OptionsAreChecked) {
  LossOptions o;
  o.depth_weight = -1.0f;
  EXPECT_THROW(o.check(), odgs::InputError);
  o.depth_weight = 0.1f;
  o.depth_min_alpha = 0.0f;
  EXPECT_THROW(o.check(), odgs::InputError);
  o.depth_min_alpha = 0.5f;
  o.depth_hidden_margin = -0.1f;
  EXPECT_THROW(o.check(), odgs::InputError);
  o.depth_hidden_margin = std::nanf("");
  EXPECT_THROW(o.check(), odgs::InputError);
  o.depth_hidden_margin = 0.1f;
  EXPECT_NO_THROW(o.check());
}

// The rendered range (alpha-normalised) of the trainer's model, averaged over v's samples.
double mean_rendered_range(Trainer& tr, const View& v) {
  RenderOutput out;
  tr.rasterizer().forward(tr.model(), *v.camera, v.T_wc, tr.options().render, &out);
  const std::vector<DepthSample> s = depth_samples(*v.camera, v.depth_points, 0.2f);
  double sum = 0.0;
  for (const DepthSample& d : s) sum += out.depth[d.pixel] / std::max(1e-6f, out.alpha[d.pixel]);
  return sum / static_cast<double>(s.size());
}

// A shell of opaque grey Gaussians at range 2 around an ERP camera, a view whose image is
// the shell's own render (no photometric pull toward any range) and range samples at 2.6:
// the depth term moves the rendered range to 2.6.
double rendered_range_after_fitting(float depth_weight, bool per_layer = false) {
  TrainerOptions to;
  to.render.threads = 1;
  to.loss.depth_weight = depth_weight;
  to.loss.depth_per_layer = per_layer;
  auto tr = shell_trainer(to, 1500, 0.9f);
  View v = shell_view(*tr, "shell.png");
  for (const Eigen::Vector3f& d : sphere_directions(300))
    if (std::abs(d.y()) < 0.8f) v.depth_points.push_back(2.6f * d);
  tr->add_view(v);
  tr->set_extent(2.0f);
  for (int it = 0; it < 150; ++it) {
    const StepResult r = tr->fit_view(0, FitPlan{0.01f, false});
    if (depth_weight > 0) {
      EXPECT_GT(r.depth_samples, 100u) << "iteration " << it;
    } else {
      EXPECT_EQ(r.depth_samples, 0u);
    }
  }
  return mean_rendered_range(*tr, v);
}

TEST(DepthLoss, TrainerMovesTheRenderedRangeTowardTheSamples) {
  // (Without the term the shell does not stay exactly at 2 either: Adam, eps 1e-15, turns the
  // rounding-level photometric gradients of a perfect fit into full-size steps.)
  const double without = rendered_range_after_fitting(0.0f);
  const double with = rendered_range_after_fitting(1.0f);
  EXPECT_NEAR(with, 2.6, 0.15) << "without the term: " << without;
  // The per-layer form through the rasterizer's depth^2 channel: the same pull.
  const double with_layers = rendered_range_after_fitting(1.0f, true);
  EXPECT_NEAR(with_layers, 2.6, 0.15) << "without the term: " << without;
  EXPECT_GT(std::abs(without - 2.6), 0.3) << "the shell reached 2.6 without the depth term";
}

// LossOptions::depth_densifies false: the densification statistics of a step with the depth
// term are those of the same step without it (the photometric backward alone); with true
// (the default) the term's gradients add to them.
TEST(DepthLoss, TheRangeTermNeedNotDriveDensification) {
  auto grad_accum_after_one_step = [&](float weight, bool densifies) {
    TrainerOptions to;
    to.render.threads = 1;
    to.loss.depth_weight = weight;
    to.loss.depth_densifies = densifies;
    auto tr = shell_trainer(to, 800, 0.6f, [](const Eigen::Vector3f& d) {
      return Eigen::Vector3f(0.3f + 0.4f * std::abs(d.x()), 0.5f, 0.5f);
    });
    // Not the shell's colours: photometric gradients everywhere.
    View v = shell_view(*tr, "grey.png", std::vector<float>(64 * 32 * 3, 0.5f));
    for (const Eigen::Vector3f& d : sphere_directions(300)) v.depth_points.push_back(2.6f * d);
    tr->add_view(v);
    tr->set_extent(2.0f);
    const StepResult r = tr->fit_view(0, FitPlan{0.01f, true});
    EXPECT_EQ(r.depth_samples > 0, weight > 0);
    return tr->stats().grad_accum;
  };
  const std::vector<float> photometric = grad_accum_after_one_step(0.0f, true);
  EXPECT_EQ(grad_accum_after_one_step(1.0f, false), photometric);
  EXPECT_NE(grad_accum_after_one_step(1.0f, true), photometric);
}

// LossOptions::depth_hidden_margin through the Trainer: along each sample direction one
// sample at 2.2 (10 % behind the shell) and two at 3.2 and 3.4 (points of what lies behind
// the shell, seen from elsewhere). Without the margin the far ones win the ray (the L1
// term's median) and the shell moves out past 3; with 0.25 they are hidden at every
// iteration and the shell goes to 2.2.
TEST(DepthLoss, SamplesHiddenBehindTheMapDoNotPullIt) {
  auto fitted_range = [](float margin, std::size_t* hidden) {
    TrainerOptions to;
    to.render.threads = 1;
    to.loss.depth_weight = 1.0f;
    to.loss.depth_hidden_margin = margin;
    auto tr = shell_trainer(to, 1500, 0.9f);
    View v = shell_view(*tr, "shell.png");
    for (const Eigen::Vector3f& d : sphere_directions(300))
      if (std::abs(d.y()) < 0.8f)
        for (const float r : {2.2f, 3.2f, 3.4f}) v.depth_points.push_back(r * d);
    tr->add_view(v);
    tr->set_extent(2.0f);
    for (int it = 0; it < 150; ++it) tr->fit_view(0, FitPlan{0.01f, false});
    *hidden = tr->depth_samples_hidden();
    v.depth_points.erase(std::remove_if(v.depth_points.begin(), v.depth_points.end(),
                                        [](const Eigen::Vector3f& p) { return p.norm() > 2.5f; }),
                         v.depth_points.end());
    return mean_rendered_range(*tr, v);  // at the near samples' pixels
  };
  std::size_t hidden_without = 0, hidden_with = 0;
  const double without = fitted_range(0.0f, &hidden_without), with = fitted_range(0.25f, &hidden_with);
  EXPECT_EQ(hidden_without, 0u);
  EXPECT_GT(hidden_with, 150u * 300u) << "two thirds of the samples hidden at every iteration";
  EXPECT_NEAR(with, 2.2, 0.08);
  EXPECT_GT(without, 2.5) << "the far samples did not pull the shell without the margin";
}
