// The map's render service: see render_service.h.
#include "render_service.h"

#include "odgs/splat/erp_view.h"

#include <sys/resource.h>
#include <cerrno>
#include <sys/syscall.h>
#include <unistd.h>

#include <sys/socket.h>

#include <atomic>
#include <chrono>
#include <cstdio>
#include <condition_variable>
#include <mutex>
#include <thread>
#include <vector>

#include "json.h"
#include "odgs/capture/error.h"
#include "odgs/splat/rasterizer.h"
#include "viewer_page.h"

// Last: <httplib.h> pulls in <resolv.h>, whose `_res` macro breaks Eigen headers after it.
#include <httplib.h>

namespace odgs::runtime {

namespace {

// Raises this thread's niceness to `nice` once (Linux: setpriority on a thread id is per
// thread); never lowers it (a service started under `nice -n 19` stays there).
void lower_this_thread(int nice) {
  thread_local bool done = false;
  if (nice <= 0 || done) return;
  done = true;
  const id_t tid = static_cast<id_t>(::syscall(SYS_gettid));
  errno = 0;
  const int now = ::getpriority(PRIO_PROCESS, tid);
  if (errno == 0 && now < nice) ::setpriority(PRIO_PROCESS, tid, nice);
}

}  // namespace

void RenderServiceOptions::check() const {
  if (port < 0 || port > 65535) throw InputError("port must be in [0, 65535] (0 = any free port)");
  if (bind.empty()) throw InputError("bind address is empty");
  if (render_threads < 0) throw InputError("render threads must be >= 0");
  if (max_concurrent_renders < 1) throw InputError("max concurrent renders must be >= 1");
  if (handler_nice < 0 || handler_nice > 19) throw InputError("handler nice must be in [0, 19]");
  if (http_threads < 1) throw InputError("http threads must be >= 1");
  if (!(via_erp >= 0.0f && via_erp <= splat::kMaxViaErpScale))
    throw InputError("via-ERP scale must be in [0, " + std::to_string(static_cast<int>(splat::kMaxViaErpScale)) + "] (0 = direct)");
  if (limits.max_side < 1 || limits.max_pixels < 1 || limits.max_body_bytes < 64)
    throw InputError("request limits must be positive (body at least 64 bytes)");
}

bool is_loopback_address(const std::string& host) {
  return host == "localhost" || host == "::1" || host.rfind("127.", 0) == 0;
}

struct RenderService::Impl {
  std::shared_ptr<const MapPublisher> maps;
  RenderServiceOptions opt;
  httplib::Server server;
  std::thread thread;
  // Renders at once (C++17: a counter under a mutex instead of std::counting_semaphore).
  std::mutex slots_mutex;
  std::condition_variable slots_cv;
  int free_slots = 1;
  // Rasterizers of finished renders, kept for the next: a fresh one pays its buffers' first
  // touch (bench_serve: 52 ms instead of 18 ms for 320x240 on 100k Gaussians). Each is used
  // by one render at a time.
  // Each also keeps the snapshot it rendered last resident (Rasterizer::keep_resident: on a
  // device backend a map is uploaded once per revision, not once per request).
  struct PooledRasterizer {
    std::unique_ptr<splat::Rasterizer> rasterizer;
    long long resident_revision = 0;  // 0: none
  };
  std::vector<PooledRasterizer> idle_rasterizers;
  std::atomic<std::uint64_t> n_requests{0}, n_errors{0};
  std::atomic<bool> listen_returned{false};

  Impl(std::shared_ptr<const MapPublisher> m, const RenderServiceOptions& o)
      : maps(std::move(m)), opt(o), free_slots(o.max_concurrent_renders) {}

