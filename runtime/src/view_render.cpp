// Views of a map for navigation: see view_render.h.
#include "view_render.h"

#include <opencv2/imgcodecs.hpp>

#include <cmath>
#include <cstring>

#include "odgs/capture/error.h"
#include "odgs/splat/dataset.h"
#include "odgs/splat/erp_view.h"

namespace odgs::runtime {

const char* to_string(DepthKind kind) { return kind == DepthKind::kZ ? "z" : "range"; }

DepthKind parse_depth_kind(const std::string& text, const std::string& what) {
  if (text == "range") return DepthKind::kRange;
  if (text == "z") return DepthKind::kZ;
  throw InputError(what + ": unknown depth kind '" + text + "' (range or z)");
}

void ViewRenderOptions::check() const {
  if (!(min_alpha > 0.0f && min_alpha <= 1.0f)) throw InputError("min_alpha must be in (0, 1]");
  if (threads < 0) throw InputError("threads must be >= 0");
  if (sh_degree < -1 || sh_degree > 3) throw InputError("sh_degree must be -1 (the model's) or 0..3");
  for (float b : background)
    if (!(b >= 0.0f && b <= 1.0f)) throw InputError("background must be in [0, 1]");
  if (!(via_erp >= 0.0f && via_erp <= splat::kMaxViaErpScale))
    throw InputError("via_erp must be in [0, " + std::to_string(static_cast<int>(splat::kMaxViaErpScale)) + "] (0 = off)");
}

namespace {

// Depth of each pixel of the chosen statistic (radial), converted to z along the pixel's
// ray when asked.
cv::Mat depth_image(const splat::RenderOutput& r, const CameraModel& camera, const ViewRenderOptions& o) {
  const std::vector<float> range = splat::view_depth(r, o.depth_statistic, o.min_alpha);
  cv::Mat depth(r.height, r.width, CV_32FC1, cv::Scalar(0));
  for (int y = 0; y < r.height; ++y) {
    float* row = depth.ptr<float>(y);
    for (int x = 0; x < r.width; ++x) {
      float d = range[static_cast<std::size_t>(y) * r.width + x];
      if (!(d > 0)) continue;
      if (o.depth_kind == DepthKind::kZ) d *= static_cast<float>(camera.unproject({x + 0.5, y + 0.5}).z());
      row[x] = std::isfinite(d) && d > 0 ? d : 0.0f;
    }
  }
  return depth;
}

}  // namespace

ViewImages render_view(splat::Rasterizer& rasterizer, const splat::GaussianModel& model, const CameraModel& camera,
                       const Pose& T_wc, const ViewRenderOptions& o) {
  o.check();
  if (o.depth && o.depth_kind == DepthKind::kZ && camera.type() != CameraType::kPinhole)
    throw InputError("z-depth needs a pinhole camera (an equirectangular view has rays behind the camera): use range");
  if (!T_wc.is_finite()) throw InputError("the pose is not finite");
  splat::RenderOptions ro;
  ro.threads = o.threads;
  ro.render_depth = false;
  if (o.depth) splat::request_depth(o.depth_statistic, &ro);
  ro.background = o.background;
  splat::RenderOutput r;
  const bool via_erp = o.via_erp > 0.0f && camera.type() == CameraType::kPinhole;
  // The low-pass filter of the pixels the map was fitted to, at least 0.3 px^2 of the camera
  // rendered (the view's; through an ERP render_pinhole_via_erp matches it to the ERP's);
  // unknown: 0.3 px^2 of the view.
  const double fitted = model.fitted_pixels_per_radian > 0 ? model.fitted_pixels_per_radian
                                                           : splat::pixels_per_radian(camera);
  auto render = [&](const splat::GaussianModel& m) {
    if (!via_erp) {
      ro.dilation = splat::matched_dilation(fitted, camera, ro.dilation);
      return rasterizer.forward(m, camera, T_wc, ro, &r);
    }
    splat::render_pinhole_via_erp(rasterizer, m, static_cast<const Pinhole&>(camera), T_wc, o.via_erp, ro, &r);
  };
  if (o.sh_degree >= 0 && o.sh_degree != model.active_sh_degree) {
    splat::GaussianModel m = model;  // a copy: the caller's model may be shared
    m.active_sh_degree = std::min(o.sh_degree, m.max_sh_degree);
    render(m);
  } else {
    render(model);
  }
  ViewImages v;
  v.visible = r.stats.visible;
  v.bgr = splat::rgb_to_bgr8(r.rgb.data(), r.width, r.height);
  v.alpha = cv::Mat(r.height, r.width, CV_32FC1, r.alpha.data()).clone();
  if (o.depth) v.depth = depth_image(r, camera, o);
  return v;
}

std::string encode_png(const cv::Mat& image) {
  std::vector<uchar> buf;
  if (!cv::imencode(".png", image, buf)) throw InputError("cannot encode a PNG of this image");
  return std::string(buf.begin(), buf.end());
}

cv::Mat depth_to_mm16(const cv::Mat& depth) {
  CV_Assert(depth.type() == CV_32FC1);
  cv::Mat mm(depth.size(), CV_16UC1);
  for (int y = 0; y < depth.rows; ++y) {
    const float* d = depth.ptr<float>(y);
    std::uint16_t* m = mm.ptr<std::uint16_t>(y);
    for (int x = 0; x < depth.cols; ++x) {
      const double v = std::round(static_cast<double>(d[x]) * 1000.0);
      m[x] = !(v > 0) ? 0 : v >= 65535.0 ? 65535 : static_cast<std::uint16_t>(v);
    }
  }
  return mm;
}

cv::Mat alpha_to_8bit(const cv::Mat& alpha) {
  cv::Mat a8;
  alpha.convertTo(a8, CV_8UC1, 255.0);  // rounds and saturates
  return a8;
}

std::string rgb_bytes(const cv::Mat& bgr) {
  CV_Assert(bgr.type() == CV_8UC3);
  std::string bytes(bgr.total() * 3, '\0');
  for (int y = 0; y < bgr.rows; ++y) {
    const cv::Vec3b* row = bgr.ptr<cv::Vec3b>(y);
    char* out = bytes.data() + static_cast<std::size_t>(y) * bgr.cols * 3;
    for (int x = 0; x < bgr.cols; ++x) out[3 * x] = row[x][2], out[3 * x + 1] = row[x][1], out[3 * x + 2] = row[x][0];
  }
  return bytes;
}

std::string float_image_bytes(const cv::Mat& image) {
  CV_Assert(image.type() == CV_32FC1);
  static_assert(__BYTE_ORDER__ == __ORDER_LITTLE_ENDIAN__, "raw float32 output assumes a little-endian host");
  std::string bytes(image.total() * sizeof(float), '\0');
  for (int y = 0; y < image.rows; ++y)
    std::memcpy(bytes.data() + static_cast<std::size_t>(y) * image.cols * sizeof(float), image.ptr<float>(y),
                image.cols * sizeof(float));
  return bytes;
}

Json depth_sidecar(const ViewImages& view, const ViewRenderOptions& o) {
  Json j;
  j["width"] = view.depth.cols;
  j["height"] = view.depth.rows;
  j["dtype"] = "float32";
  j["byte_order"] = "little";
  j["layout"] = "row-major, no header";
  j["depth"] = to_string(o.depth_kind);
  j["statistic"] = splat::to_string(o.depth_statistic);
  j["units"] = "map units (metres when the map is metric)";
  j["no_depth_value"] = 0;
  j["min_alpha"] = o.min_alpha;
  return j;
}

}  // namespace odgs::runtime
