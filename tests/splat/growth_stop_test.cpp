// The automatic end of growth (DensifyOptions::growth_stop_gain, splat/growth_stop.h): the
// rule on given loss curves, and the trainer on two generated rooms of the same geometry, one
// painted in flat colours and one checkered, where it must stop the flat one far earlier.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <iostream>
#include <memory>
#include <random>

#include "odgs/capture/camera_model.h"
#include "odgs/capture/error.h"
#include "odgs/splat/growth_stop.h"
#include "odgs/splat/init.h"
#include "odgs/splat/metrics.h"
#include "odgs/splat/ply.h"
#include "odgs/splat/trainer.h"

using namespace odgs::splat;

namespace {

// Loss L(N) = a + b / N: each doubling of N buys less; the rule stops at the first round
// (after its settling rounds) where the loss fell by less than min_gain per doubling over the
// last `rounds` rounds.
TEST(GrowthStop, StopsWhereADoublingNoLongerPays) {
  const int rounds = 4;
  GrowthStop g(0.005, rounds);
  std::vector<std::size_t> counts;
  for (std::size_t n = 1000; counts.size() < 60; n = n * 11 / 10) counts.push_back(n);  // +10 % per round
  auto loss = [](std::size_t n) { return 0.02 + 40.0 / static_cast<double>(n); };
  long long stopped_at = -1;
  for (int k = 0; k < 60 && stopped_at < 0; ++k)
    if (g.observe(100LL * k, loss(counts[k]), counts[k])) stopped_at = 100LL * k;
  ASSERT_TRUE(g.stopped());
  EXPECT_EQ(g.stopped_at(), stopped_at);
  EXPECT_LT(g.last_gain(), 0.005);
  // Closed form: the first round after the settling ones (0-based k >= rounds) with
  // (L(N[k - rounds]) - L(N[k])) / log2(N[k] / N[k - rounds]) < 0.005.
  long long expect = -1;
  for (int k = rounds; k < 60 && expect < 0; ++k)
    if ((loss(counts[k - rounds]) - loss(counts[k])) / std::log2(double(counts[k]) / double(counts[k - rounds])) < 0.005)
      expect = k;
  ASSERT_GT(expect, rounds) << "the curve must stop after the settling rounds for the test to say anything";
  EXPECT_EQ(stopped_at, 100 * expect);
  EXPECT_EQ(g.count_at_stop(), counts[expect]);
  EXPECT_FALSE(g.observe(100000, 0.001, 10 * counts.back())) << "stops once";
}

TEST(GrowthStop, NoDecisionWhileSettlingWithoutGrowthOrWhenOff) {
  GrowthStop settle(0.05, 3);
  for (int r = 0; r < 3; ++r) EXPECT_FALSE(settle.observe(r, 0.1, 1000u << r)) << "round " << r << " settles";
  EXPECT_TRUE(settle.observe(3, 0.1, 1000u << 3)) << "a flat loss over three doublings";
  GrowthStop flat(0.05, 3);
  for (int r = 0; r < 20; ++r) EXPECT_FALSE(flat.observe(r, 0.1, 5000)) << "a count that does not grow says nothing";
  EXPECT_TRUE(std::isnan(flat.last_gain()));
  GrowthStop off(0.0, 3);
  for (int r = 0; r < 20; ++r) EXPECT_FALSE(off.observe(r, 0.1, 1000u << std::min(r, 20)));
  EXPECT_FALSE(off.enabled());
  EXPECT_THROW(GrowthStop(0.05, 1), std::invalid_argument);
}

// An opacity reset makes the loss jump: the window across it must not stop growth.
TEST(GrowthStop, RestartForgetsTheWindowAcrossAnOpacityReset) {
  auto feed = [](GrowthStop& g, bool restart_at_reset) {
    std::size_t n = 1000;
    for (int r = 0; r < 7; ++r, n = n * 5 / 4) g.observe(r, 0.3 - 0.04 * r, n);  // 0.04 per round: growing pays
    if (restart_at_reset) g.restart();
    return g.observe(7, 0.5, n);  // the reset: the loss jumps
  };
  GrowthStop with(0.05, 3), without(0.05, 3);
  EXPECT_FALSE(feed(with, true));
  EXPECT_FALSE(with.stopped());
  EXPECT_TRUE(feed(without, false)) << "without restart() the jump reads as growth that made things worse";
}

// A box room [0, 4] x [0, 3] x [0, 2.5] m whose six faces are flat colours, or the same
// colours under a 0.2 m checker (each face's in-plane coordinates).
struct BoxRoom {
  bool checkered = false;
  static constexpr double kSize[3] = {4.0, 3.0, 2.5};
  // Colour (RGB) and range of the ray from o along unit d (o inside the room).
  std::array<float, 3> shade(const Eigen::Vector3d& o, const Eigen::Vector3d& d, double* range) const {
    double t_best = 1e9;
    int face = 0;
    for (int a = 0; a < 3; ++a) {
      if (std::abs(d[a]) < 1e-12) continue;
      const double bound = d[a] > 0 ? kSize[a] : 0.0;
      const double t = (bound - o[a]) / d[a];
      if (t > 0 && t < t_best) t_best = t, face = 2 * a + (d[a] > 0 ? 1 : 0);
    }
    static const float kColours[6][3] = {{0.8f, 0.3f, 0.2f}, {0.2f, 0.6f, 0.3f}, {0.3f, 0.4f, 0.8f},
                                         {0.8f, 0.7f, 0.2f}, {0.5f, 0.5f, 0.5f}, {0.9f, 0.9f, 0.85f}};
    const Eigen::Vector3d p = o + t_best * d;
    float k = 1.0f;
    if (checkered) {
      const int a = face / 2, u = (a + 1) % 3, v = (a + 2) % 3;
      const int cu = static_cast<int>(std::floor(p[u] / 0.2)), cv = static_cast<int>(std::floor(p[v] / 0.2));
      k = ((cu + cv) & 1) ? 1.0f : 0.35f;
    }
    *range = t_best;
    return {kColours[face][0] * k, kColours[face][1] * k, kColours[face][2] * k};
  }
  // ERP image at camera pose T_wc, 2x2 supersampled.
  std::vector<float> render(const odgs::CameraModel& cam, const odgs::Pose& T_wc) const {
    const int W = cam.width(), H = cam.height();
    std::vector<float> rgb(static_cast<std::size_t>(W) * H * 3, 0.0f);
    const Eigen::Matrix3d R = T_wc.rotation();
    for (int y = 0; y < H; ++y)
      for (int x = 0; x < W; ++x)
        for (int s = 0; s < 4; ++s) {
          const Eigen::Vector3d b = cam.unproject({x + 0.25 + 0.5 * (s % 2), y + 0.25 + 0.5 * (s / 2)});
          double r = 0;
          const auto c = shade(T_wc.t, (R * b).normalized(), &r);
          for (int ch = 0; ch < 3; ++ch) rgb[(static_cast<std::size_t>(y) * W + x) * 3 + ch] += 0.25f * c[ch];
        }
    return rgb;
  }
  // Points on the faces with their colour, seen from the room centre (the "SfM" cloud).
  PointCloud cloud(int count, std::uint64_t seed) const {
    std::mt19937_64 rng(seed);
    std::normal_distribution<double> n01;
    PointCloud pc;
    const Eigen::Vector3d centre(2.0, 1.5, 1.2);
    for (int i = 0; i < count; ++i) {
      const Eigen::Vector3d d = Eigen::Vector3d(n01(rng), n01(rng), n01(rng)).normalized();
      double r = 0;
      const auto c = shade(centre, d, &r);
      pc.xyz.push_back((centre + r * d).cast<float>());
      pc.rgb.emplace_back(c[0], c[1], c[2]);
    }
    return pc;
  }
};

odgs::Pose pose_at(double angle, double z) {
  odgs::Pose T;
  // Camera looking outward along the circle's radius, level (OpenCV axes: z forward, y down).
  const Eigen::Vector3d fwd(std::cos(angle), std::sin(angle), 0.0), down(0, 0, -1);
  Eigen::Matrix3d R;
  R.col(2) = fwd;
  R.col(1) = down;
  R.col(0) = down.cross(fwd);
  T.q = Eigen::Quaterniond(R);
  T.t = Eigen::Vector3d(2.0, 1.5, z) + 0.4 * fwd;
  return T;
}

struct RoomRun {
  std::size_t gaussians = 0, peak = 0;
  double held_out_psnr = 0;
  long long stopped_at = -1;
  std::size_t count_at_stop = 0;
  bool cap_held = true;  // never above the count at the stop afterwards
};

RoomRun train_room(bool checkered, float min_gain, int iterations) {
  const BoxRoom room{checkered};
  const auto cam = std::make_shared<odgs::Equirectangular>(128, 64);
  TrainerOptions o;
  o.render.threads = 2;
  o.densify.growth_stop_gain = min_gain;
  o.densify.growth_stop_rounds = 3;
  o.weight_prune_interval = 0;
  o.densify.opacity_reset_interval = 0;  // the rule's restart at a reset: GrowthStop.RestartForgets...
  o.densify.max_gaussians = 25000;       // bounds the test's time; the flat room must stop far below it
  o.densify.growth_fraction = 0.0f;
  Trainer t(o, make_cpu_rasterizer());
  for (int i = 0; i < 16; ++i) {
    View v;
    v.name = "view" + std::to_string(i);
    v.camera = cam;
    v.T_wc = pose_at(2 * M_PI * i / 16, 1.1 + 0.15 * std::sin(i));
    v.rgb = room.render(*cam, v.T_wc);
    t.add_view(std::move(v));
  }
  t.set_model(init_from_points(room.cloud(600, 7), InitOptions{}));
  t.set_schedule_length(iterations);
  RoomRun run;
  for (int i = 0; i < iterations; ++i) {
    const StepResult r = t.step();
    run.peak = std::max(run.peak, r.num_gaussians);
    if (t.growth_stop().stopped() && r.num_gaussians > t.growth_stop().count_at_stop()) run.cap_held = false;
  }
  run.gaussians = t.model().size();
  run.stopped_at = t.growth_stop().stopped_at();
  run.count_at_stop = t.growth_stop().count_at_stop();
  double sum = 0;
  for (int i = 0; i < 4; ++i) {  // held out: between the training poses, other heights
    const odgs::Pose T = pose_at(2 * M_PI * (i + 0.5) / 4, 1.0 + 0.1 * i);
    const std::vector<float> gt = room.render(*cam, T);
    const std::vector<float> img = t.render_rgb(*cam, T);
    sum += psnr(img.data(), gt.data(), cam->width(), cam->height());
  }
  run.held_out_psnr = sum / 4;
  return run;
}

// "Only what the scene needs": the same rule and threshold model the flat room with far
// fewer Gaussians than the checkered one, both to a stated held-out PSNR, the flat room no
// worse than without the rule, and the count at the stop is a cap from then on.
TEST(TrainGrowthStop, StopsAFlatRoomEarlyAndLetsATexturedOneGrow) {
  const float gain = 0.02f;  // loss units per doubling (the loss is ~ mean |error| of [0, 1] colours)
  const int iterations = 1000;
  const RoomRun flat = train_room(false, gain, iterations), textured = train_room(true, gain, iterations);
  const RoomRun flat_free = train_room(false, 0.0f, iterations);
  std::cerr << "flat: " << flat.gaussians << " Gaussians (peak " << flat.peak << ", stopped at iteration " << flat.stopped_at
            << " with " << flat.count_at_stop << "), held-out " << flat.held_out_psnr << " dB; without the rule "
            << flat_free.gaussians << ", " << flat_free.held_out_psnr << " dB\n"
            << "checkered: " << textured.gaussians << " (peak " << textured.peak << ", stopped at iteration "
            << textured.stopped_at << "), held-out " << textured.held_out_psnr << " dB\n";
  ASSERT_GE(flat.stopped_at, 0) << "the flat room never stopped growing";
  EXPECT_TRUE(flat.cap_held);
  EXPECT_TRUE(textured.cap_held);
  EXPECT_LT(2 * flat.gaussians, textured.gaussians);  // measured 7.6k vs 24.8k (at the test's 25k budget, still growing)
  EXPECT_LT(flat.gaussians, 0.75 * flat_free.gaussians);  // measured 7.6k vs 17.1k (the first decision is at round 4)
  EXPECT_GT(flat.held_out_psnr, 35.0);
  EXPECT_GT(flat.held_out_psnr, flat_free.held_out_psnr - 0.5);  // measured 39.1 vs 37.8 dB: the extra ones over-fit
  EXPECT_GT(textured.held_out_psnr, 20.0);
}

}  // namespace
