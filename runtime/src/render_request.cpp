// Parsing and checking of render requests: see render_request.h.
#include "render_request.h"

#include <nlohmann/json.hpp>

#include <cmath>
#include <set>

#include "odgs/capture/error.h"
#include "odgs/splat/erp_view.h"

namespace odgs::runtime {

const char* to_string(RenderOutputKind kind) {
  switch (kind) {
    case RenderOutputKind::kRgb: return "rgb";
    case RenderOutputKind::kDepthPng16: return "depth16";
    case RenderOutputKind::kDepthF32: return "depth32";
    case RenderOutputKind::kAlpha: return "alpha";
    case RenderOutputKind::kRgbDepth: return "rgbd32";
  }
  return "?";
}

bool needs_depth(RenderOutputKind kind) {
  return kind == RenderOutputKind::kDepthPng16 || kind == RenderOutputKind::kDepthF32 || kind == RenderOutputKind::kRgbDepth;
}

namespace {

using nlohmann::json;

[[noreturn]] void bad(const std::string& msg) { throw BadRequest(msg); }

void only_keys(const json& j, const std::string& where, const std::set<std::string>& allowed) {
  for (auto it = j.begin(); it != j.end(); ++it)
    if (!allowed.count(it.key())) bad(where + ": unknown key '" + it.key() + "'");
}

const json& member(const json& j, const std::string& key, const std::string& where) {
  const auto it = j.find(key);
  if (it == j.end()) bad(where + ": missing '" + key + "'");
  return *it;
}

double finite_number(const json& j, const std::string& what) {
  if (!j.is_number()) bad(what + " must be a number");
  const double v = j.get<double>();
  if (!std::isfinite(v)) bad(what + " must be finite");
  return v;
}

std::vector<double> number_array(const json& j, std::size_t n, const std::string& what) {
  if (!j.is_array() || j.size() != n) bad(what + " must be an array of " + std::to_string(n) + " numbers");
  std::vector<double> v;
  for (std::size_t i = 0; i < n; ++i) v.push_back(finite_number(j[i], what + "[" + std::to_string(i) + "]"));
  return v;
}

int image_side(const json& j, const std::string& what, const RequestLimits& limits) {
  const double v = finite_number(j, what);
  if (v != std::floor(v) || v < 1 || v > limits.max_side)
    bad(what + " must be a whole number in [1, " + std::to_string(limits.max_side) + "]");
  return static_cast<int>(v);
}

Pose make_pose(const std::vector<double>& t, const std::vector<double>& q, const std::string& what, double tolerance) {
  // Checked here: Pose normalises whatever it is given.
  const double norm = std::sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
  if (std::abs(norm - 1.0) > tolerance) bad(what + " is not a unit quaternion (|q| = " + std::to_string(norm) + ")");
  return {Eigen::Quaterniond(q[3], q[0], q[1], q[2]), Eigen::Vector3d(t[0], t[1], t[2])};
}

Pose parse_pose(const json& j, double tolerance) {
  if (!j.is_object()) bad("T_wc must be an object {\"t\": [x, y, z], \"q\": [qx, qy, qz, qw]}");
  only_keys(j, "T_wc", {"t", "q"});
  const std::vector<double> t = number_array(member(j, "t", "T_wc"), 3, "T_wc.t");
  const std::vector<double> q = number_array(member(j, "q", "T_wc"), 4, "T_wc.q");
  return make_pose(t, q, "T_wc.q", tolerance);
}

// "pose": [tx, ty, tz, qx, qy, qz, qw] (the TUM order).
Pose parse_flat_pose(const json& j, double tolerance) {
  const std::vector<double> v = number_array(j, 7, "pose");
  return make_pose({v[0], v[1], v[2]}, {v[3], v[4], v[5], v[6]}, "pose[3..6]", tolerance);
}

void check_pixels(int w, int h, const std::string& what, const RequestLimits& limits) {
  if (static_cast<long long>(w) * h > limits.max_pixels)
    bad(what + ": width x height over the limit of " + std::to_string(limits.max_pixels) + " pixels");
}

std::shared_ptr<const CameraModel> make_erp(const json& width, const std::string& what, const RequestLimits& limits) {
  const int w = image_side(width, what, limits);
  if (w % 2 || w < 2) bad(what + " of an erp camera must be even and >= 2");
  check_pixels(w, w / 2, what, limits);
  return std::make_shared<Equirectangular>(w, w / 2);
}

std::shared_ptr<const CameraModel> make_pinhole(const json& fx, const json& fy, const json& cx, const json& cy,
                                                const json& width, const json& height, const std::string& what,
                                                const RequestLimits& limits) {
  const double f[4] = {finite_number(fx, what + ".fx"), finite_number(fy, what + ".fy"), finite_number(cx, what + ".cx"),
                       finite_number(cy, what + ".cy")};
  if (!(f[0] > 0) || !(f[1] > 0)) bad(what + ": fx and fy must be > 0");
  const int w = image_side(width, what + ".width", limits), h = image_side(height, what + ".height", limits);
  check_pixels(w, h, what, limits);
  return std::make_shared<Pinhole>(f[0], f[1], f[2], f[3], w, h);
}

// "pinhole": [fx, fy, cx, cy, width, height].
std::shared_ptr<const CameraModel> parse_flat_pinhole(const json& j, const RequestLimits& limits) {
  if (!j.is_array() || j.size() != 6) bad("pinhole must be an array [fx, fy, cx, cy, width, height]");
  return make_pinhole(j[0], j[1], j[2], j[3], j[4], j[5], "pinhole", limits);
}

std::shared_ptr<const CameraModel> parse_camera(const json& j, const RequestLimits& limits) {
  if (!j.is_object()) bad("camera must be an object with a \"model\" (pinhole or erp)");
  const json& model = member(j, "model", "camera");
  if (!model.is_string()) bad("camera.model must be \"pinhole\" or \"erp\"");
  const std::string m = model.get<std::string>();
  if (m == "erp") {
    only_keys(j, "camera (erp)", {"model", "width"});
    return make_erp(member(j, "width", "camera"), "camera.width", limits);
  }
  if (m == "pinhole") {
    only_keys(j, "camera (pinhole)", {"model", "fx", "fy", "cx", "cy", "width", "height"});
    auto f = [&](const char* k) -> const json& { return member(j, k, "camera"); };
    return make_pinhole(f("fx"), f("fy"), f("cx"), f("cy"), f("width"), f("height"), "camera", limits);
  }
  bad("camera.model '" + m + "' is unknown (pinhole or erp)");
}

RenderOutputKind parse_output(const json& j) {
  if (!j.is_string()) bad("output must be a string: rgb, depth16, depth32, alpha or rgbd32");
  const std::string s = j.get<std::string>();
  for (RenderOutputKind k : {RenderOutputKind::kRgb, RenderOutputKind::kDepthPng16, RenderOutputKind::kDepthF32,
                             RenderOutputKind::kAlpha, RenderOutputKind::kRgbDepth})
    if (s == to_string(k)) return k;
  bad("output '" + s + "' is unknown (rgb, depth16, depth32, alpha or rgbd32)");
}

}  // namespace

RenderRequest parse_render_request(const std::string& body, const RequestLimits& limits) {
  if (body.size() > limits.max_body_bytes) bad("request body over " + std::to_string(limits.max_body_bytes) + " bytes");
  const json j = json::parse(body, nullptr, /*allow_exceptions=*/false);
  if (j.is_discarded()) bad("request body is not valid JSON");
  if (!j.is_object()) bad("request body must be a JSON object");
  only_keys(j, "request", {"T_wc", "pose", "camera", "pinhole", "erp", "output", "depth", "depth_statistic", "min_alpha", "via_erp"});
  RenderRequest r;
  // Two spellings of each: the objects (self-describing) and the flat arrays (compact).
  if (j.contains("T_wc") == j.contains("pose")) bad("request: give the pose as \"T_wc\" or as \"pose\", once");
  r.T_wc = j.contains("T_wc") ? parse_pose(j["T_wc"], limits.quaternion_tolerance)
                              : parse_flat_pose(j["pose"], limits.quaternion_tolerance);
  if (int(j.contains("camera")) + int(j.contains("pinhole")) + int(j.contains("erp")) != 1)
    bad("request: give the camera as one of \"camera\", \"pinhole\" or \"erp\"");
  if (j.contains("camera")) r.camera = parse_camera(j["camera"], limits);
  else if (j.contains("pinhole")) r.camera = parse_flat_pinhole(j["pinhole"], limits);
  else r.camera = make_erp(j["erp"], "erp", limits);
  if (j.contains("output")) r.output = parse_output(j["output"]);
  if (j.contains("depth")) {
    if (!j["depth"].is_string()) bad("depth must be \"range\" or \"z\"");
    const std::string d = j["depth"].get<std::string>();
    if (d == "range") r.depth_kind = DepthKind::kRange;
    else if (d == "z") r.depth_kind = DepthKind::kZ;
    else bad("depth '" + d + "' is unknown (range or z)");
  }
  if (j.contains("depth_statistic")) {
    if (!j["depth_statistic"].is_string()) bad("depth_statistic must be \"median\" or \"expected\"");
    try {  // the one parser of the names; its InputError becomes a 400
      r.depth_statistic = splat::parse_depth_statistic(j["depth_statistic"].get<std::string>(), "depth_statistic");
    } catch (const InputError& e) {
      bad(e.what());
    }
  }
  if (j.contains("min_alpha")) {
    const double a = finite_number(j["min_alpha"], "min_alpha");
    if (!(a > 0 && a <= 1)) bad("min_alpha must be in (0, 1]");
    r.min_alpha = static_cast<float>(a);
  }
  if (j.contains("via_erp")) {
    const double s = finite_number(j["via_erp"], "via_erp");
    if (!(s >= 0 && s <= splat::kMaxViaErpScale))
      bad("via_erp must be in [0, " + std::to_string(static_cast<int>(splat::kMaxViaErpScale)) + "] (0 = direct)");
    r.via_erp = static_cast<float>(s);
  }
  if (needs_depth(r.output) && r.depth_kind == DepthKind::kZ && r.camera->type() != CameraType::kPinhole)
    bad("depth z needs a pinhole camera (an erp view has rays behind the camera): use range");
  return r;
}

void check_via_erp_size(const CameraModel& camera, float via_erp, const RequestLimits& limits) {
  if (!(via_erp > 0) || camera.type() != CameraType::kPinhole) return;
  Equirectangular erp(2, 1);
  try {
    erp = splat::via_erp_camera(static_cast<const Pinhole&>(camera), via_erp);
  } catch (const InputError& e) {
    bad(e.what());
  }
  if (erp.width() > limits.max_side || static_cast<long long>(erp.width()) * erp.height() > limits.max_pixels)
    bad("via_erp " + std::to_string(via_erp) + ": this pinhole view renders through a " + std::to_string(erp.width()) +
        " x " + std::to_string(erp.height()) + " ERP image, over the limit of " + std::to_string(limits.max_pixels) +
        " pixels (" + std::to_string(limits.max_side) + " a side): lower via_erp or the focal length");
}

}  // namespace odgs::runtime
