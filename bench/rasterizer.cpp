// CPU rasterizer benchmark: Gaussians initialised on the surfaces of the synthetic room
// (odgs::synth::make_scene("room")->sample_surface), seen from a camera inside it.
//   ERP 512x256 and 1024x512 with 50k / 100k / 300k Gaussians: forward, forward+backward
//   pinhole 256x256 (90 deg) forward
//   ERP 512x256 100k per blend kernel (scalar / avx2 / avx512)
// Reports ms per call (use --benchmark_repetitions=N for medians), Gaussian-pixel pairs
// per second of the blend (forward pairs), and peak RSS.
//   ./build/bench/bench_rasterizer --benchmark_repetitions=5 --benchmark_report_aggregates_only=true
// Gaussians: isotropic, scale = 0.7 x surface spacing (sqrt(area / N)), opacity logit
// uniform in [0, 2] (alpha 0.5-0.88, as surface Gaussians of a trained model), SH degree 3
// with small view-dependent terms. Threads: 2 (the development machine's core count), or
// ODGS_BENCH_THREADS=N (with 1 thread, CPU time is a load-independent figure).
#include <benchmark/benchmark.h>
#include <sys/resource.h>

#include <cmath>
#include <cstdlib>
#include <map>
#include <memory>
#include <random>

#include "odgs/splat/raster_engine.h"
#include "odgs/splat/rasterizer.h"
#include "bench_scene.h"

namespace {

using namespace odgs;
using namespace odgs::splat;
using namespace odgs::bench;

double peak_rss_mb() {
  rusage ru{};
  getrusage(RUSAGE_SELF, &ru);
  return ru.ru_maxrss / 1024.0;
}

void run(benchmark::State& state, const CameraModel& cam, std::size_t n, bool backward, BlendKernel kernel) {
  const GaussianModel& model = room_model(n);
  // The engine behind make_cpu_rasterizer(), used directly for its stage timings.
  RasterEngine<float> engine;
  engine.set_profiling(true);
  RenderOptions opt;
  static const int threads = std::getenv("ODGS_BENCH_THREADS") ? std::atoi(std::getenv("ODGS_BENCH_THREADS")) : 2;
  opt.threads = threads;
  opt.kernel = kernel;
  const GaussianSet<float> g = view_of(model);
  const raster::CameraParams<float> cp = make_camera_params<float>(cam, room_pose());
  RasterOutputT<float> out;
  RasterGradsT<float> grads;
  engine.forward(g, cp, opt, &out);
  std::vector<float> dL_drgb(out.rgb.size()), dL_dalpha(out.alpha.size(), 0.01f), dL_ddepth(out.depth.size(), 0.001f);
  for (std::size_t i = 0; i < dL_drgb.size(); ++i) dL_drgb[i] = (i % 7) * 0.01f - 0.03f;
  std::uint64_t pairs = 0, pairs_bwd = 0;
  StageTimes sum;
  for (auto _ : state) {
    engine.forward(g, cp, opt, &out);
    if (backward) engine.backward(g, dL_drgb.data(), dL_dalpha.data(), dL_ddepth.data(), &grads);
    const StageTimes& t = engine.stage_times();
    pairs += out.stats.pairs_evaluated;
    sum.project_ms += t.project_ms, sum.bin_ms += t.bin_ms, sum.sort_blend_ms += t.sort_blend_ms;
    sum.kernel_fwd_thread_ms += t.kernel_fwd_thread_ms;
    if (backward) {
      pairs_bwd += t.pairs_bwd;
      sum.replay_ms += t.replay_ms, sum.reduce_ms += t.reduce_ms, sum.kernel_bwd_thread_ms += t.kernel_bwd_thread_ms;
    }
    benchmark::DoNotOptimize(out.rgb.data());
  }
  const double it = double(state.iterations());
  state.counters["pairs_per_s"] = benchmark::Counter(double(pairs), benchmark::Counter::kIsRate);
  state.counters["pairs_per_call"] = double(out.stats.pairs_evaluated);
  state.counters["visible"] = double(out.stats.visible);
  state.counters["peak_rss_MB"] = peak_rss_mb();
  state.counters["project_ms"] = sum.project_ms / it;
  state.counters["bin_ms"] = sum.bin_ms / it;
  state.counters["sort_blend_ms"] = sum.sort_blend_ms / it;
  // Kernel throughput per thread (pairs per thread-second inside the blend kernels).
  state.counters["fwd_kernel_Gpairs_per_thread_s"] = double(pairs) / (sum.kernel_fwd_thread_ms * 1e6);
  if (backward) {
    state.counters["replay_ms"] = sum.replay_ms / it;
    state.counters["reduce_ms"] = sum.reduce_ms / it;
    state.counters["bwd_pairs_per_call"] = double(pairs_bwd) / it;
    state.counters["bwd_kernel_Gpairs_per_thread_s"] = double(pairs_bwd) / (sum.kernel_bwd_thread_ms * 1e6);
  }
  state.SetLabel(std::string("cpu-") + to_string(engine.kernel_used()) + " threads=" + std::to_string(threads));
}

void BM_ErpForward(benchmark::State& s) {
  run(s, Equirectangular(int(s.range(0)), int(s.range(0)) / 2), std::size_t(s.range(1)) * 1000, false, BlendKernel::kAuto);
}
void BM_ErpForwardBackward(benchmark::State& s) {
  run(s, Equirectangular(int(s.range(0)), int(s.range(0)) / 2), std::size_t(s.range(1)) * 1000, true, BlendKernel::kAuto);
}
void BM_PinholeForward(benchmark::State& s) {
  run(s, Pinhole::from_fov(1.5707963267948966, 256, 256), std::size_t(s.range(0)) * 1000, false, BlendKernel::kAuto);
}
// Per kernel: arg 0 = BlendKernel (1 scalar, 2 avx2, 3 avx512), arg 1 = backward.
void BM_Erp512Kernel(benchmark::State& s) {
  const auto k = static_cast<BlendKernel>(s.range(0));
  if (k == BlendKernel::kAvx512 && best_blend_kernel() != BlendKernel::kAvx512) {
    s.SkipWithError("AVX-512 not available");
    return;
  }
  run(s, Equirectangular(512, 256), 100000, s.range(1) != 0, k);
}

void erp_args(benchmark::internal::Benchmark* b) {
  for (int w : {512, 1024})
    for (int n : {50, 100, 300}) b->Args({w, n});
  b->ArgNames({"W", "kGauss"})->Unit(benchmark::kMillisecond)->UseRealTime();
}

BENCHMARK(BM_ErpForward)->Apply(erp_args);
BENCHMARK(BM_ErpForwardBackward)->Apply(erp_args);
BENCHMARK(BM_PinholeForward)->Arg(100)->ArgName("kGauss")->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_Erp512Kernel)
    ->ArgsProduct({{1, 2, 3}, {0, 1}})
    ->ArgNames({"kernel", "bwd"})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

}  // namespace

BENCHMARK_MAIN();
