#pragma once
// A render request of the map service (`odgs serve`, `odgs map --serve`), parsed from JSON
// and checked against stated limits before any rendering. Body (POST /render):
//   {"T_wc": {"t": [x, y, z], "q": [qx, qy, qz, qw]},       camera-to-world, OpenCV axes
//    "camera": {"model": "pinhole", "fx": .., "fy": .., "cx": .., "cy": .., "width": .., "height": ..}
//            | {"model": "erp", "width": W},                 W x W/2 equirectangular
//    "output": "rgb" | "depth16" | "depth32" | "alpha" | "rgbd32",   optional, default rgb
//    "depth": "range" | "z",                                 optional, default range
//    "depth_statistic": "median" | "expected",               optional, default median
//    "min_alpha": 0.5,                                       optional, (0, 1]
//    "via_erp": 2}                                           optional, pinhole only: through an ERP
//                                                            render of 2x its pixels per radian
//                                                            (0 = direct; default: the service's)
// or, compactly: "pose": [tx, ty, tz, qx, qy, qz, qw] for T_wc, and "pinhole": [fx, fy, cx,
// cy, width, height] or "erp": W for the camera.
// Unknown keys are refused (a typo must not silently render the default).
#include <cstddef>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>

#include "odgs/capture/camera_model.h"
#include "odgs/capture/pose.h"
#include "view_render.h"

namespace odgs::runtime {

// A request the service refuses with 400: what() is one line naming the field.
class BadRequest : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

struct RequestLimits {
  int max_side = 8192;                          // width and height, pixels
  long long max_pixels = 4096LL * 4096;         // width * height
  std::size_t max_body_bytes = 64 * 1024;       // larger bodies get 413
  double quaternion_tolerance = 1e-3;           // | |q| - 1 | above this is refused, as in TUM files
};

enum class RenderOutputKind {
  kRgb,         // "rgb": PNG
  kDepthPng16,  // "depth16": 16-bit PNG, millimetres
  kDepthF32,    // "depth32": raw float32
  kAlpha,       // "alpha": 8-bit PNG
  kRgbDepth,    // "rgbd32": raw RGB8 then raw float32 depth of the same render (one revision)
};
const char* to_string(RenderOutputKind kind);
// The outputs that need the render's depth.
bool needs_depth(RenderOutputKind kind);

struct RenderRequest {
  Pose T_wc;
  std::shared_ptr<const CameraModel> camera;
  RenderOutputKind output = RenderOutputKind::kRgb;
  DepthKind depth_kind = DepthKind::kRange;
  splat::DepthStatistic depth_statistic = splat::kNavigationDepth;
  float min_alpha = 0.5f;
  std::optional<float> via_erp;  // absent: the service's default (RenderServiceOptions::via_erp)
};

// Throws BadRequest (never anything else for any input text).
RenderRequest parse_render_request(const std::string& body, const RequestLimits& limits);
// BadRequest when a pinhole view through an ERP render of `via_erp` x its pixels per radian
// needs an ERP image over the limits (the render's real size, not the view's).
void check_via_erp_size(const CameraModel& camera, float via_erp, const RequestLimits& limits);

}  // namespace odgs::runtime
