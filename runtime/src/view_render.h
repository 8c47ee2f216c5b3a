#pragma once
// Views of a map for navigation (`odgs render`, `odgs serve`): colour, depth and alpha from
// one pose and camera, and their file encodings. Depth is the rasterizer's median radial
// distance (where the ray's transmittance crosses 0.5; splat::kNavigationDepth) or its
// expected one (depth / alpha), in map units (metres when the map is metric), or its z
// component for a pinhole camera; pixels the map leaves below min_alpha (median: below 0.5)
// have no depth (0 in every encoding).
#include <opencv2/core.hpp>

#include <array>
#include <cstddef>
#include <string>

#include "json.h"
#include "odgs/capture/camera_model.h"
#include "odgs/capture/pose.h"
#include "odgs/splat/gaussian_model.h"
#include "odgs/splat/rasterizer.h"

namespace odgs::runtime {

enum class DepthKind {
  kRange,  // distance from the camera centre along the pixel's ray
  kZ,      // distance along the optical axis (range * cos of the ray's angle to it); pinhole only
};
const char* to_string(DepthKind kind);
// "range" or "z"; otherwise InputError naming `what` (the flag or field).
DepthKind parse_depth_kind(const std::string& text, const std::string& what);

struct ViewRenderOptions {
  bool depth = false;                // render depth too
  DepthKind depth_kind = DepthKind::kRange;
  splat::DepthStatistic depth_statistic = splat::kNavigationDepth;
  float min_alpha = 0.5f;            // less accumulated alpha: no depth there
  int threads = 0;                   // rasterizer threads (0 = all cores)
  int sh_degree = -1;                // -1: the model's active degree
  std::array<float, 3> background{0, 0, 0};
  // Pinhole views only: 0 = each Gaussian's pinhole projection; s > 0 = through an ERP render
  // with s x the view's pixels per radian at the same pose, resampled (splat/erp_view.h; the
  // maps fitted to ERP frames render their perspective views better so, ~4x the time). The
  // ERP render's filter matches the view's pixel size. An ERP view renders directly either way.
  float via_erp = 0.0f;
  void check() const;                // throws InputError naming the field
};

struct ViewImages {
  cv::Mat bgr;    // CV_8UC3
  cv::Mat alpha;  // CV_32FC1 in [0, 1]
  cv::Mat depth;  // CV_32FC1 map units, 0 = no depth; empty unless options.depth
  std::size_t visible = 0;  // Gaussians that touched the image
};

// Renders one view. Throws InputError for z-depth of an ERP camera (rays behind the camera
// have no positive z), for invalid options and for a via-ERP image over kMaxImageSide.
ViewImages render_view(splat::Rasterizer& rasterizer, const splat::GaussianModel& model, const CameraModel& camera,
                       const Pose& T_wc, const ViewRenderOptions& options);

// PNG bytes of an 8-bit (1 or 3 channel) or 16-bit image.
std::string encode_png(const cv::Mat& image);
// 16-bit depth in millimetres (map units * 1000, rounded; 0 = no depth, values beyond
// 65.535 m saturate at 65535).
cv::Mat depth_to_mm16(const cv::Mat& depth);
// 8-bit alpha (alpha * 255, rounded).
cv::Mat alpha_to_8bit(const cv::Mat& alpha);
// Raw RGB8 of a CV_8UC3 BGR image, row-major, no header.
std::string rgb_bytes(const cv::Mat& bgr);
// Raw float32 little-endian, row-major, no header (the sidecar says the size).
std::string float_image_bytes(const cv::Mat& image);
// The sidecar of a raw float32 depth image: width, height, dtype, byte order, kind,
// statistic, units, what 0 means.
Json depth_sidecar(const ViewImages& view, const ViewRenderOptions& options);

}  // namespace odgs::runtime
