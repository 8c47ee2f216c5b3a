// MappingNode: the threads and the progress line (tracking: node_tracking.cpp, mapping:
// node_mapping.cpp, the end: node_finish.cpp).
#include "node.h"

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <thread>

#include "node_impl.h"
#include "output_dir.h"
#include "render_service.h"
#include "odgs/capture/error.h"
#include "odgs/splat/erp_view.h"

namespace odgs::runtime {

void NodeOptions::check() const {
  if (out_dir.empty()) throw InputError("node: the output directory is empty");
  if (poses != "track" && poses != "gt") throw InputError("node.poses must be track or gt, got '" + poses + "'");
  if (hold_out_every < 0 || hold_out_every == 1) throw InputError("node.hold_out_every must be 0 (none) or >= 2");
  if (iterations_per_frame < 0 || iterations_per_keyframe < 0 || refine_iterations < 0)
    throw InputError("node.iterations_per_frame, iterations_per_keyframe and refine_iterations must be >= 0");
  if (!(refine_seconds >= 0)) throw InputError("node.refine_seconds must be >= 0");
  if (queue_capacity < 1) throw InputError("node.queue_capacity must be >= 1");
  if (!(camera_height >= 0) || !std::isfinite(camera_height)) throw InputError("slam.camera_height must be >= 0 (0 = unknown)");
  if (scale_after_keyframes < 3) throw InputError("node.scale_after_keyframes must be >= 3");
  if (!(scale_update_threshold >= 0)) throw InputError("node.scale_update_threshold must be >= 0");
  if (checkpoint_every_keyframes < 0) throw InputError("node.checkpoint_every_keyframes must be >= 0");
  if (!(progress_interval_s > 0)) throw InputError("node.progress_interval_s must be > 0");
  if (serve_port < -1 || serve_port > 65535) throw InputError("node.serve_port must be -1 (off), 0 (any) or a port");
  if (!(serve_publish_interval_s > 0)) throw InputError("node.serve_publish_interval_s must be > 0");
  if (serve_render_threads < 0) throw InputError("node.serve_render_threads must be >= 0");
  if (serve_nice < 0 || serve_nice > 19) throw InputError("node.serve_nice must be in [0, 19]");
  if (!(serve_via_erp >= 0.0f && serve_via_erp <= splat::kMaxViaErpScale))
    throw InputError("node.serve_via_erp must be in [0, " + std::to_string(static_cast<int>(splat::kMaxViaErpScale)) +
                     "] (0 = direct)");
  pose_refine.check();
}

MappingNode::Impl::Impl(const NodeOptions& o, const slam::TrackerOptions& t, const splat::MapperOptions& m,
                        const splat::TrainerOptions& tr, const std::string& b)
    : opt(o), tracker_opt(t), mapper_opt(m), trainer_opt(tr), backend(b), queue(o.queue_capacity) {
  opt.check();
  if (opt.poses == "track") tracker = std::make_unique<slam::Tracker>(tracker_opt);
  mapper = std::make_unique<splat::IncrementalMapper>(mapper_opt, trainer_opt, splat::make_rasterizer(backend));
}

MappingNode::MappingNode(const NodeOptions& options, const slam::TrackerOptions& tracker,
                         const splat::MapperOptions& mapper, const splat::TrainerOptions& trainer,
                         const std::string& backend)
    : impl_(std::make_unique<Impl>(options, tracker, mapper, trainer, backend)) {}

MappingNode::~MappingNode() = default;

void MappingNode::resume(const splat::MapCheckpoint& c) {
  Impl& n = *impl_;
  n.restore_checkpoint_metadata(c.metadata_json);
  n.mapper->restore(c);
  n.fast_forward_until = c.frames_consumed;
  n.last_mapped_index = c.frames_consumed - 1;
  n.mapper_scale = c.metric_scale;
  n.mapper_scale_metric = c.scale_is_metric;
  n.resumed_scale = c.metric_scale;
  n.resumed_views = c.views.size();
  if (!n.opt.quiet)
    std::fprintf(stderr, "[node] resuming: %zu Gaussians, %zu views; the first %lld frames run through the front end only\n",
                 c.model.size(), c.views.size(), static_cast<long long>(c.frames_consumed));
}

void MappingNode::set_ground_truth_points(splat::PointCloud points) { impl_->gt_points = std::move(points); }

int MappingNode::serve_port() const { return impl_->service_port.load(); }

void MappingNode::on_map_published(std::function<void(const std::shared_ptr<const MapSnapshot>&)> observer) {
  if (!impl_->publisher) impl_->publisher = std::make_shared<MapPublisher>();
  impl_->publisher->set_observer(std::move(observer));
}

namespace {

const char* state_name(int s) {
  return slam::to_string(static_cast<slam::TrackStatus>(s));
}

void print_progress(const MappingNode::Impl& n, const FrameSource& source, double elapsed) {
  (void)source;
  std::fprintf(stderr,
               "[node %6.1fs] frame %lld %s | %.1f FPS | posed %lld, keyframes %d, mapped %lld | gaussians %zu, "
               "iterations %lld | queue %zu/%zu (max %zu) | drops: source %lld, queue %zu\n",
               elapsed, static_cast<long long>(n.n_frames.load()), state_name(n.track_state.load()),
               elapsed > 0 ? n.n_frames.load() / elapsed : 0.0, static_cast<long long>(n.n_posed.load()),
               n.n_keyframes.load(), static_cast<long long>(n.n_mapped.load()), n.n_gaussians.load(),
               n.n_iterations.load(), n.queue.depth(), n.queue.capacity(), n.queue.max_depth(),
               static_cast<long long>(n.source_drops.load()), n.queue.drops());
}

// GET /status of the render service: the progress line's counters (atomics: read from an
// HTTP thread while the node runs).
Json progress_json(const MappingNode::Impl& n) {
  const double elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - n.run_start).count();
  Json j;
  j["mode"] = "mapping";
  j["phase"] = !n.tracking_done ? "tracking" : !n.mapping_done ? "mapping" : "refining";
  j["elapsed_s"] = elapsed;
  j["frames"] = n.n_frames.load();
  j["tracking_state"] = state_name(n.track_state.load());
  j["fps"] = elapsed > 0 ? n.n_frames.load() / elapsed : 0.0;
  j["posed"] = n.n_posed.load();
  j["keyframes"] = n.n_keyframes.load();
  j["mapped"] = n.n_mapped.load();
  j["gaussians"] = n.n_gaussians.load();
  j["iterations"] = n.n_iterations.load();
  j["queue"] = {{"depth", n.queue.depth()}, {"capacity", n.queue.capacity()}};
  j["drops"] = {{"source", n.source_drops.load()}, {"queue", n.queue.drops()}};
  return j;
}

}  // namespace