  // A render slot and a rasterizer for one request, both given back on destruction. Waits
  // while max_concurrent_renders renders run.
  class RasterizerLease {
   public:
    explicit RasterizerLease(Impl& impl) : impl_(impl) {
      std::unique_lock<std::mutex> lock(impl_.slots_mutex);
      impl_.slots_cv.wait(lock, [this] { return impl_.free_slots > 0; });
      --impl_.free_slots;
      if (!impl_.idle_rasterizers.empty()) {
        pooled_ = std::move(impl_.idle_rasterizers.back());
        impl_.idle_rasterizers.pop_back();
      }
    }
    ~RasterizerLease() {
      {
        std::lock_guard<std::mutex> lock(impl_.slots_mutex);
        ++impl_.free_slots;
        if (pooled_.rasterizer && keep) impl_.idle_rasterizers.push_back(std::move(pooled_));
      }
      impl_.slots_cv.notify_one();
    }
    RasterizerLease(const RasterizerLease&) = delete;
    RasterizerLease& operator=(const RasterizerLease&) = delete;
    bool keep = true;  // false: its buffers are too large to hold between requests
    // A rasterizer holding `snapshot`'s model resident (a published snapshot never changes,
    // and its revision names it).
    splat::Rasterizer& rasterizer_for(const MapSnapshot& snapshot) {
      if (!pooled_.rasterizer) pooled_.rasterizer = splat::make_rasterizer(impl_.opt.backend);  // outside the lock
      if (pooled_.resident_revision != snapshot.revision) {
        pooled_.rasterizer->keep_resident(&snapshot.model);
        pooled_.resident_revision = snapshot.revision;
      }
      return *pooled_.rasterizer;
    }

   private:
    Impl& impl_;
    PooledRasterizer pooled_;
  };

  static void reply_error(httplib::Response& res, int status, const std::string& message) {
    res.status = status;
    res.set_content(message + "\n", "text/plain");
  }

  void get_map(httplib::Response& res) const {
    const auto s = maps->current();
    if (!s) return reply_error(res, 503, "no map published yet");
    Json j;
    j["revision"] = s->revision;
    j["num_gaussians"] = s->model.size();
    j["sh_degree"] = s->model.active_sh_degree;
    j["max_sh_degree"] = s->model.max_sh_degree;
    j["scale"] = to_string(s->scale);
    j["bounds_min"] = {s->bounds_min.x(), s->bounds_min.y(), s->bounds_min.z()};
    j["bounds_max"] = {s->bounds_max.x(), s->bounds_max.y(), s->bounds_max.z()};
    j["source"] = s->source;
    j["iterations"] = s->iterations;
    j["final"] = s->final;
    j["conventions"] = "T_wc camera-to-world, OpenCV camera axes, quaternion x y z w";
    res.set_content(json_text(j), "application/json");
  }

  void get_status(httplib::Response& res) const {
    Json j = opt.status ? opt.status() : Json{{"mode", "map file"}};
    const auto s = maps->current();
    j["revision"] = s ? s->revision : 0;
    j["num_gaussians"] = s ? s->model.size() : 0;
    j["final"] = s ? s->final : false;
    res.set_content(json_text(j), "application/json");
  }

  void get_path(httplib::Response& res) const {
    const auto s = maps->current();
    if (!s) return reply_error(res, 503, "no map published yet");
    auto points = [](const std::vector<Eigen::Vector3d>& v) {
      Json a = Json::array();
      for (const Eigen::Vector3d& p : v) a.push_back({p.x(), p.y(), p.z()});
      return a;
    };
    Json j;
    j["revision"] = s->revision;
    j["frames"] = points(s->path.frames);
    j["keyframes"] = points(s->path.keyframes);
    res.set_content(json_text(j), "application/json");
  }

