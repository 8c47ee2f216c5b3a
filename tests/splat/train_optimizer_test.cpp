// Adam over the SoA buffers and the learning-rate schedule.
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <memory>
#include <random>

#include "odgs/capture/camera_model.h"
#include "odgs/splat/optimizer.h"
#include "odgs/splat/trainer.h"

using namespace odgs::splat;

namespace {

GaussianModel model_of(std::size_t n) {
  GaussianModel m;
  m.resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    m.quat[i * 4] = 1.0f;
    m.opacity[i] = static_cast<float>(i);
  }
  return m;
}

GaussianGradients grads_of(const GaussianModel& m, float value) {
  GaussianGradients g;
  g.resize_zero(m.size());
  for (int p = 0; p < kNumParams; ++p)
    for (auto& v : g.buffer(static_cast<Param>(p))) v = value;
  return g;
}

// Three Gaussians, a fresh optimiser for them, and the model before any step.
struct FreshAdam {
  GaussianModel m = model_of(3);
  const GaussianModel before = m;
  AdamOptimizer adam;
  FreshAdam() { adam.reset(m.size()); }
};

}  // namespace

TEST(TrainOptimizer, FirstStepMovesByLearningRate) {
  FreshAdam s;
  GaussianModel& m = s.m;
  AdamOptimizer& adam = s.adam;
  const GaussianModel& before = s.before;
  LearningRates lr;
  lr.mean = 0.1f, lr.log_scale = 0.2f, lr.quat = 0.3f, lr.opacity = 0.4f, lr.sh_dc = 0.5f, lr.sh_rest = 0.05f;
  adam.step(&m, grads_of(m, 2.0f), lr);
  // Bias-corrected Adam's first step is lr * sign(g).
  EXPECT_NEAR(m.mean[0], before.mean[0] - 0.1f, 1e-6);
  EXPECT_NEAR(m.log_scale[4], before.log_scale[4] - 0.2f, 1e-6);
  EXPECT_NEAR(m.quat[0], before.quat[0] - 0.3f, 1e-6);
  EXPECT_NEAR(m.opacity[2], before.opacity[2] - 0.4f, 1e-6);
  EXPECT_NEAR(m.sh[kShFloats + 1], before.sh[kShFloats + 1] - 0.5f, 1e-6);  // DC
  EXPECT_NEAR(m.sh[kShFloats + 5], before.sh[kShFloats + 5] - 0.05f, 1e-6);  // rest
  EXPECT_EQ(adam.steps(), 1);
}

TEST(TrainOptimizer, PerGaussianPositionRateScalesOnlyThatGaussiansMean) {
  FreshAdam s;
  GaussianModel& m = s.m;
  AdamOptimizer& adam = s.adam;
  const GaussianModel& before = s.before;
  LearningRates lr;
  lr.mean = 0.1f, lr.opacity = 0.4f;
  const std::vector<float> scale = {1.0f, 4.0f, 0.5f};
  adam.step(&m, grads_of(m, 2.0f), lr, &scale);
  for (int i = 0; i < 3; ++i)
    for (int k = 0; k < 3; ++k)
      EXPECT_NEAR(m.mean[3 * i + k], before.mean[3 * i + k] - 0.1f * scale[i], 1e-6) << "Gaussian " << i;
  for (int i = 0; i < 3; ++i) EXPECT_NEAR(m.opacity[i], before.opacity[i] - 0.4f, 1e-6);  // other families unscaled
  const std::vector<float> wrong_size = {1.0f};
  EXPECT_THROW(adam.step(&m, grads_of(m, 2.0f), lr, &wrong_size), std::invalid_argument);
}

