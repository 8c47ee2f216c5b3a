#pragma once
// The map's render service for navigation stacks: HTTP on loopback by default
// (cpp-httplib), answering from the latest MapPublisher snapshot.
//   GET  /        the viewer page (viewer_page.h): progress, top view, a render to steer
//   GET  /map     JSON: num_gaussians, bounds, sh degree, scale (metric | arbitrary | unknown),
//                 revision, source, iterations, final
//   GET  /status  JSON: the writer's progress (RenderServiceOptions::status) and the revision
//   GET  /path    JSON: camera centres of the frames and keyframes behind the snapshot
//   POST /render  JSON body (render_request.h) -> the image: rgb / alpha as PNG, depth16 as a
//                 16-bit PNG in millimetres, depth32 as raw float32 (little endian,
//                 row-major). Headers: X-Odgs-Revision (the snapshot that answered),
//                 X-Odgs-Width, X-Odgs-Height, X-Odgs-Depth (range | z), X-Odgs-Units,
//                 X-Odgs-Visible (Gaussians), X-Odgs-Render-Ms.
// Bad requests get 4xx with a one-line text/plain message (400 malformed or out of limits,
// 404 unknown path, 405 wrong method, 413 body too large, 503 no map published yet); the
// service never renders a request it has not fully checked.
#include <cstdint>
#include <functional>
#include <memory>
#include <string>

#include "json.h"
#include "map_publisher.h"
#include "render_request.h"

namespace odgs::runtime {

struct RenderServiceOptions {
  std::string bind = "127.0.0.1";   // loopback unless asked otherwise
  int port = 8090;                  // 0 = any free port (start() returns it)
  std::string backend = "auto";     // rasterizer backend of the renders
  int render_threads = 0;           // rasterizer threads per render (0 = all cores)
  int max_concurrent_renders = 2;   // more requests wait (bounds memory: one large view is ~100 MB)
  int http_threads = 8;             // connections handled at once
  // Niceness (0..19) the HTTP threads take on before they answer (Linux: per thread), so a
  // busy service yields the cores to the threads that must keep up (the node's tracking);
  // 0 = unchanged. Renders on extra rasterizer threads (render_threads > 1) are not lowered.
  int handler_nice = 0;
  RequestLimits limits;
  // Pinhole requests without "via_erp": 0 = direct, s > 0 = through an ERP render of s x the
  // view's pixels per radian (ViewRenderOptions::via_erp).
  float via_erp = 0.0f;
  bool quiet = false;               // no line on stderr per request
  // The writer's progress for GET /status (frames, tracking state, FPS, ...); called on an
  // HTTP thread, so it must only read what is safe to read there. Empty: {"mode": "map file"}.
  std::function<Json()> status;
  void check() const;               // throws InputError naming the field
};

// True for 127.0.0.0/8, ::1 and "localhost".
bool is_loopback_address(const std::string& host);

class RenderService {
 public:
  RenderService(std::shared_ptr<const MapPublisher> maps, const RenderServiceOptions& options);
  ~RenderService();  // stops
  RenderService(const RenderService&) = delete;
  RenderService& operator=(const RenderService&) = delete;

  // Binds and serves on a thread of its own; returns the port. Throws InputError when the
  // address cannot be bound (in use, not an address of this machine).
  int start();
  void stop();
  int port() const { return port_; }
  std::uint64_t requests() const;
  std::uint64_t errors() const;  // 4xx and 5xx answered

  struct Impl;

 private:
  std::unique_ptr<Impl> impl_;
  int port_ = -1;
};

}  // namespace odgs::runtime