  void post_render(const httplib::Request& req, httplib::Response& res) {
    RenderRequest r;
    try {
      r = parse_render_request(req.body, opt.limits);
    } catch (const BadRequest& e) {
      return reply_error(res, 400, e.what());
    }
    try {
      check_via_erp_size(*r.camera, r.via_erp.value_or(opt.via_erp), opt.limits);
    } catch (const BadRequest& e) {
      return reply_error(res, 400, e.what());
    }
    const auto snapshot = maps->current();  // held until the reply is built
    if (!snapshot) return reply_error(res, 503, "no map published yet");
    ViewRenderOptions vo;
    vo.depth = needs_depth(r.output);
    vo.depth_kind = r.depth_kind;
    vo.depth_statistic = r.depth_statistic;
    vo.min_alpha = r.min_alpha;
    vo.threads = opt.render_threads;
    vo.via_erp = r.camera->type() == CameraType::kPinhole ? r.via_erp.value_or(opt.via_erp) : 0.0f;
    const auto t0 = std::chrono::steady_clock::now();
    ViewImages v;
    {
      RasterizerLease lease(*this);
      // A view past 2 Mpx leaves buffers of hundreds of MB: give them back with the rasterizer.
      lease.keep = std::int64_t(r.camera->width()) * r.camera->height() <= 2048 * 1024;
      v = render_view(lease.rasterizer_for(*snapshot), snapshot->model, *r.camera, r.T_wc, vo);
    }
    const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    switch (r.output) {
      case RenderOutputKind::kRgb: res.set_content(encode_png(v.bgr), "image/png"); break;
      case RenderOutputKind::kAlpha: res.set_content(encode_png(alpha_to_8bit(v.alpha)), "image/png"); break;
      case RenderOutputKind::kDepthPng16: res.set_content(encode_png(depth_to_mm16(v.depth)), "image/png"); break;
      case RenderOutputKind::kDepthF32: res.set_content(float_image_bytes(v.depth), "application/octet-stream"); break;
      case RenderOutputKind::kRgbDepth:
        res.set_content(rgb_bytes(v.bgr) + float_image_bytes(v.depth), "application/octet-stream");
        res.set_header("X-Odgs-Layout", "rgb8 height x width x 3, then float32 height x width depth");
        break;
    }
    res.set_header("X-Odgs-Revision", std::to_string(snapshot->revision));
    res.set_header("X-Odgs-Width", std::to_string(r.camera->width()));
    res.set_header("X-Odgs-Height", std::to_string(r.camera->height()));
    res.set_header("X-Odgs-Visible", std::to_string(v.visible));
    res.set_header("X-Odgs-Render-Ms", std::to_string(ms));
    if (vo.via_erp > 0) res.set_header("X-Odgs-Via-Erp", std::to_string(vo.via_erp));
    if (vo.depth) {
      res.set_header("X-Odgs-Depth", to_string(r.depth_kind));
      res.set_header("X-Odgs-Depth-Statistic", splat::to_string(r.depth_statistic));
      res.set_header("X-Odgs-Units", r.output == RenderOutputKind::kDepthPng16 ? "millimetres of map units, 0 = no depth"
                                                                                 : "map units, 0 = no depth");
    }
  }