// Through the trainer: with FitPlan::mean_lr_reference 1 a Gaussian at range 4 from the view's
// centre takes a 4x longer first step (Adam's first step is lr x sign(g) per coordinate), one
// nearer than the reference the plain step.
TEST(TrainOptimizer, FarGaussiansMoveFasterWithTheRangeScaledPositionRate) {
  // mode 0 / 1: fit_view without / with FitPlan::mean_lr_reference = 1; 2 / 3: step() with
  // TrainerOptions::mean_lr_per_range off / on (reference = the extent, 1 here: one view).
  auto displacements = [](int mode) {
    GaussianModel m;
    m.resize(2);
    const float pos[2][3] = {{0.1f, 0.05f, 0.5f}, {4.0f, 0.3f, 0.2f}};  // ranges ~0.5 and ~4
    for (std::size_t i = 0; i < 2; ++i) {
      for (int k = 0; k < 3; ++k) {
        m.mean[3 * i + k] = pos[i][k];
        m.log_scale[3 * i + k] = std::log(0.12f * (i == 0 ? 0.5f : 4.0f));
      }
      m.quat[4 * i] = 1.0f;
      m.opacity[i] = inverse_sigmoid(0.8f);
      m.set_rgb(i, 0.8f, 0.3f, 0.2f);
    }
    m.active_sh_degree = m.max_sh_degree = 0;
    TrainerOptions to;
    to.render.threads = 1;
    to.render.near = 0.1f;
    to.mean_lr_per_range = mode == 3;
    Trainer tr(to, make_cpu_rasterizer());
    tr.set_model(m);
    View v;
    v.name = "v.png";
    v.camera = std::make_shared<odgs::Equirectangular>(64, 32);
    // The target: the same Gaussians a little to the side, so each mean has a gradient.
    GaussianModel shifted = m;
    for (std::size_t i = 0; i < 2; ++i) shifted.mean[3 * i + 1] += 0.02f * (i == 0 ? 0.5f : 4.0f);
    tr.set_model(shifted);
    v.rgb = tr.render_rgb(*v.camera, v.T_wc);
    tr.set_model(m);
    tr.add_view(v);
    if (mode >= 2) {
      EXPECT_FLOAT_EQ(tr.extent(), 1.0f);
      tr.step();
    } else {
      FitPlan plan{0.01f, false};
      plan.mean_lr_reference = mode == 1 ? 1.0f : 0.0f;
      tr.fit_view(0, plan);
    }
    std::array<double, 2> d{};
    for (std::size_t i = 0; i < 2; ++i)
      for (int k = 0; k < 3; ++k) d[i] = std::max(d[i], double(std::abs(tr.model().mean[3 * i + k] - pos[i][k])));
    return d;
  };
  const std::array<double, 2> plain = displacements(0), scaled = displacements(1);
  EXPECT_NEAR(plain[0], 0.01, 1e-5);  // Adam's first step: lr per coordinate
  EXPECT_NEAR(plain[1], 0.01, 1e-5);
  EXPECT_NEAR(scaled[0], 0.01, 1e-5);                // range 0.5 < reference: unchanged
  const double range_far = std::sqrt(4.0 * 4.0 + 0.3 * 0.3 + 0.2 * 0.2);
  EXPECT_NEAR(scaled[1], 0.01 * range_far, 1e-4);  // range / reference = 4.02
  // The offline trainer's step() with train.lr.mean_per_range: the same ratio, at its rate.
  const std::array<double, 2> step_plain = displacements(2), step_scaled = displacements(3);
  ASSERT_GT(step_plain[0], 0.0);
  EXPECT_NEAR(step_plain[1] / step_plain[0], 1.0, 1e-3);
  EXPECT_NEAR(step_scaled[0], step_plain[0], 1e-7);
  EXPECT_NEAR(step_scaled[1] / step_scaled[0], range_far, 1e-2);
}

TEST(TrainOptimizer, MatchesReferenceAdamOverSteps) {
  GaussianModel m = model_of(1);
  AdamOptimizer adam;
  adam.reset(1);
  LearningRates lr;
  lr.opacity = 0.01f;
  double p = m.opacity[0], mm = 0, vv = 0;
  for (int t = 1; t <= 5; ++t) {
    const float g = 0.3f * t - 0.7f;
    GaussianGradients gr = grads_of(m, 0.0f);
    gr.opacity[0] = g;
    adam.step(&m, gr, lr);
    mm = 0.9 * mm + 0.1 * g;
    vv = 0.999 * vv + 0.001 * g * g;
    const double mh = mm / (1 - std::pow(0.9, t)), vh = vv / (1 - std::pow(0.999, t));
    p -= 0.01 * mh / (std::sqrt(vh) + 1e-15);
    EXPECT_NEAR(m.opacity[0], p, 1e-5) << "step " << t;
  }
}

