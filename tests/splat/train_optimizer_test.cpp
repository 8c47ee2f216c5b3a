// Adam over the SoA buffers and the learning-rate schedule.
#include <gtest/gtest.h>

#include <cmath>

#include "odgs/splat/optimizer.h"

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

}  // namespace

TEST(TrainOptimizer, FirstStepMovesByLearningRate) {
  GaussianModel m = model_of(3);
  AdamOptimizer adam;
  adam.reset(m.size());
  const GaussianModel before = m;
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
