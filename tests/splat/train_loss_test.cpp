// Loss (L1 + D-SSIM with analytic gradient, pixel weights) and image metrics.
#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <vector>

#include "odgs/capture/camera_model.h"
#include "odgs/capture/error.h"
#include "odgs/splat/loss.h"
#include "odgs/splat/metrics.h"

using namespace odgs::splat;

namespace {

std::vector<float> random_image(int w, int h, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(0.05f, 0.95f);
  std::vector<float> img(static_cast<std::size_t>(w) * h * 3);
  for (auto& v : img) v = u(rng);
  return img;
}

}  // namespace

TEST(TrainLoss, SsimOfIdenticalImagesIsOne) {
  const auto a = random_image(20, 10, 1);
  EXPECT_NEAR(ssim(a.data(), a.data(), 20, 10, nullptr, nullptr), 1.0, 1e-5);
  const auto b = random_image(20, 10, 2);
  EXPECT_LT(ssim(a.data(), b.data(), 20, 10, nullptr, nullptr), 0.5);
}

TEST(TrainLoss, AnalyticGradientMatchesFiniteDifferences) {
  const int W = 14, H = 9;
  const auto target = random_image(W, H, 3);
  auto x = random_image(W, H, 4);
  std::vector<float> weights(W * H);
  for (int i = 0; i < W * H; ++i) weights[i] = 0.25f + 0.75f * ((i * 7) % 5) / 4.0f;
  for (const bool weighted : {false, true}) {
    LossOptions o;
    o.ssim_lambda = 0.2f;
    const float* wp = weighted ? weights.data() : nullptr;
    std::vector<float> grad(x.size());
    photometric_loss(x.data(), target.data(), W, H, wp, o, grad.data());
    double max_err = 0.0, max_g = 0.0;
    for (std::size_t k = 0; k < x.size(); k += 5) {
      const float saved = x[k];
      const float eps = 1e-3f;
      x[k] = saved + eps;
      const double lp = photometric_loss(x.data(), target.data(), W, H, wp, o, nullptr).loss;
      x[k] = saved - eps;
      const double lm = photometric_loss(x.data(), target.data(), W, H, wp, o, nullptr).loss;
      x[k] = saved;
      const double fd = (lp - lm) / (2 * eps);
      max_err = std::max(max_err, std::abs(fd - grad[k]));
      max_g = std::max(max_g, std::abs(fd));
    }
    EXPECT_LT(max_err, 0.02 * max_g) << "weighted=" << weighted;
    EXPECT_GT(max_g, 0.0);
  }
}

TEST(TrainLoss, PureSsimGradientMatchesFiniteDifferences) {
  const int W = 12, H = 12;
  const auto y = random_image(W, H, 5);
  auto x = random_image(W, H, 6);
  std::vector<float> g(x.size());
  ssim(x.data(), y.data(), W, H, nullptr, g.data());
  for (std::size_t k : {0ul, 7ul, 100ul, 215ul, 431ul}) {
    const float saved = x[k];
    x[k] = saved + 1e-3f;
    const double sp = ssim(x.data(), y.data(), W, H, nullptr, nullptr);
    x[k] = saved - 1e-3f;
    const double sm = ssim(x.data(), y.data(), W, H, nullptr, nullptr);
    x[k] = saved;
    EXPECT_NEAR((sp - sm) / 2e-3, g[k], 2e-3 + 0.02 * std::abs(g[k])) << "k=" << k;
  }
}

TEST(TrainLoss, MaskedRowsGetNoL1Gradient) {
  const int W = 32, H = 16;
  const odgs::Equirectangular erp(W, H);
  LossOptions o;
  o.ssim_lambda = 0.0f;
  o.mask_bottom_fraction = 0.25f;
  const auto w = loss_pixel_weights(erp, Eigen::Matrix3d::Identity(), o);
  ASSERT_EQ(w.size(), static_cast<std::size_t>(W * H));
  EXPECT_EQ(w[(H - 1) * W], 0.0f);  // bottom row masked
  EXPECT_EQ(w[0], 1.0f);            // top row kept
  const auto a = random_image(W, H, 7), b = random_image(W, H, 8);
  std::vector<float> g(a.size());
  photometric_loss(a.data(), b.data(), W, H, w.data(), o, g.data());
  for (int y = 12; y < H; ++y)
    for (int x = 0; x < W * 3; ++x) EXPECT_EQ(g[(y * W) * 3 + x], 0.0f);
  EXPECT_NE(g[0], 0.0f);

  LossOptions c;
  c.cos_latitude_weighting = true;
  const auto wc = loss_pixel_weights(erp, Eigen::Matrix3d::Identity(), c);
  EXPECT_NEAR(wc[(H / 2) * W], std::cos(0.5 * M_PI / H), 1e-5);  // row just below the equator
  EXPECT_LT(wc[0], 0.1f);                                         // near the pole
  EXPECT_TRUE(loss_pixel_weights(erp, Eigen::Matrix3d::Identity(), LossOptions{}).empty());
}

