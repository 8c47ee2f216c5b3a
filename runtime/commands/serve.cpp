// odgs serve: the render service over a saved map (GET /map, POST /render; render_service.h).
#include <nlohmann/json.hpp>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <thread>

#include "command.h"
#include "map_publisher.h"
#include "odgs/capture/error.h"
#include "odgs/capture/trajectory_io.h"
#include "odgs/splat/ply.h"
#include "render_service.h"
#include "stop_signal.h"

namespace {

using namespace odgs::runtime;

// The scale a mapping node wrote into the report.json beside its map.ply, when there is one.
MapScale scale_from_report(const std::filesystem::path& map) {
  const std::filesystem::path report = map.parent_path() / "report.json";
  std::ifstream in(report);
  if (!in) return MapScale::kUnknown;
  const nlohmann::json j = nlohmann::json::parse(in, nullptr, false);
  if (j.is_discarded() || !j.contains("scale") || !j["scale"].is_object() || !j["scale"].contains("metric") ||
      !j["scale"]["metric"].is_boolean())
    return MapScale::kUnknown;
  return j["scale"]["metric"].get<bool>() ? MapScale::kMetric : MapScale::kArbitrary;
}

// The camera centres of trajectory.tum and keyframes/keyframes.tum beside a node's map, when
// there (the viewer's top view); a missing or unreadable file gives none.
CameraPath path_beside(const std::filesystem::path& map) {
  CameraPath path;
  auto centres = [](const std::filesystem::path& file, std::vector<Eigen::Vector3d>* out) {
    std::error_code ec;
    if (!std::filesystem::is_regular_file(file, ec)) return;
    try {
      for (const odgs::StampedPose& p : odgs::read_trajectory(file.string())) out->push_back(p.T_wc.t);
    } catch (const odgs::InputError& e) {
      std::cerr << "odgs serve: warning: no camera path from " << e.what() << "\n";
    }
  };
  centres(map.parent_path() / "trajectory.tum", &path.frames);
  centres(map.parent_path() / "keyframes" / "keyframes.tum", &path.keyframes);
  return path;
}

std::filesystem::file_time_type modified(const std::string& file) {
  std::error_code ec;
  const auto t = std::filesystem::last_write_time(file, ec);
  return ec ? std::filesystem::file_time_type::min() : t;
}

MapScale parse_scale(const std::string& s) {
  if (s == "metric") return MapScale::kMetric;
  if (s == "arbitrary") return MapScale::kArbitrary;
  if (s == "unknown") return MapScale::kUnknown;
  throw odgs::InputError("--scale: unknown value '" + s + "' (metric, arbitrary or unknown)");
}

int run_serve(Args& a) {
  const std::string map = a.require("map");
  RenderServiceOptions o;
  o.port = static_cast<int>(a.get_int("port", o.port, 0, 65535));
  o.bind = a.get("bind", o.bind);
  o.backend = a.get("backend", o.backend);
  o.render_threads = static_cast<int>(a.get_int("threads", 0, 0, 1024));
  o.max_concurrent_renders = static_cast<int>(a.get_int("max-concurrent", o.max_concurrent_renders, 1, 64));
  o.via_erp = static_cast<float>(a.get_double("via-erp", o.via_erp));
  o.quiet = a.flag("quiet");
  const std::string scale_flag = a.get("scale", "");
  const bool watch = a.flag("watch");
  a.finish();
  o.check();
  const MapScale scale = scale_flag.empty() ? scale_from_report(map) : parse_scale(scale_flag);
  auto publisher = std::make_shared<MapPublisher>();
  auto load = [&] {
    const odgs::splat::GaussianModel model = odgs::splat::load_gaussian_ply(map);
    publisher->publish(model, scale, map, 0, /*final=*/!watch, path_beside(map));
    return model.size();
  };
  std::filesystem::file_time_type loaded_at = modified(map);
  const std::size_t n = load();
  RenderService service(publisher, o);
  SignalStopGuard guard;
  const int port = service.start();
  std::cerr << "odgs serve: " << n << " Gaussians from " << map << " (scale " << to_string(scale) << ")"
            << (watch ? ", reloaded when it changes" : "") << "\n"
            << "odgs serve: listening on http://" << o.bind << ":" << port
            << "  (GET / viewer, /map, /status, /path; POST /render; Ctrl-C stops)" << std::endl;
  while (!guard.token().stop_requested()) {
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
    if (!watch || modified(map) == loaded_at) continue;
    // The node replaces its map atomically (rename), so a changed file is a whole map; a
    // file that does not load (a copy in progress) keeps the last map and is tried again.
    const auto t = modified(map);
    try {
      const std::size_t m = load();
      loaded_at = t;
      std::cerr << "odgs serve: reloaded " << map << ": " << m << " Gaussians, revision " << publisher->revision()
                << std::endl;
    } catch (const odgs::InputError& e) {
      std::cerr << "odgs serve: warning: keeping revision " << publisher->revision() << ": " << e.what() << std::endl;
      std::this_thread::sleep_for(std::chrono::milliseconds(500));
    }
  }
  service.stop();
  std::cout << "odgs serve: stopped after " << service.requests() << " requests (" << service.errors()
            << " refused)" << std::endl;
  return 0;
}

}  // namespace