NodeResult MappingNode::run(FrameSource& source, const StopToken& stop) {
  Impl& n = *impl_;
  prepare_output_dir(n.opt.out_dir);
  n.source_description = source.describe();
  if (!n.opt.quiet)
    std::fprintf(stderr, "[node] %s; poses: %s; %s; rasterizer %s\n", source.describe().c_str(), n.opt.poses.c_str(),
                 n.opt.realtime ? "real time (frames dropped when mapping lags)" : "deterministic (every frame)",
                 n.mapper->trainer().rasterizer().name().c_str());
  const auto t0 = std::chrono::steady_clock::now();
  n.run_start = t0;
  std::unique_ptr<RenderService> service;
  if (n.opt.serve_port >= 0) {
    RenderServiceOptions so;
    so.port = n.opt.serve_port;
    so.bind = n.opt.serve_bind;
    so.backend = n.backend;
    so.render_threads = n.opt.serve_render_threads;
    so.handler_nice = n.opt.serve_nice;
    so.via_erp = n.opt.serve_via_erp;
    so.max_concurrent_renders = 1;
    so.quiet = n.opt.quiet;
    so.status = [&n] { return progress_json(n); };
    if (!n.publisher) n.publisher = std::make_shared<MapPublisher>();
    service = std::make_unique<RenderService>(n.publisher, so);
    n.service_port = service->start();
    if (!n.opt.quiet)
      std::fprintf(stderr, "[node] render service listening on http://%s:%d (GET / viewer, /map; POST /render; 503 until the first map)\n",
                   so.bind.c_str(), n.service_port.load());
  }
  std::thread tracking([&] { n.tracking_loop(source, stop); });
  std::thread mapping([&] { n.mapping_loop(stop); });
  auto last = t0;
  while (!(n.tracking_done && n.mapping_done)) {
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
    const auto now = std::chrono::steady_clock::now();
    if (stop.stop_requested() || n.error_set) {
      source.stop();
      n.queue.close();
    }
    if (!n.opt.quiet && std::chrono::duration<double>(now - last).count() >= n.opt.progress_interval_s) {
      print_progress(n, source, std::chrono::duration<double>(now - t0).count());
      last = now;
    }
  }
  tracking.join();
  mapping.join();
  n.online_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  if (n.error) std::rethrow_exception(n.error);
  if (!n.opt.quiet) print_progress(n, source, n.online_seconds);
  return n.finish(source, stop, stop.stop_requested());
}

}  // namespace odgs::runtime