TEST(TrainLoss, BadOptionsAreRejected) {
  LossOptions o;
  o.ssim_lambda = 1.5f;
  EXPECT_THROW(o.check(), std::exception);
  o.ssim_lambda = 0.2f;
  o.mask_top_fraction = 0.6f;
  o.mask_bottom_fraction = 0.6f;
  EXPECT_THROW(o.check(), std::exception);
}

TEST(TrainMetrics, PsnrAndWsPsnrOfKnownErrors) {
  const int W = 16, H = 8;
  std::vector<float> a(W * H * 3, 0.5f), b(W * H * 3, 0.6f);
  EXPECT_NEAR(psnr(a.data(), b.data(), W, H), 20.0, 1e-4);     // MSE 0.01
  EXPECT_NEAR(ws_psnr(a.data(), b.data(), W, H), 20.0, 1e-4);  // uniform error: same
  EXPECT_EQ(psnr(a.data(), a.data(), W, H), 100.0);
  // Error only in the top row (near the pole) counts less in WS-PSNR.
  std::vector<float> c = a;
  for (int i = 0; i < W * 3; ++i) c[i] = 0.9f;
  EXPECT_GT(ws_psnr(a.data(), c.data(), W, H), psnr(a.data(), c.data(), W, H) + 3.0);
  EXPECT_NEAR(ssim_metric(a.data(), a.data(), W, H), 1.0, 1e-6);
  // Values are clamped to [0, 1] like a saved PNG.
  std::vector<float> d(W * H * 3, 1.7f), e(W * H * 3, 1.0f);
  EXPECT_EQ(psnr(d.data(), e.data(), W, H), 100.0);
}

// Opacity sparsity (LossOptions::opacity_weight): value and logit gradient against central
// differences; Gaussians the view does not see pay nothing; off means no term.
TEST(TrainLoss, OpacitySparsityGradientMatchesFiniteDifferencesAndSkipsUnseen) {
  const std::vector<float> logits = {-3.0f, -0.5f, 0.0f, 1.2f, 4.0f, 2.0f};
  const std::vector<std::uint8_t> visible = {1, 1, 1, 1, 1, 0};
  LossOptions o;
  o.opacity_weight = 2.5f;
  const std::size_t pixels = 1000;
  std::vector<float> g(logits.size(), 0.5f);  // gradients are added to what is there
  const double L = opacity_sparsity_loss(logits, visible, pixels, o, &g);
  double want = 0;
  for (std::size_t i = 0; i < logits.size(); ++i)
    if (visible[i]) want += 1.0 / (1.0 + std::exp(-double(logits[i])));
  EXPECT_NEAR(L, 2.5 * want / 1000.0, 1e-9);
  for (std::size_t i = 0; i < logits.size(); ++i) {
    std::vector<float> lp = logits, lm = logits, scratch(logits.size(), 0.0f);
    const float h = 1e-2f;
    lp[i] += h, lm[i] -= h;
    const double fd = (opacity_sparsity_loss(lp, visible, pixels, o, &scratch) -
                       opacity_sparsity_loss(lm, visible, pixels, o, &scratch)) / (2.0 * h);
    EXPECT_NEAR(g[i] - 0.5f, fd, 1e-6 + 1e-3 * std::abs(fd)) << "Gaussian " << i;
  }
  EXPECT_EQ(g[5], 0.5f);  // unseen
  o.opacity_weight = 0.0f;
  std::vector<float> g0(logits.size(), 0.0f);
  EXPECT_EQ(opacity_sparsity_loss(logits, visible, pixels, o, &g0), 0.0);
  for (float x : g0) EXPECT_EQ(x, 0.0f);
  o.opacity_weight = -1.0f;
  EXPECT_THROW(o.check(), odgs::InputError);
}