ODGS_COMMAND(odgs::runtime::Command{
    "serve", "serve renders of a map over HTTP (RGB, depth, alpha) for navigation",
    "odgs serve --map M.ply [--port P=8090] [--bind 127.0.0.1] [--threads N] [--max-concurrent K=2]\n"
    "           [--backend NAME] [--scale metric|arbitrary|unknown] [--via-erp S=0] [--watch] [--quiet]\n"
    "  GET  /        viewer page: progress, top view of the cameras, a render you steer (drag, WASD)\n"
    "  GET  /map     JSON metadata: num_gaussians, bounds, sh degree, scale, revision, source\n"
    "  GET  /status  JSON progress; GET /path: camera centres (trajectory.tum beside the map)\n"
    "  POST /render  JSON {\"T_wc\": {\"t\": [x,y,z], \"q\": [qx,qy,qz,qw]},\n"
    "                      \"camera\": {\"model\": \"pinhole\", \"fx\", \"fy\", \"cx\", \"cy\", \"width\", \"height\"}\n"
    "                                | {\"model\": \"erp\", \"width\": W},\n"
    "                      \"output\": \"rgb\" | \"depth16\" | \"depth32\" | \"alpha\" | \"rgbd32\",\n"
    "                      \"depth\": \"range\" | \"z\",\n"
    "                      \"min_alpha\": 0.5, \"via_erp\": S}\n"
    "                or {\"pose\": [tx,ty,tz,qx,qy,qz,qw], \"pinhole\": [fx,fy,cx,cy,w,h] | \"erp\": W, ...}\n"
    "                -> PNG (rgb, alpha; depth16: uint16 millimetres, 0 = no depth) or raw float32\n"
    "                   (depth32, little endian, row-major); rgbd32: raw RGB8 then that float32 depth,\n"
    "                   one render; headers X-Odgs-Revision, -Width, -Height\n"
    "  --port     0 = any free port (printed: 'listening on http://ADDRESS:PORT' on stderr)\n"
    "  --watch    reload the map when the file changes (a new revision; a node's atomic saves)\n"
    "  --bind     loopback by default; another address serves the map to the network (warned)\n"
    "  --via-erp  pinhole requests without \"via_erp\" render through an ERP image of S x their pixels\n"
    "             per radian at the same pose, resampled (0 = each Gaussian's pinhole projection);\n"
    "             maps fitted to ERP frames look better so (~4x the time); header X-Odgs-Via-Erp\n"
    "  --scale    what GET /map says of the map's units (default: report.json beside the map, else unknown)\n"
    "  Limits: width and height <= 8192, width x height <= 4096 x 4096, body <= 64 KiB (413 above).",
    [](Args& a) -> int { return run_serve(a); }});
