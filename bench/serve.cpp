// The render service (runtime/src/render_service.h) against a direct render of the same view:
// what a navigation client pays for HTTP, request checks, the snapshot hand-over and the
// encodings. Map: the benchmark room (bench_scene.h) with 200k Gaussians, camera in the middle;
// renders on all cores (odgs serve's default), at most 2 at once (its --max-concurrent).
//   bench_serve                                     all cases
//   bench_serve --benchmark_filter=Post             HTTP only
// Direct_* = render_view + the encoding the answer carries; Post_* = one POST /render on a
// keep-alive loopback connection (client and service in this process), render_ms the
// service's own render time of it (X-Odgs-Render-Ms). Clients/threads:N = N clients at once,
// each on its own connection: items_per_second is the service's renders per second.
#include <benchmark/benchmark.h>

#include <memory>
#include <stdexcept>
#include <string>

#include "bench_scene.h"
#include "map_publisher.h"
#include "render_service.h"
#include "view_render.h"

// Last: <httplib.h> pulls in <resolv.h>, whose `_res` macro breaks Eigen headers after it.
#include <httplib.h>

namespace {

using namespace odgs;
using namespace odgs::runtime;

constexpr std::size_t kGaussians = 200000;

std::string pose_json(const Pose& T_wc) {
  const auto& q = T_wc.q;
  const auto& t = T_wc.t;
  return "{\"t\": [" + std::to_string(t.x()) + ", " + std::to_string(t.y()) + ", " + std::to_string(t.z()) +
         "], \"q\": [" + std::to_string(q.x()) + ", " + std::to_string(q.y()) + ", " + std::to_string(q.z()) +
         ", " + std::to_string(q.w()) + "]}";
}

const char* kPinholeCamera =
    R"({"model": "pinhole", "fx": 160, "fy": 160, "cx": 160, "cy": 120, "width": 320, "height": 240})";
const char* kErpCamera = R"({"model": "erp", "width": 512})";

std::string body(const char* camera, const char* output) {
  return std::string("{\"T_wc\": ") + pose_json(bench::room_pose()) + ", \"camera\": " + camera +
         ", \"output\": \"" + output + "\"}";
}

// One service for the whole program (starting one per benchmark would time the bind).
struct Served {
  std::shared_ptr<MapPublisher> maps = std::make_shared<MapPublisher>();
  std::unique_ptr<RenderService> service;
  std::unique_ptr<httplib::Client> client;
  Served() {
    maps->publish(bench::room_model(kGaussians), MapScale::kMetric, "bench room");
    RenderServiceOptions o;
    o.port = 0;
    o.quiet = true;
    o.render_threads = 0;
    o.backend = "cpu";
    service = std::make_unique<RenderService>(maps, o);
    client = std::make_unique<httplib::Client>("127.0.0.1", service->start());
    client->set_keep_alive(true);
    client->set_tcp_nodelay(true);  // httplib writes headers and body apart: Nagle would hold the body for the ACK
    client->set_read_timeout(60, 0);
  }
  static Served& get() {
    static Served s;
    return s;
  }
};

void post(benchmark::State& state, const char* camera, const char* output) {
  Served& s = Served::get();
  // Thread 0 uses the shared connection; other benchmark threads (clients) open their own.
  std::unique_ptr<httplib::Client> own;
  if (state.thread_index() > 0) {
    own = std::make_unique<httplib::Client>("127.0.0.1", s.service->port());
    own->set_keep_alive(true);
    own->set_tcp_nodelay(true);
    own->set_read_timeout(60, 0);
  }
  httplib::Client& client = own ? *own : *s.client;
  const std::string b = body(camera, output);
  std::size_t bytes = 0;
  double render_ms = 0;
  for (auto _ : state) {
    auto res = client.Post("/render", b, "application/json");
    if (!res || res->status != 200) {
      state.SkipWithError(res ? ("status " + std::to_string(res->status) + ": " + res->body).c_str()
                              : "no answer");
      return;
    }
    bytes = res->body.size();
    render_ms += std::stod(res->get_header_value("X-Odgs-Render-Ms"));
    benchmark::DoNotOptimize(res->body.data());
  }
  // Per request and client (counters are summed over the benchmark's threads).
  state.counters["answer_bytes"] = benchmark::Counter(double(bytes), benchmark::Counter::kAvgThreads);
  state.counters["render_ms"] = benchmark::Counter(render_ms / double(state.iterations()), benchmark::Counter::kAvgThreads);
  state.SetItemsProcessed(state.iterations());
}

void direct(benchmark::State& state, const CameraModel& camera, bool depth, bool png,
            splat::DepthStatistic statistic = splat::kNavigationDepth, float via_erp = 0.0f) {
  const splat::GaussianModel& model = bench::room_model(kGaussians);
  auto raster = splat::make_rasterizer("cpu");
  ViewRenderOptions o;
  o.threads = 0;
  o.depth = depth;
  o.depth_statistic = statistic;
  o.via_erp = via_erp;
  // A fresh rasterizer's first render sizes its buffers (the service's is warm): not timed.
  render_view(*raster, model, camera, bench::room_pose(), o);
  for (auto _ : state) {
    const ViewImages v = render_view(*raster, model, camera, bench::room_pose(), o);
    std::string encoded;
    if (!png) encoded = float_image_bytes(v.depth);
    else encoded = encode_png(depth ? depth_to_mm16(v.depth) : v.bgr);
    benchmark::DoNotOptimize(encoded.data());
  }
}

const Pinhole kPinhole(160, 160, 160, 120, 320, 240);
const Equirectangular kErp(512, 256);

void BM_Direct_Pinhole320x240_Rgb(benchmark::State& s) { direct(s, kPinhole, false, true); }
void BM_Direct_Pinhole320x240_Depth16(benchmark::State& s) { direct(s, kPinhole, true, true); }
void BM_Direct_Pinhole320x240_Depth32(benchmark::State& s) { direct(s, kPinhole, true, false); }
// The two depth statistics (median is the default above): the cost of tracking the median.
void BM_Direct_Pinhole320x240_Depth32_Expected(benchmark::State& s) {
  direct(s, kPinhole, true, false, splat::DepthStatistic::kExpected);
}
void BM_Direct_Erp512x256_Rgb(benchmark::State& s) { direct(s, kErp, false, true); }
// Through an ERP render of 2 x the view's pixels per radian (--via-erp 2: a 2012 x 1006 ERP).
void BM_Direct_Pinhole320x240_Rgb_ViaErp2(benchmark::State& s) {
  direct(s, kPinhole, false, true, splat::kNavigationDepth, 2.0f);
}
void BM_Direct_Pinhole320x240_Depth16_ViaErp2(benchmark::State& s) {
  direct(s, kPinhole, true, true, splat::kNavigationDepth, 2.0f);
}
void BM_Post_Pinhole320x240_Rgb(benchmark::State& s) { post(s, kPinholeCamera, "rgb"); }
void BM_Post_Pinhole320x240_Depth16(benchmark::State& s) { post(s, kPinholeCamera, "depth16"); }
void BM_Post_Pinhole320x240_Depth32(benchmark::State& s) { post(s, kPinholeCamera, "depth32"); }
void BM_Post_Erp512x256_Rgb(benchmark::State& s) { post(s, kErpCamera, "rgb"); }
void BM_Post_Pinhole320x240_Rgbd32(benchmark::State& s) { post(s, kPinholeCamera, "rgbd32"); }

void BM_Post_Pinhole320x240_Depth16_Clients(benchmark::State& s) { post(s, kPinholeCamera, "depth16"); }

void BM_Get_Map(benchmark::State& state) {
  Served& s = Served::get();
  for (auto _ : state) {
    auto res = s.client->Get("/map");
    if (!res || res->status != 200) {
      state.SkipWithError("GET /map failed");
      return;
    }
    benchmark::DoNotOptimize(res->body.data());
  }
}

BENCHMARK(BM_Direct_Pinhole320x240_Rgb)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_Post_Pinhole320x240_Rgb)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_Direct_Pinhole320x240_Depth16)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_Post_Pinhole320x240_Depth16)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_Direct_Pinhole320x240_Depth32)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_Direct_Pinhole320x240_Depth32_Expected)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_Post_Pinhole320x240_Depth32)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_Post_Pinhole320x240_Rgbd32)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_Direct_Erp512x256_Rgb)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_Direct_Pinhole320x240_Rgb_ViaErp2)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_Direct_Pinhole320x240_Depth16_ViaErp2)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_Post_Erp512x256_Rgb)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_Post_Pinhole320x240_Depth16_Clients)->Unit(benchmark::kMillisecond)->UseRealTime()->Threads(1)->Threads(2)->Threads(4);
BENCHMARK(BM_Get_Map)->Unit(benchmark::kMicrosecond)->UseRealTime();

}  // namespace

BENCHMARK_MAIN();
