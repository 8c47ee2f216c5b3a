// Trainer per-iteration parts on the synthetic room: loss + SSIM gradient, Adam, and a
// full Trainer::step (render + loss + backward + Adam) at ERP and pinhole resolutions.
//   bench_train --benchmark_filter=Loss     (sizes in the benchmark names)
#include <benchmark/benchmark.h>

#include <random>

#include "odgs/splat/init.h"
#include "odgs/splat/loss.h"
#include "odgs/splat/optimizer.h"
#include "odgs/splat/trainer.h"
#include "odgs/synth/synth.h"

using namespace odgs::splat;

namespace {

std::vector<float> noise_image(int w, int h, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(0.0f, 1.0f);
  std::vector<float> v(static_cast<std::size_t>(w) * h * 3);
  for (auto& x : v) x = u(rng);
  return v;
}

void BM_LossWithGradient(benchmark::State& state) {
  const int W = static_cast<int>(state.range(0)), H = static_cast<int>(state.range(1));
  const auto a = noise_image(W, H, 1), b = noise_image(W, H, 2);
  std::vector<float> g(a.size());
  LossOptions o;
  for (auto _ : state) benchmark::DoNotOptimize(photometric_loss(a.data(), b.data(), W, H, nullptr, o, g.data()));
  state.SetLabel(std::to_string(W) + "x" + std::to_string(H));
}
BENCHMARK(BM_LossWithGradient)->Args({512, 256})->Args({320, 240})->Args({640, 480})->Unit(benchmark::kMillisecond);

void BM_AdamStep(benchmark::State& state) {
  GaussianModel m;
  m.resize(static_cast<std::size_t>(state.range(0)));
  GaussianGradients g;
  g.resize_zero(m.size());
  for (auto& v : g.sh) v = 0.01f;
  AdamOptions o;
  o.threads = static_cast<int>(state.range(1));  // 0 = all cores
  AdamOptimizer adam(o);
  adam.reset(m.size());
  for (auto _ : state) adam.step(&m, g, LearningRates{});
  state.SetLabel(std::to_string(state.range(0)) + " Gaussians");
}
BENCHMARK(BM_AdamStep)
    ->ArgsProduct({{20000, 100000, 300000}, {1, 0}})
    ->ArgNames({"n", "threads"})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

// One full training iteration (no densification) with n surface-initialised Gaussians.
void BM_TrainerStep(benchmark::State& state) {
  const bool erp = state.range(0) == 0;
  const std::size_t n = static_cast<std::size_t>(state.range(1));
  odgs::synth::SynthOptions so;
  so.width = erp ? 512 : 640;
  const auto scene = odgs::synth::make_scene(so);
  const auto poses = odgs::synth::make_trajectory(so, *scene);
  std::shared_ptr<odgs::CameraModel> cam;
  if (erp) cam = std::make_shared<odgs::Equirectangular>(512, 256);
  else cam = std::make_shared<odgs::Pinhole>(odgs::Pinhole::from_fov(1.2, static_cast<int>(state.range(2)), static_cast<int>(state.range(3))));
  cv::Mat bgr, range;
  odgs::synth::render_camera(*scene, *cam, poses[0], 1, 0, &bgr, &range);
  View v;
  v.name = "bench";
  v.camera = cam;
  v.T_wc = poses[0];
  v.rgb = bgr8_to_rgb(bgr);
  std::vector<Eigen::Vector3d> pts;
  std::vector<Eigen::Vector3f> rgb;
  scene->sample_surface(n, 1, &pts, &rgb);
  PointCloud pc;
  for (std::size_t i = 0; i < pts.size(); ++i) pc.xyz.push_back(pts[i].cast<float>()), pc.rgb.push_back(rgb[i]);
  TrainerOptions o;
  o.densify.start_iteration = o.densify.stop_iteration = 0;
  o.weight_prune_interval = 0;
  Trainer t(o, make_cpu_rasterizer());
  t.add_view(v);
  t.set_model(init_from_points(pc, InitOptions{}));
  for (auto _ : state) t.step();
  const auto& tm = t.timings();
  const double it = static_cast<double>(t.iteration());
  state.counters["render_ms"] = 1e3 * tm.render / it;
  state.counters["loss_ms"] = 1e3 * tm.loss / it;
  state.counters["backward_ms"] = 1e3 * tm.backward / it;
  state.counters["adam_ms"] = 1e3 * tm.optimizer / it;
  state.SetLabel(std::string(erp ? "ERP 512x256" : "pinhole " + std::to_string(state.range(2)) + "x" +
                                                       std::to_string(state.range(3))) +
                 ", " + std::to_string(n) + " Gaussians");
}
BENCHMARK(BM_TrainerStep)
    ->Args({0, 20000, 0, 0})
    ->Args({1, 20000, 320, 240})
    ->Args({1, 20000, 640, 480})
    ->Unit(benchmark::kMillisecond)
    ->MinTime(2.0);

}  // namespace

BENCHMARK_MAIN();
