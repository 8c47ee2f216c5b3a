// CUDA rasterizer benchmark (issue 15): the scene of bench_rasterizer (Gaussians on the
// surfaces of the synthetic room, seen from inside it) through the Rasterizer interface.
//   ERP 1024x512 and 2048x1024 with 100k and 1M Gaussians: forward, forward + backward
//   ERP 512x256, 100k: the same on the CPU backend, for the speed-up on one machine
// ms per call include what the interface does every call: the model's upload, the image
// downloads (and for the backward the image-gradient uploads and the gradient downloads).
// Without a usable CUDA device the CUDA rows report an error naming the reason.
//   ./build/bench/bench_rasterizer_cuda --benchmark_repetitions=5 --benchmark_report_aggregates_only=true
#include <benchmark/benchmark.h>

#include <memory>
#include <string>
#include <vector>

#include "bench_scene.h"
#include "odgs/splat/rasterizer.h"

namespace {

using namespace odgs;
using namespace odgs::splat;
using namespace odgs::bench;

void run(benchmark::State& state, const std::string& backend, int width, std::size_t n, bool backward) {
  if (backend == "cuda") {
    const std::string why = cuda_unavailable_reason();
    if (!why.empty()) {
      state.SkipWithError(("cuda: " + why).c_str());
      return;
    }
  }
  const GaussianModel& model = room_model(n);
  const Equirectangular cam(width, width / 2);
  std::unique_ptr<Rasterizer> r = make_rasterizer(backend);
  RenderOptions opt;
  RenderOutput out;
  r->forward(model, cam, room_pose(), opt, &out);
  std::vector<float> dL_drgb(out.rgb.size()), dL_dalpha(out.alpha.size(), 0.01f), dL_ddepth(out.depth.size(), 0.001f);
  for (std::size_t i = 0; i < dL_drgb.size(); ++i) dL_drgb[i] = (i % 7) * 0.01f - 0.03f;
  ImageGradients dL;
  dL.dL_drgb = dL_drgb.data(), dL.dL_dalpha = dL_dalpha.data(), dL.dL_ddepth = dL_ddepth.data();
  GaussianGradients grads;
  for (auto _ : state) {
    r->forward(model, cam, room_pose(), opt, &out);
    if (backward) r->backward(model, dL, &grads);
    benchmark::DoNotOptimize(out.rgb.data());
  }
  state.counters["visible"] = double(out.stats.visible);
  state.counters["pairs_per_call"] = double(out.stats.pairs_evaluated);
  state.SetLabel(r->name());
}

void BM_CudaErp(benchmark::State& s) { run(s, "cuda", int(s.range(0)), std::size_t(s.range(1)) * 1000, s.range(2) != 0); }
void BM_CpuErp(benchmark::State& s) { run(s, "cpu", int(s.range(0)), std::size_t(s.range(1)) * 1000, s.range(2) != 0); }

}  // namespace

BENCHMARK(BM_CudaErp)
    ->ArgsProduct({{1024, 2048}, {100, 1000}, {0, 1}})
    ->ArgNames({"W", "kGauss", "bwd"})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();
BENCHMARK(BM_CudaErp)->Args({512, 100, 0})->Args({512, 100, 1})->ArgNames({"W", "kGauss", "bwd"})->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_CpuErp)->Args({512, 100, 0})->Args({512, 100, 1})->ArgNames({"W", "kGauss", "bwd"})->Unit(benchmark::kMillisecond)->UseRealTime();

BENCHMARK_MAIN();
