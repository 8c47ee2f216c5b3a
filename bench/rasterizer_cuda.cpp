// CUDA rasterizer benchmark (issue 15): the scene of bench_rasterizer (Gaussians on the
// surfaces of the synthetic room, seen from inside it) through the Rasterizer interface.
//   ERP 1024x512 and 2048x1024 with 100k and 1M Gaussians: forward (bwd 0), forward +
//   backward with atomics (bwd 1) and in fixed order (bwd 2, RenderOptions::deterministic_backward)
//   ERP 512x256, 100k: the same on the CPU backend, for the speed-up on one machine
//   TrainStep: the trainer's seconds per iteration (render, loss, backward, Adam,
//   densification: what `odgs train` does per iteration) at 512x256 on a generated roam log
//   (24 frames ray-traced in memory, initialised from 100k surface points), CUDA and CPU
// ms per call include what the interface does every call: the model's upload (resident 0;
// resident 1: Rasterizer::keep_resident, uploaded once, as a render service or a device-side
// optimiser would), the image downloads (and for the backward the image-gradient uploads
// and the gradient downloads).
// Without a usable CUDA device the CUDA rows report an error naming the reason.
//   ./build/bench/bench_rasterizer_cuda --benchmark_repetitions=5 --benchmark_report_aggregates_only=true
#include <benchmark/benchmark.h>

#include <memory>
#include <string>
#include <vector>

#include "bench_scene.h"
#include "odgs/splat/dataset.h"
#include "odgs/splat/init.h"
#include "odgs/splat/rasterizer.h"
#include "odgs/splat/trainer.h"

namespace {

using namespace odgs;
using namespace odgs::splat;
using namespace odgs::bench;

void run(benchmark::State& state, const std::string& backend, int width, std::size_t n, int backward, bool resident) {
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
  opt.deterministic_backward = backward == 2;
  if (resident) r->keep_resident(&model);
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

void BM_CudaErp(benchmark::State& s) {
  run(s, "cuda", int(s.range(0)), std::size_t(s.range(1)) * 1000, int(s.range(2)), s.range(3) != 0);
}
void BM_CpuErp(benchmark::State& s) { run(s, "cpu", int(s.range(0)), std::size_t(s.range(1)) * 1000, int(s.range(2)), false); }

// The generated log's training views (built once).
const std::vector<View>& roam_views() {
  static const std::vector<View> views = [] {
    synth::SynthOptions so;
    so.width = 512, so.num_frames = 24, so.trajectory = "roam";
    const auto scene = synth::make_scene(so);
    const std::vector<Pose> poses = synth::make_trajectory(so, *scene);
    const auto camera = std::make_shared<Equirectangular>(512, 256);
    std::vector<View> v;
    for (std::size_t i = 0; i < poses.size(); ++i) {
      cv::Mat bgr;
      synth::render_erp(*scene, poses[i], 512, 2, 0, &bgr, nullptr);
      View view;
      view.name = std::to_string(i) + ".png", view.camera = camera, view.T_wc = poses[i], view.rgb = bgr8_to_rgb(bgr);
      view.frame = static_cast<int>(i);
      v.push_back(std::move(view));
    }
    return v;
  }();
  return views;
}

void train_step(benchmark::State& state, const std::string& backend) {
  if (backend == "cuda" && !cuda_unavailable_reason().empty()) {
    state.SkipWithError(("cuda: " + cuda_unavailable_reason()).c_str());
    return;
  }
  synth::SynthOptions so;
  const auto scene = synth::make_scene(so);
  std::vector<Eigen::Vector3d> pts;
  std::vector<Eigen::Vector3f> rgb;
  scene->sample_surface(100000, 3, &pts, &rgb);
  PointCloud pc;
  for (std::size_t i = 0; i < pts.size(); ++i) pc.xyz.push_back(pts[i].cast<float>()), pc.rgb.push_back(rgb[i]);
  TrainerOptions o;
  Trainer t(o, make_rasterizer(backend));
  for (const View& v : roam_views()) t.add_view(v);
  t.set_model(init_from_points(pc, InitOptions{}));
  t.set_schedule_length(30000);
  for (int i = 0; i < 3; ++i) t.step();  // first touch of the buffers
  for (auto _ : state) t.step();
  state.counters["gaussians"] = double(t.model().size());
  state.SetLabel(make_rasterizer(backend)->name());
}
void BM_TrainStep(benchmark::State& s) { train_step(s, s.range(0) ? "cuda" : "cpu"); }

}  // namespace

BENCHMARK(BM_TrainStep)->Arg(1)->Arg(0)->ArgName("cuda")->Unit(benchmark::kMillisecond)->UseRealTime()->MinTime(3.0);
BENCHMARK(BM_CudaErp)
    ->ArgsProduct({{1024, 2048}, {100, 1000}, {0, 1, 2}, {0, 1}})
    ->ArgNames({"W", "kGauss", "bwd", "resident"})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();
BENCHMARK(BM_CudaErp)
    ->Args({512, 100, 0, 0})
    ->Args({512, 100, 1, 0})
    ->ArgNames({"W", "kGauss", "bwd", "resident"})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();
BENCHMARK(BM_CpuErp)->Args({512, 100, 0})->Args({512, 100, 1})->ArgNames({"W", "kGauss", "bwd"})->Unit(benchmark::kMillisecond)->UseRealTime();

BENCHMARK_MAIN();
