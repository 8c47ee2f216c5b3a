#include "odgs/splat/dataset.h"

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <opencv2/imgproc.hpp>

#include "odgs/capture/error.h"
#include "odgs/capture/log_io.h"
#include "odgs/capture/resample.h"
#include "odgs/capture/trajectory_io.h"

namespace odgs::splat {

namespace fs = std::filesystem;

CameraMode parse_camera_mode(const std::string& name) {
  if (name == "erp") return CameraMode::kErp;
  if (name == "cubemap") return CameraMode::kCubemap;
  throw InputError("camera model '" + name + "' is not one of: erp, cubemap");
}

const char* to_string(CameraMode mode) { return mode == CameraMode::kErp ? "erp" : "cubemap"; }

void DatasetOptions::check() const {
  if (hold_out_every < 0 || hold_out_every == 1) throw InputError("train.hold_out_every must be 0 (none) or >= 2 (--hold-out-every)");
  if (cubemap_face_size < 0) throw InputError("train.cubemap_face_size must be >= 0");
  if (!(trajectory_max_dt > 0)) throw InputError("train.trajectory_max_dt must be > 0");
  if (downscale < 1 || downscale > 64) throw InputError("train.downscale must be in [1, 64] (--downscale), got " + std::to_string(downscale));
}

bool is_held_out(std::size_t index, int hold_out_every) {
  return hold_out_every > 0 && index % static_cast<std::size_t>(hold_out_every) == 0;
}

View view_from_frame(const Frame& frame, const Pose& T_wc) {
  const std::string what = frame.name.empty() ? "frame " + std::to_string(frame.sequence) : frame.name;
  if (!frame.camera) throw InputError(what + ": frame has no camera model");
  if (frame.image.empty() || frame.image.type() != CV_8UC3) throw InputError(what + ": frame image is empty or not 8-bit BGR");
  if (frame.image.cols != frame.camera->width() || frame.image.rows != frame.camera->height())
    throw InputError(what + ": image is " + std::to_string(frame.image.cols) + "x" + std::to_string(frame.image.rows) +
                     " but its camera is " + frame.camera->describe());
  if (!T_wc.is_finite()) throw InputError(what + ": pose is not finite");
  View v;
  v.name = frame.name.empty() ? std::to_string(frame.sequence) + ".png" : frame.name;
  v.camera = frame.camera;
  v.T_wc = T_wc;
  v.rgb = bgr8_to_rgb(frame.image);
  v.frame = static_cast<int>(frame.sequence);
  return v;
}

std::vector<float> bgr8_to_rgb(const cv::Mat& bgr) {
  if (bgr.type() != CV_8UC3) throw std::invalid_argument("bgr8_to_rgb: need CV_8UC3");
  std::vector<float> out(static_cast<std::size_t>(bgr.rows) * bgr.cols * 3);
  for (int y = 0; y < bgr.rows; ++y) {
    const uchar* row = bgr.ptr<uchar>(y);
    float* dst = out.data() + static_cast<std::size_t>(y) * bgr.cols * 3;
    for (int x = 0; x < bgr.cols; ++x)
      for (int c = 0; c < 3; ++c) dst[x * 3 + c] = row[x * 3 + 2 - c] / 255.0f;
  }
  return out;
}

cv::Mat rgb_to_bgr8(const float* rgb, int width, int height) {
  cv::Mat out(height, width, CV_8UC3);
  for (int y = 0; y < height; ++y) {
    uchar* row = out.ptr<uchar>(y);
    const float* src = rgb + static_cast<std::size_t>(y) * width * 3;
    for (int x = 0; x < width; ++x)
      for (int c = 0; c < 3; ++c) {
        const float v = std::min(1.0f, std::max(0.0f, src[x * 3 + 2 - c]));
        row[x * 3 + c] = static_cast<uchar>(std::lround(v * 255.0f));
      }
  }
  return out;
}

cv::Mat rgb_to_mat32(const float* rgb, int width, int height) {
  cv::Mat out(height, width, CV_32FC3);
  std::copy(rgb, rgb + static_cast<std::size_t>(width) * height * 3, out.ptr<float>(0));
  return out;
}

float camera_extent(const std::vector<View>& views) {
  if (views.empty()) return 0.0f;
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (const auto& v : views) mean += v.T_wc.t;
  mean /= static_cast<double>(views.size());
  double r = 0.0;
  for (const auto& v : views) r = std::max(r, (v.T_wc.t - mean).norm());
  return static_cast<float>(1.1 * r);
}

namespace {
// The upper median of a non-empty vector (reorders it).
float upper_median(std::vector<float>* v) {
  std::nth_element(v->begin(), v->begin() + static_cast<std::ptrdiff_t>(v->size() / 2), v->end());
  return (*v)[v->size() / 2];
}
}  // namespace

float scene_depth(const std::vector<View>& views) {
  std::vector<float> per_view, ranges;
  for (const View& v : views) {
    if (v.depth_points.empty()) continue;
    ranges.clear();
    for (const Eigen::Vector3f& p : v.depth_points) ranges.push_back(p.norm());
    per_view.push_back(upper_median(&ranges));
  }
  return per_view.empty() ? 0.0f : upper_median(&per_view);
}

Eigen::AlignedBox3f camera_bounds(const std::vector<View>& views) {
  Eigen::AlignedBox3f box;
  for (const auto& v : views) box.extend(v.T_wc.t.cast<float>());
  return box;
}

namespace {

// The six cube faces of one ERP frame as training views.
void add_cube_faces(const View& erp_view, const cv::Mat& bgr, int face_size, std::vector<View>* out) {
  const auto faces = erp_to_cubemap(bgr, face_size);
  const auto cam = std::make_shared<Pinhole>(cube_face_camera(face_size));
  const std::string stem = fs::path(erp_view.name).stem().string();
  for (int f = 0; f < kNumCubeFaces; ++f) {
    View v;
    v.name = stem + "_" + to_string(static_cast<CubeFace>(f)) + ".png";
    v.camera = cam;
    v.R_frame_cam = cube_face_rotation(static_cast<CubeFace>(f));
    v.T_wc = erp_view.T_wc * Pose(Eigen::Quaterniond(v.R_frame_cam), Eigen::Vector3d::Zero());
    v.rgb = bgr8_to_rgb(faces[f]);
    v.frame = erp_view.frame;
    v.face = f;
    out->push_back(std::move(v));
  }
}

// The frame reduced by options.downscale (area averaging), after a divisibility check.
cv::Mat downscaled(const cv::Mat& bgr, const std::string& path, int factor) {
  if (factor == 1) return bgr;
  if (bgr.cols % factor != 0 || bgr.rows % factor != 0)
    throw InputError(path, 0, "image is " + std::to_string(bgr.cols) + "x" + std::to_string(bgr.rows) +
                                  ", not divisible by --downscale " + std::to_string(factor));
  cv::Mat out;
  cv::resize(bgr, out, cv::Size(bgr.cols / factor, bgr.rows / factor), 0, 0, cv::INTER_AREA);
  return out;
}

void add_frame(Dataset* ds, View view, const cv::Mat& bgr, std::size_t index, const DatasetOptions& options) {
  if (is_held_out(index, options.hold_out_every)) {
    view.rgb = bgr8_to_rgb(bgr);
    ds->test.push_back(std::move(view));
  } else if (ds->mode == CameraMode::kCubemap) {
    add_cube_faces(view, bgr, ds->face_size, &ds->train);
  } else {
    view.rgb = bgr8_to_rgb(bgr);
    ds->train.push_back(std::move(view));
  }
}

Dataset load_log(const std::string& dir, const DatasetOptions& options) {
  LogReadOptions ro;
  ro.quat_order = options.quat_order;
  const Log360 log = read_log(dir, ro);
  if (log.frames.empty()) throw InputError(dir, 0, "log has no images");
  std::vector<std::optional<Pose>> poses(log.frames.size());
  if (!options.trajectory.empty()) {
    const auto tum = read_tum(options.trajectory, options.quat_order);
    if (tum.empty()) throw InputError(options.trajectory, 0, "trajectory has no poses");
    for (std::size_t i = 0; i < log.frames.size(); ++i) {
      const double t = log.frames[i].timestamp;
      const StampedPose* best = nearest_pose(tum, t, options.trajectory_max_dt);
      if (!best)
        throw InputError(options.trajectory, 0,
                         "no pose within " + std::to_string(options.trajectory_max_dt) + " s of frame " +
                             log.frames[i].name + " (timestamp " + std::to_string(t) + ")");
      poses[i] = best->T_wc;
    }
  } else {
    std::vector<std::string> missing;
    for (std::size_t i = 0; i < log.frames.size(); ++i) {
      poses[i] = log.frames[i].T_wc;
      if (!poses[i]) missing.push_back(log.frames[i].name);
    }
    if (!missing.empty()) {
      std::string list;
      for (std::size_t k = 0; k < std::min<std::size_t>(5, missing.size()); ++k) list += (k ? ", " : "") + missing[k];
      if (missing.size() > 5) list += ", ...";
      throw InputError((fs::path(dir) / "gt.txt").string(), 0,
                       std::to_string(missing.size()) + " of " + std::to_string(log.frames.size()) +
                           " frames have no pose (" + list + "); give --trajectory or complete gt.txt");
    }
  }
  Dataset ds;
  ds.source = dir;
  ds.kind = "360vo";
  const int d = options.downscale;  // checked here: the shared camera is built before any image loads
  if (log.width % d != 0 || log.height % d != 0)
    throw InputError(dir, 0, "frames are " + std::to_string(log.width) + "x" + std::to_string(log.height) +
                                 ", not divisible by --downscale " + std::to_string(d));
  ds.width = log.width / d;
  ds.height = log.height / d;
  ds.erp = true;
  ds.mode = options.camera_mode;
  ds.face_size = options.cubemap_face_size > 0 ? options.cubemap_face_size : std::max(8, ds.width / 4);
  ds.num_frames = log.frames.size();
  const auto cam = std::make_shared<Equirectangular>(ds.width, ds.height);
  for (std::size_t i = 0; i < log.frames.size(); ++i) {
    const cv::Mat bgr = downscaled(read_image_checked(log.frames[i].image_path, log.width, log.height),
                                   log.frames[i].image_path, d);
    View v;
    v.name = log.frames[i].name;
    v.camera = cam;
    v.T_wc = *poses[i];
    v.frame = static_cast<int>(i);
    add_frame(&ds, std::move(v), bgr, i, options);
  }
  for (std::size_t k = 0; k < log.views.size(); ++k) {
    const PerspectiveView& pv = log.views[k];
    View v;
    v.name = pv.name;
    v.camera = std::make_shared<Pinhole>(pv.camera);
    v.T_wc = pv.T_wc;
    v.rgb = bgr8_to_rgb(read_image_checked(pv.image_path, pv.camera.width(), pv.camera.height()));
    v.frame = -1;  // the ERP frame it was taken with (its exposure is the view's), if the log has it
    for (std::size_t i = 0; i < log.frames.size() && v.frame < 0; ++i)
      if (log.frames[i].frame_id == pv.frame_id) v.frame = static_cast<int>(i);
    ds.persp.push_back(std::move(v));
  }
  return ds;
}

double json_double(const YAML::Node& n, const std::string& file, const std::string& field) {
  try {
    return n.as<double>();
  } catch (const YAML::Exception&) {
    throw InputError(file, n.Mark().line + 1, "field '" + field + "' must be a number");
  }
}

// Per-frame value, falling back to the top level.
YAML::Node lookup(const YAML::Node& frame, const YAML::Node& root, const std::string& key) {
  if (frame[key]) return frame[key];
  return root[key];
}

// A string field (a path, a model name); a list or a mapping where a string belongs is an error.
std::string json_string(const YAML::Node& n, const std::string& file, const std::string& field) {
  if (!n.IsScalar()) throw InputError(file, n.Mark().line + 1, "field '" + field + "' must be a string");
  return n.as<std::string>();
}

// An image size field: a whole number in [1, 65535] (the cast to int must not overflow).
int json_size(const YAML::Node& n, const std::string& file, const std::string& field) {
  const double v = json_double(n, file, field);
  if (!(v >= 1 && v <= 65535) || v != std::floor(v))
    throw InputError(file, n.Mark().line + 1, "field '" + field + "' must be a whole number of pixels in [1, 65535]");
  return static_cast<int>(v);
}

Dataset load_transforms_document(const std::string& path, const YAML::Node& root, const DatasetOptions& options);

Dataset load_transforms(const std::string& path, const DatasetOptions& options) {
  YAML::Node root;
  try {
    root = YAML::LoadFile(path);
  } catch (const YAML::BadFile&) {
    throw InputError(path, 0, "cannot open transforms.json");
  } catch (const YAML::Exception& e) {
    throw InputError(path, e.mark.line + 1, std::string("JSON syntax error: ") + e.msg);
  }
  if (!root.IsMap()) throw InputError(path, 0, "transforms.json must be a JSON object with a 'frames' list");
  try {
    return load_transforms_document(path, root, options);
  } catch (const YAML::Exception& e) {
    // A node of the wrong kind where the loader expected a scalar, list or mapping.
    throw InputError(path, e.mark.line + 1, std::string("unexpected structure: ") + e.msg);
  }
}

Dataset load_transforms_document(const std::string& path, const YAML::Node& root, const DatasetOptions& options) {
  const YAML::Node frames = root["frames"];
  if (!frames || !frames.IsSequence() || frames.size() == 0) throw InputError(path, 0, "field 'frames' is missing or empty");
  const fs::path base = fs::path(path).parent_path();
  Dataset ds;
  ds.source = path;
  ds.kind = "transforms.json";
  ds.mode = options.camera_mode;
  ds.num_frames = frames.size();
  if (root["ply_file_path"]) ds.init_ply = (base / json_string(root["ply_file_path"], path, "ply_file_path")).string();
  const Eigen::Matrix3d gl_to_cv = Eigen::Vector3d(1, -1, -1).asDiagonal();
  for (std::size_t i = 0; i < frames.size(); ++i) {
    const YAML::Node f = frames[i];
    const std::string where = "frames[" + std::to_string(i) + "]";
    if (!f.IsMap()) throw InputError(path, f.Mark().line + 1, where + " must be an object");
    if (!f["file_path"]) throw InputError(path, f.Mark().line + 1, where + ".file_path is missing");
    const std::string model_name =
        lookup(f, root, "camera_model") ? json_string(lookup(f, root, "camera_model"), path, "camera_model") : "OPENCV";
    auto num = [&](const std::string& key, bool required) {
      const YAML::Node n = lookup(f, root, key);
      if (!n) {
        if (required) throw InputError(path, f.Mark().line + 1, where + ": field '" + key + "' is missing (per frame or top level)");
        return 0.0;
      }
      return json_double(n, path, key);
    };
    for (const char* k : {"k1", "k2", "k3", "k4", "p1", "p2"})
      if (num(k, false) != 0.0)
        throw InputError(path, f.Mark().line + 1, where + ": distortion '" + std::string(k) + "' is not supported (undistort first)");
    const std::string image_path = (base / json_string(f["file_path"], path, where + ".file_path")).string();
    const cv::Mat full = read_image_checked(image_path);
    const int w_full = lookup(f, root, "w") ? json_size(lookup(f, root, "w"), path, "w") : full.cols;
    const int h_full = lookup(f, root, "h") ? json_size(lookup(f, root, "h"), path, "h") : full.rows;
    if (w_full != full.cols || h_full != full.rows)
      throw InputError(image_path, 0, "image is " + std::to_string(full.cols) + "x" + std::to_string(full.rows) +
                                          " but transforms.json says " + std::to_string(w_full) + "x" + std::to_string(h_full));
    const cv::Mat bgr = downscaled(full, image_path, options.downscale);
    const int w = bgr.cols, h = bgr.rows;
    const double scale = 1.0 / options.downscale;  // pixel centres at +0.5: intrinsics scale exactly
    View v;
    v.name = fs::path(image_path).filename().string();
    v.frame = static_cast<int>(i);
    if (model_name == "EQUIRECTANGULAR") {
      try {
        v.camera = std::make_shared<Equirectangular>(w, h);
      } catch (const InputError& e) {
        throw InputError(image_path, 0, e.what());
      }
    } else if (model_name == "PINHOLE" || model_name == "OPENCV" || model_name == "SIMPLE_PINHOLE") {
      if (options.camera_mode == CameraMode::kCubemap)
        throw InputError(path, 0, "--camera-model cubemap needs EQUIRECTANGULAR frames, this data set is " + model_name);
      const double fx = num("fl_x", true);
      const double fy = lookup(f, root, "fl_y") ? num("fl_y", true) : fx;
      try {
        v.camera = std::make_shared<Pinhole>(fx * scale, fy * scale, num("cx", true) * scale, num("cy", true) * scale, w, h);
      } catch (const InputError& e) {
        throw InputError(path, f.Mark().line + 1, where + ": " + e.what());
      }
    } else {
      throw InputError(path, f.Mark().line + 1, where + ": camera_model '" + model_name +
                                                   "' is not supported (PINHOLE, OPENCV without distortion, EQUIRECTANGULAR)");
    }
    const YAML::Node tm = f["transform_matrix"];
    if (!tm || !tm.IsSequence() || tm.size() < 3)
      throw InputError(path, f.Mark().line + 1, where + ".transform_matrix must be a 4x4 (or 3x4) matrix");
    Eigen::Matrix4d T = Eigen::Matrix4d::Identity();
    for (int r = 0; r < 3; ++r) {
      if (!tm[r].IsSequence() || tm[r].size() != 4)
        throw InputError(path, tm.Mark().line + 1, where + ".transform_matrix row " + std::to_string(r) + " must have 4 numbers");
      for (int c = 0; c < 4; ++c) T(r, c) = json_double(tm[r][c], path, where + ".transform_matrix");
    }
    // OpenGL/Blender camera (x right, y up, z back) -> OpenCV (x right, y down, z forward).
    Eigen::Matrix3d R = T.block<3, 3>(0, 0) * gl_to_cv;
    const double det = R.determinant();
    const double off_orthonormal = (R.transpose() * R - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff();
    if (!(std::abs(det - 1.0) < 1e-3) || !(off_orthonormal < 1e-3))
      throw InputError(path, tm.Mark().line + 1, where + ".transform_matrix rotation is not orthonormal (det " +
                                                   std::to_string(det) + ", |R^T R - I| " + std::to_string(off_orthonormal) + ")");
    if (!T.block<3, 1>(0, 3).allFinite())
      throw InputError(path, tm.Mark().line + 1, where + ".transform_matrix translation is not finite");
    v.T_wc = Pose(Eigen::Quaterniond(R), T.block<3, 1>(0, 3));
    if (i == 0) {
      ds.width = w, ds.height = h;
      ds.erp = v.is_erp();
      ds.face_size = options.cubemap_face_size > 0 ? options.cubemap_face_size : std::max(8, w / 4);
    } else if (v.is_erp() != ds.erp) {
      throw InputError(path, f.Mark().line + 1, where + ": mixing ERP and pinhole frames is not supported");
    }
    add_frame(&ds, std::move(v), bgr, i, options);
  }
  return ds;
}

}  // namespace

Dataset load_dataset(const std::string& path, const DatasetOptions& options) {
  options.check();
  if (!fs::exists(path)) throw InputError(path, 0, "data set does not exist");
  Dataset ds;
  if (fs::is_regular_file(path) && fs::path(path).extension() == ".json") {
    ds = load_transforms(path, options);
  } else if (fs::is_directory(path) && !fs::exists(fs::path(path) / "gt.txt") && fs::exists(fs::path(path) / "transforms.json")) {
    ds = load_transforms((fs::path(path) / "transforms.json").string(), options);
  } else {
    ds = load_log(path, options);
  }
  if (ds.train.empty()) throw InputError(path, 0, "no training frames after the hold-out split");
  return ds;
}

}  // namespace odgs::splat
