// Fuzz target: the render service's request parser (parse_render_request), the text a
// network client controls. Any input is either a BadRequest (a one-line 400 message) or a
// request the service can render at once: a unit quaternion, finite translation, a camera
// within the limits, z-depth only for a pinhole.
#include <cmath>
#include <string>

#include "fuzz_util.h"
#include "render_request.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace odgs;
  using namespace odgs::runtime;
  const std::string body(reinterpret_cast<const char*>(data), size);
  RequestLimits limits;
  limits.max_side = 4096;  // the limits are honoured whatever they are
  limits.max_pixels = 2048LL * 2048;
  RenderRequest r;
  try {
    r = parse_render_request(body, limits);
  } catch (const BadRequest& e) {
    const std::string what = e.what();
    if (what.empty() || what.find('\n') != std::string::npos) fuzz::finding("render_request", "not a one-line message: " + what);
    return 0;
  }
  if (!r.camera) fuzz::finding("render_request", "accepted without a camera");
  const long long w = r.camera->width(), h = r.camera->height();
  if (w < 1 || h < 1 || w > limits.max_side || h > limits.max_side || w * h > limits.max_pixels)
    fuzz::finding("render_request", "camera " + std::to_string(w) + "x" + std::to_string(h) + " beyond the limits");
  if (!r.T_wc.t.allFinite() || !r.T_wc.q.coeffs().allFinite() || std::abs(r.T_wc.q.norm() - 1.0) > 1e-6)
    fuzz::finding("render_request", "accepted a pose that is not finite and unit");
  if (!(r.min_alpha > 0 && r.min_alpha <= 1)) fuzz::finding("render_request", "min_alpha out of (0, 1]");
  if (r.depth_kind == DepthKind::kZ && r.camera->type() != CameraType::kPinhole &&
      (r.output == RenderOutputKind::kDepthPng16 || r.output == RenderOutputKind::kDepthF32))
    fuzz::finding("render_request", "z-depth accepted for a non-pinhole camera");
  return 0;
}