  void install_routes() {
    server.new_task_queue = [n = opt.http_threads] { return new httplib::ThreadPool(static_cast<std::size_t>(n)); };
    server.set_payload_max_length(opt.limits.max_body_bytes);
    // httplib's default sets SO_REUSEPORT, with which a second service binds the same port
    // and the kernel splits the requests between two maps. SO_REUSEADDR alone still allows a
    // restart while old connections sit in TIME_WAIT, and refuses a port that is listening.
    // Headers and body go out in two writes: with Nagle the body waits for the client's
    // delayed ACK (40 ms on Linux, measured as +40 ms on every answer by bench_serve).
    server.set_tcp_nodelay(true);
    server.set_socket_options([](socket_t sock) {
      int yes = 1;
      setsockopt(sock, SOL_SOCKET, SO_REUSEADDR, &yes, sizeof(yes));
    });
    // Every request first lowers its HTTP thread to handler_nice (once per thread).
    server.set_pre_routing_handler([nice = opt.handler_nice](const httplib::Request&, httplib::Response&) {
      lower_this_thread(nice);
      return httplib::Server::HandlerResponse::Unhandled;
    });
    server.Get("/", [](const httplib::Request&, httplib::Response& res) {
      res.set_content(viewer_page_html(), "text/html; charset=utf-8");
    });
    server.Get("/map", [this](const httplib::Request&, httplib::Response& res) { get_map(res); });
    server.Get("/status", [this](const httplib::Request&, httplib::Response& res) { get_status(res); });
    server.Get("/path", [this](const httplib::Request&, httplib::Response& res) { get_path(res); });
    server.Post("/render", [this](const httplib::Request& req, httplib::Response& res) { post_render(req, res); });
    for (const char* path : {"/", "/map", "/status", "/path", "/render"}) {
      const std::string allowed = std::string(path) == "/render" ? "POST" : "GET";
      auto wrong_method = [allowed](const httplib::Request& req, httplib::Response& res) {
        res.set_header("Allow", allowed);
        reply_error(res, 405, req.method + " " + req.path + " is not supported (use " + allowed + ")");
      };
      if (allowed == "GET") server.Post(path, wrong_method), server.Put(path, wrong_method), server.Delete(path, wrong_method);
      else server.Get(path, wrong_method), server.Put(path, wrong_method), server.Delete(path, wrong_method);
    }
    server.set_exception_handler([](const httplib::Request&, httplib::Response& res, std::exception_ptr ep) {
      std::string what = "unknown error";
      try {
        std::rethrow_exception(ep);
      } catch (const std::exception& e) {
        what = e.what();
      } catch (...) {
      }
      // InputError from rendering is the request's fault (e.g. a camera the map cannot draw).
      reply_error(res, 500, "render failed: " + what);
    });
    server.set_error_handler([](const httplib::Request& req, httplib::Response& res) {
      if (!res.body.empty()) return;  // a handler already said why
      if (res.status == 404) reply_error(res, 404, "no such path " + req.path + " (GET /, /map, /status, /path; POST /render)");
      else if (res.status == 413) reply_error(res, 413, "request body too large");
      else reply_error(res, res.status, "HTTP error " + std::to_string(res.status));
    });
    server.set_logger([this](const httplib::Request& req, const httplib::Response& res) {
      ++n_requests;
      if (res.status >= 400) ++n_errors;
      if (!opt.quiet)
        std::fprintf(stderr, "[serve] %s %s -> %d %s\n", req.method.c_str(), req.path.c_str(), res.status,
                     res.status >= 400 ? res.body.substr(0, res.body.find('\n')).c_str() : "");
    });
  }
};

RenderService::RenderService(std::shared_ptr<const MapPublisher> maps, const RenderServiceOptions& options) {
  options.check();
  if (!maps) throw InputError("render service: no map publisher");
  splat::make_rasterizer(options.backend);  // a bad backend name fails here, not per request
  impl_ = std::make_unique<Impl>(std::move(maps), options);
}

RenderService::~RenderService() { stop(); }

int RenderService::start() {
  if (impl_->thread.joinable()) return port_;
  impl_->install_routes();
  const RenderServiceOptions& o = impl_->opt;
  if (o.port == 0) {
    port_ = impl_->server.bind_to_any_port(o.bind);
    if (port_ < 0) throw InputError("render service: cannot bind " + o.bind + " (any port)");
  } else {
    if (!impl_->server.bind_to_port(o.bind, o.port))
      throw InputError("render service: cannot bind " + o.bind + ":" + std::to_string(o.port) +
                       " (in use, or not an address of this machine)");
    port_ = o.port;
  }
  if (!is_loopback_address(o.bind))
    std::fprintf(stderr, "[serve] warning: listening on %s, beyond loopback: anyone who reaches it can read the map\n",
                 o.bind.c_str());
  impl_->listen_returned = false;
  impl_->thread = std::thread([this] {
    impl_->server.listen_after_bind();
    impl_->listen_returned = true;
  });
  // httplib's stop() does nothing until the listening thread runs: a stop() right after
  // start() (Ctrl-C at once, a short mapping run) would leave that thread in accept() for good.
  while (!impl_->server.is_running() && !impl_->listen_returned) std::this_thread::sleep_for(std::chrono::milliseconds(1));
  return port_;
}

void RenderService::stop() {
  if (!impl_ || !impl_->thread.joinable()) return;
  impl_->server.stop();
  impl_->thread.join();
}

std::uint64_t RenderService::requests() const { return impl_->n_requests.load(); }
std::uint64_t RenderService::errors() const { return impl_->n_errors.load(); }

}  // namespace odgs::runtime