// A step splits the model into per-thread ranges: the same bits for 1, 3 and all threads,
// on a model whose size is no multiple of 8 (adam_range's tail), with the per-Gaussian
// position rate and both SH rates.
TEST(TrainOptimizer, StepsGiveTheSameBitsForAnyThreadCount) {
  const std::size_t n = 3 * kAdamGaussiansPerThread + 5;
  std::mt19937 rng(4);
  std::uniform_real_distribution<float> U(-1.0f, 1.0f);
  GaussianModel start;
  start.resize(n);
  GaussianGradients g;
  g.resize_zero(n);
  for (int p = 0; p < kNumParams; ++p) {
    for (float& x : start.buffer(static_cast<Param>(p))) x = U(rng);
    for (float& x : g.buffer(static_cast<Param>(p))) x = U(rng);
  }
  std::vector<float> scale(n);
  for (float& x : scale) x = 1.0f + U(rng);
  GaussianModel result[3];
  const int threads[3] = {1, 3, 0};
  for (int k = 0; k < 3; ++k) {
    AdamOptions o;
    o.threads = threads[k];
    AdamOptimizer adam(o);
    adam.reset(n);
    result[k] = start;
    for (int s = 0; s < 3; ++s) adam.step(&result[k], g, LearningRates{}, s == 1 ? &scale : nullptr);
  }
  for (int k = 1; k < 3; ++k)
    for (int p = 0; p < kNumParams; ++p)
      EXPECT_EQ(result[k].buffer(static_cast<Param>(p)), result[0].buffer(static_cast<Param>(p)))
          << "threads " << threads[k] << ", family " << p;
  EXPECT_NE(result[0].buffer(Param::kSh), start.buffer(Param::kSh));
}

TEST(TrainOptimizer, AppendAndKeepOnlyStayAligned) {
  GaussianModel m = model_of(4);
  AdamOptimizer adam;
  adam.reset(4);
  adam.step(&m, grads_of(m, 1.0f), LearningRates{});
  adam.exp_avg(Param::kOpacity)[2] = 42.0f;
  adam.append_zero(2);
  m.resize(6);
  EXPECT_TRUE(adam.consistent_with(m));
  EXPECT_EQ(adam.exp_avg(Param::kOpacity)[5], 0.0f);
  const std::vector<std::uint8_t> keep = {0, 1, 1, 0, 1, 0};
  adam.keep_only(keep);
  m.keep_only(keep);
  EXPECT_TRUE(adam.consistent_with(m));
  EXPECT_EQ(adam.exp_avg(Param::kOpacity)[1], 42.0f);  // old index 2 is now 1
  EXPECT_EQ(adam.exp_avg_sq(Param::kSh).size(), 3u * kShFloats);
  // Mismatched gradients are an error, not a silent partial update.
  GaussianGradients bad = grads_of(m, 1.0f);
  bad.sh.pop_back();
  EXPECT_THROW(adam.step(&m, bad, LearningRates{}), std::invalid_argument);
}

TEST(TrainOptimizer, ExponentialScheduleEndpoints) {
  EXPECT_NEAR(exponential_lr(0, 1.6e-4f, 1.6e-6f, 30000), 1.6e-4f, 1e-9);
  EXPECT_NEAR(exponential_lr(30000, 1.6e-4f, 1.6e-6f, 30000), 1.6e-6f, 1e-10);
  EXPECT_NEAR(exponential_lr(15000, 1.6e-4f, 1.6e-6f, 30000), 1.6e-5f, 1e-9);  // log-linear midpoint
  EXPECT_NEAR(exponential_lr(60000, 1.6e-4f, 1.6e-6f, 30000), 1.6e-6f, 1e-10);
  EXPECT_LT(exponential_lr(0, 1.0f, 0.1f, 100, 0.01f, 10), 0.02f);  // warm-up delay
}
