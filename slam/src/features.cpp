#include "odgs/slam/features.h"

#include <opencv2/features2d.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cstring>
#include <cmath>

#include "odgs/capture/conventions.h"
#include "odgs/capture/error.h"
#include "odgs/capture/resample.h"

namespace odgs::slam {

FeatureDetector parse_feature_detector(const std::string& name) {
  if (name == "erp") return FeatureDetector::kErp;
  if (name == "cube") return FeatureDetector::kCube;
  throw InputError("slam.features.detector", 0, "unknown detector '" + name + "' (expected erp | cube)");
}

const char* to_string(FeatureDetector d) { return d == FeatureDetector::kErp ? "erp" : "cube"; }

void FeatureOptions::check() const {
  if (max_features < 10) throw InputError("slam.features", 0, "max_features must be >= 10");
  if (fast_threshold < 1 || fast_threshold > 100) throw InputError("slam.features", 0, "fast_threshold must be in [1, 100]");
  if (pyramid_levels < 1 || pyramid_levels > 8) throw InputError("slam.features", 0, "pyramid_levels must be in [1, 8]");
  if (!(scale_factor > 1.0 && scale_factor < 2.0)) throw InputError("slam.features", 0, "scale_factor must be in (1, 2)");
  if (grid_cell_px < 4) throw InputError("slam.features", 0, "grid_cell_px must be >= 4");
  if (!(max_abs_lat_deg > 10 && max_abs_lat_deg <= 90)) throw InputError("slam.features", 0, "max_abs_lat_deg must be in (10, 90]");
  if (!(mask_top_fraction >= 0 && mask_bottom_fraction >= 0 && mask_top_fraction + mask_bottom_fraction < 0.9))
    throw InputError("slam.features", 0, "mask_top_fraction / mask_bottom_fraction must be >= 0 and sum < 0.9");
}

int hamming32(const std::uint8_t* a, const std::uint8_t* b) {
  std::uint64_t x[4], y[4];
  std::memcpy(x, a, 32);
  std::memcpy(y, b, 32);
  return __builtin_popcountll(x[0] ^ y[0]) + __builtin_popcountll(x[1] ^ y[1]) + __builtin_popcountll(x[2] ^ y[2]) +
         __builtin_popcountll(x[3] ^ y[3]);
}

namespace {

// Keeps the strongest keypoints per grid cell so features cover the whole sphere.
std::vector<int> bucket(const std::vector<cv::KeyPoint>& kps, const std::vector<cv::Point2f>& erp, int W, int H,
                        int cell, int max_features) {
  const int cols = (W + cell - 1) / cell, rows = (H + cell - 1) / cell;
  std::vector<int> order(kps.size());
  for (std::size_t i = 0; i < order.size(); ++i) order[i] = static_cast<int>(i);
  std::stable_sort(order.begin(), order.end(), [&](int a, int b) { return kps[a].response > kps[b].response; });
  // Round-robin over ranks: first the best of every cell, then the second best, ...
  std::vector<std::vector<int>> per_cell(static_cast<std::size_t>(cols) * rows);
  for (int i : order) {
    const int cx = std::clamp(static_cast<int>(erp[i].x) / cell, 0, cols - 1);
    const int cy = std::clamp(static_cast<int>(erp[i].y) / cell, 0, rows - 1);
    per_cell[static_cast<std::size_t>(cy) * cols + cx].push_back(i);
  }
  std::vector<int> keep;
  for (std::size_t rank = 0; keep.size() < static_cast<std::size_t>(max_features); ++rank) {
    bool any = false;
    std::vector<int> level;
    for (const auto& c : per_cell)
      if (rank < c.size()) {
        level.push_back(c[rank]);
        any = true;
      }
    if (!any) break;
    std::stable_sort(level.begin(), level.end(), [&](int a, int b) { return kps[a].response > kps[b].response; });
    for (int i : level) {
      if (keep.size() >= static_cast<std::size_t>(max_features)) break;
      keep.push_back(i);
    }
  }
  return keep;
}

bool latitude_ok(double v, int H, const FeatureOptions& o) {
  const double lat = (0.5 - v / H) * 180.0;
  if (std::abs(lat) > o.max_abs_lat_deg) return false;
  if (v < o.mask_top_fraction * H) return false;
  if (v >= (1.0 - o.mask_bottom_fraction) * H) return false;
  return true;
}

void finish(const cv::Mat& bgr, const Equirectangular& camera, FrameFeatures* f) {
  f->bearings.resize(f->pixels.size());
  f->rgb.resize(f->pixels.size());
  for (std::size_t i = 0; i < f->pixels.size(); ++i) {
    f->bearings[i] = camera.unproject(Eigen::Vector2d(f->pixels[i].x, f->pixels[i].y));
    const int x = std::clamp(static_cast<int>(f->pixels[i].x), 0, bgr.cols - 1);
    const int y = std::clamp(static_cast<int>(f->pixels[i].y), 0, bgr.rows - 1);
    const cv::Vec3b c = bgr.at<cv::Vec3b>(y, x);
    f->rgb[i] = Eigen::Vector3f(c[2], c[1], c[0]) / 255.0f;
  }
}

FrameFeatures extract_erp(const cv::Mat& bgr, const Equirectangular& camera, const FeatureOptions& o) {
  const int W = bgr.cols, H = bgr.rows;
  cv::Mat gray;
  cv::cvtColor(bgr, gray, cv::COLOR_BGR2GRAY);
  // ORB ignores a border of edgeThreshold (scaled per level): pad u with the wrapped image.
  const int edge = 19;
  const int pad = static_cast<int>(std::ceil(edge * std::pow(o.scale_factor, o.pyramid_levels - 1))) + 2;
  // Vertical padding reflects (the poles are masked anyway).
  cv::Mat padded, vpad;
  cv::copyMakeBorder(gray, vpad, pad, pad, 0, 0, cv::BORDER_REFLECT_101);
  cv::copyMakeBorder(vpad, padded, 0, 0, pad, pad, cv::BORDER_WRAP);
  cv::Ptr<cv::ORB> orb = cv::ORB::create(o.max_features * 3, static_cast<float>(o.scale_factor), o.pyramid_levels, edge,
                                         0, 2, cv::ORB::HARRIS_SCORE, 31, o.fast_threshold);
  std::vector<cv::KeyPoint> raw;
  orb->detect(padded, raw);
  std::vector<cv::KeyPoint> kps;
  std::vector<cv::Point2f> erp;
  for (const auto& k : raw) {
    const double u = k.pt.x - pad, v = k.pt.y - pad;
    if (u < 0 || u >= W || v < 0 || v >= H) continue;  // duplicates in the padding
    if (!latitude_ok(v, H, o)) continue;
    kps.push_back(k);
    erp.emplace_back(static_cast<float>(u), static_cast<float>(v));
  }
  const int cell = std::max(4, o.grid_cell_px * W / 512);
  const std::vector<int> keep = bucket(kps, erp, W, H, cell, o.max_features);
  std::vector<cv::KeyPoint> selected;
  for (int i : keep) selected.push_back(kps[i]);
  cv::Mat desc;
  orb->compute(padded, selected, desc);  // may drop keypoints: re-derive ERP pixels after
  FrameFeatures f;
  f.width = W;
  f.height = H;
  for (std::size_t i = 0; i < selected.size(); ++i) {
    f.pixels.emplace_back(selected[i].pt.x - pad, selected[i].pt.y - pad);
    f.octaves.push_back(selected[i].octave);
  }
  f.descriptors = desc;
  finish(bgr, camera, &f);
  return f;
}

FrameFeatures extract_cube(const cv::Mat& bgr, const Equirectangular& camera, const FeatureOptions& o) {
  const int W = bgr.cols, H = bgr.rows;
  const int size = W / 4;
  const auto faces = erp_to_cubemap(bgr, size);
  const Pinhole face_cam = cube_face_camera(size);
  const int edge = 15;
  cv::Ptr<cv::ORB> orb = cv::ORB::create(o.max_features, static_cast<float>(o.scale_factor), o.pyramid_levels, edge, 0, 2,
                                         cv::ORB::HARRIS_SCORE, 31, o.fast_threshold);
  std::vector<cv::KeyPoint> all;
  std::vector<cv::Point2f> erp;
  std::vector<int> face_of;
  std::vector<cv::Mat> face_gray(kNumCubeFaces);
  for (int fi = 0; fi < kNumCubeFaces; ++fi) {
    cv::cvtColor(faces[fi], face_gray[fi], cv::COLOR_BGR2GRAY);
    std::vector<cv::KeyPoint> kps;
    orb->detect(face_gray[fi], kps);
    const Eigen::Matrix3d R = cube_face_rotation(static_cast<CubeFace>(fi));
    for (const auto& k : kps) {
      const Eigen::Vector3d d = R * face_cam.unproject(Eigen::Vector2d(k.pt.x, k.pt.y));
      Eigen::Vector2d px;
      camera.project(d, &px);
      px.x() = wrap_erp_u(px.x(), W);
      if (!latitude_ok(px.y(), H, o)) continue;
      all.push_back(k);
      erp.emplace_back(static_cast<float>(px.x()), static_cast<float>(px.y()));
      face_of.push_back(fi);
    }
  }
  const int cell = std::max(4, o.grid_cell_px * W / 512);
  const std::vector<int> keep = bucket(all, erp, W, H, cell, o.max_features);
  FrameFeatures f;
  f.width = W;
  f.height = H;
  std::vector<cv::Mat> rows;
  for (int fi = 0; fi < kNumCubeFaces; ++fi) {
    std::vector<cv::KeyPoint> sel;
    for (int i : keep)
      if (face_of[i] == fi) sel.push_back(all[i]);
    if (sel.empty()) continue;
    cv::Mat desc;
    orb->compute(face_gray[fi], sel, desc);
    const Eigen::Matrix3d R = cube_face_rotation(static_cast<CubeFace>(fi));
    for (std::size_t i = 0; i < sel.size(); ++i) {
      const Eigen::Vector3d d = R * face_cam.unproject(Eigen::Vector2d(sel[i].pt.x, sel[i].pt.y));
      Eigen::Vector2d px;
      camera.project(d, &px);
      f.pixels.emplace_back(static_cast<float>(wrap_erp_u(px.x(), W)), static_cast<float>(px.y()));
      f.octaves.push_back(sel[i].octave);
      rows.push_back(desc.row(static_cast<int>(i)));
    }
  }
  if (!rows.empty()) cv::vconcat(rows, f.descriptors);
  finish(bgr, camera, &f);
  return f;
}

}  // namespace

FrameFeatures extract_features(const cv::Mat& bgr, const Equirectangular& camera, const FeatureOptions& options) {
  options.check();
  if (bgr.empty() || bgr.type() != CV_8UC3) throw InputError("extract_features", 0, "image must be CV_8UC3 BGR");
  if (bgr.cols != camera.width() || bgr.rows != camera.height())
    throw InputError("extract_features", 0, "image size differs from the camera model");
  return options.detector == FeatureDetector::kErp ? extract_erp(bgr, camera, options)
                                                   : extract_cube(bgr, camera, options);
}

std::vector<DescriptorMatch> match_descriptors(const cv::Mat& a, const cv::Mat& b, int max_distance, double ratio,
                                               bool mutual, const std::vector<bool>& a_mask,
                                               const std::vector<bool>& b_mask) {
  std::vector<DescriptorMatch> out;
  if (a.empty() || b.empty()) return out;
  const int na = a.rows, nb = b.rows;
  std::vector<int> best_a(na, -1), dist_a(na, 1 << 20);
  std::vector<int> best_b(nb, -1), dist_b(nb, 1 << 20);
  std::vector<int> second_a(na, 1 << 20);
  for (int i = 0; i < na; ++i) {
    if (!a_mask.empty() && !a_mask[i]) continue;
    const std::uint8_t* da = a.ptr<std::uint8_t>(i);
    for (int j = 0; j < nb; ++j) {
      if (!b_mask.empty() && !b_mask[j]) continue;
      const int d = hamming32(da, b.ptr<std::uint8_t>(j));
      if (d < dist_a[i]) {
        second_a[i] = dist_a[i];
        dist_a[i] = d;
        best_a[i] = j;
      } else if (d < second_a[i]) {
        second_a[i] = d;
      }
      if (d < dist_b[j]) {
        dist_b[j] = d;
        best_b[j] = i;
      }
    }
  }
  for (int i = 0; i < na; ++i) {
    const int j = best_a[i];
    if (j < 0 || dist_a[i] > max_distance) continue;
    if (dist_a[i] >= ratio * second_a[i]) continue;
    if (mutual && best_b[j] != i) continue;
    out.push_back({i, j, dist_a[i]});
  }
  return out;
}

KeypointGrid::KeypointGrid(const FrameFeatures& features, int cell_px) : features_(&features), cell_(cell_px) {
  cols_ = (features.width + cell_ - 1) / cell_;
  rows_ = (features.height + cell_ - 1) / cell_;
  cells_.resize(static_cast<std::size_t>(cols_) * rows_);
  for (std::size_t i = 0; i < features.pixels.size(); ++i) {
    const int cx = std::clamp(static_cast<int>(features.pixels[i].x) / cell_, 0, cols_ - 1);
    const int cy = std::clamp(static_cast<int>(features.pixels[i].y) / cell_, 0, rows_ - 1);
    cells_[static_cast<std::size_t>(cy) * cols_ + cx].push_back(static_cast<int>(i));
  }
}

void KeypointGrid::query(double u, double v, double radius_px, std::vector<int>* out) const {
  out->clear();
  const int W = features_->width;
  const int y0 = std::max(0, static_cast<int>(std::floor((v - radius_px) / cell_)));
  const int y1 = std::min(rows_ - 1, static_cast<int>(std::floor((v + radius_px) / cell_)));
  const int x0 = static_cast<int>(std::floor((u - radius_px) / cell_));
  const int x1 = static_cast<int>(std::floor((u + radius_px) / cell_));
  const int span = std::min(x1 - x0 + 1, cols_);
  const double r2 = radius_px * radius_px;
  for (int cy = y0; cy <= y1; ++cy)
    for (int k = 0; k < span; ++k) {
      const int cx = ((x0 + k) % cols_ + cols_) % cols_;  // wrap across the seam
      for (int i : cells_[static_cast<std::size_t>(cy) * cols_ + cx]) {
        const double du = wrap_erp_dx(static_cast<double>(features_->pixels[i].x) - u, W);
        const double dv = features_->pixels[i].y - v;
        if (du * du + dv * dv <= r2) out->push_back(i);
      }
    }
}

}  // namespace odgs::slam
