#include "odgs/capture/log_io.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <map>
#include <opencv2/imgcodecs.hpp>
#include <sstream>
#include <system_error>

#include "odgs/capture/error.h"
#include "text_rows.h"

namespace odgs {
namespace fs = std::filesystem;

namespace {

bool is_image_file(const fs::path& p) {
  std::string ext = p.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), ::tolower);
  return ext == ".png" || ext == ".jpg" || ext == ".jpeg";
}

// fs::status without std::filesystem exceptions: a name the file system refuses (too long:
// found by fuzz_transforms through a file_path of 4000 bytes) is an InputError naming it.
// A missing file is file_type::not_found.
fs::file_status checked_status(const std::string& path) {
  std::error_code ec;
  const fs::file_status st = fs::status(path, ec);
  if (ec && ec != std::errc::no_such_file_or_directory && ec != std::errc::not_a_directory)
    throw InputError(path, 0, "cannot be read: " + ec.message());
  return st;
}

bool numeric_stem(const std::string& stem, std::int64_t* value) {
  if (stem.empty() || stem.size() > 18) return false;
  for (char c : stem)
    if (c < '0' || c > '9') return false;
  *value = std::stoll(stem);
  return true;
}

Pose parse_pose_columns(const std::string& path, const TextRow& row, std::size_t first, QuatOrder order) {
  Pose p;
  for (int k = 0; k < 3; ++k) p.t[k] = parse_finite(path, row, first + k, "translation");
  double q[4];
  for (int k = 0; k < 4; ++k) q[k] = parse_finite(path, row, first + 3 + k, "quaternion");
  p.q = quaternion_from_file_values(q, order, InputError::format(path, row.line, "pose"));
  return p;
}

// Walks the rows of a "timestamp frame_id ..." file (timestamps.txt, gt.txt): checks the
// column count, strictly increasing timestamps and that each frame_id names an image, then
// calls on_row(row, frame index, timestamp).
template <typename OnRow>
void for_each_timed_row(const std::string& path, std::size_t columns, const char* layout,
                        const std::map<std::int64_t, std::size_t>& index_of_id, const std::string& images_dir,
                        OnRow on_row) {
  double last_t = -INFINITY;
  int last_line = 0;
  for (const TextRow& row : read_text_rows(path)) {
    expect_columns(path, row, columns, layout);
    const double t = parse_finite(path, row, 0, "timestamp");
    const std::int64_t id = parse_integer(path, row, 1, "frame_id");
    if (!(t > last_t)) {
      throw InputError(path, row.line, "timestamp " + row.fields[0] + " does not increase (line " +
                                           std::to_string(last_line) + " has " + std::to_string(last_t) + ")");
    }
    last_t = t;
    last_line = row.line;
    const auto it = index_of_id.find(id);
    if (it == index_of_id.end()) {
      throw InputError(path, row.line, "frame_id " + std::to_string(id) + " has no image in " + images_dir);
    }
    on_row(row, it->second, t);
  }
}

}  // namespace

void LogReadOptions::check() const {
  if (!(fps_without_gt > 0) || !std::isfinite(fps_without_gt)) {
    throw InputError("log read options: fps_without_gt must be a finite number > 0, got " +
                     std::to_string(fps_without_gt));
  }
}

bool Log360::all_frames_have_poses() const {
  return std::all_of(frames.begin(), frames.end(), [](const LogFrame& f) { return f.T_wc.has_value(); });
}

std::shared_ptr<const Equirectangular> Log360::camera() const {
  return std::make_shared<Equirectangular>(width, height);
}

Frame Log360::load_frame(std::size_t i, bool with_depth) const {
  const LogFrame& lf = frames.at(i);
  Frame f;
  f.image = read_image_checked(lf.image_path, width, height);
  f.timestamp = lf.timestamp;
  f.sequence = lf.frame_id;
  f.camera = camera();
  f.name = lf.name;
  f.ground_truth = lf.T_wc;
  if (with_depth && !lf.depth_path.empty()) {
    f.depth = read_depth_png(lf.depth_path);
    if (f.depth.cols != width || f.depth.rows != height)
      throw InputError(lf.depth_path, 0, "depth size differs from the image size");
  }
  return f;
}

cv::Mat read_image_checked(const std::string& path, int expected_width, int expected_height) {
  const fs::file_status st = checked_status(path);
  if (!fs::exists(st)) throw InputError(path, 0, "image file is missing");
  if (fs::is_directory(st)) throw InputError(path, 0, "is a directory, not an image file");
  cv::Mat img = cv::imread(path, cv::IMREAD_COLOR);
  if (img.empty()) throw InputError(path, 0, "image cannot be decoded (corrupt or unsupported format)");
  if (expected_width > 0 && (img.cols != expected_width || img.rows != expected_height)) {
    throw InputError(path, 0,
                     "image is " + std::to_string(img.cols) + "x" + std::to_string(img.rows) + ", expected " +
                         std::to_string(expected_width) + "x" + std::to_string(expected_height));
  }
  return img;
}

cv::Mat read_depth_png(const std::string& path) {
  if (fs::is_directory(checked_status(path))) throw InputError(path, 0, "is a directory, not a depth image");
  cv::Mat raw = cv::imread(path, cv::IMREAD_UNCHANGED);
  if (raw.empty()) throw InputError(path, 0, "depth image missing or unreadable");
  if (raw.type() != CV_16UC1) throw InputError(path, 0, "depth image must be 16-bit single channel (mm)");
  cv::Mat m;
  raw.convertTo(m, CV_32F, 1e-3);
  return m;
}

void write_depth_png(const std::string& path, const cv::Mat& range_m) {
  CV_Assert(range_m.type() == CV_32FC1);
  cv::Mat mm(range_m.size(), CV_16UC1);
  for (int j = 0; j < range_m.rows; ++j) {
    for (int i = 0; i < range_m.cols; ++i) {
      const float r = range_m.at<float>(j, i);
      const double v = std::isfinite(r) && r > 0 ? std::round(r * 1000.0) : 0.0;
      mm.at<std::uint16_t>(j, i) = static_cast<std::uint16_t>(std::min(v, 65535.0));
    }
  }
  if (!cv::imwrite(path, mm)) throw InputError(path, 0, "cannot write depth PNG");
}

namespace {

// The frames of images/ in name order: frame ids from numeric stems (else the index),
// timestamps index / fps until a file sets them, depth/<stem>.png where present.
std::map<std::int64_t, std::size_t> list_frames(const fs::path& root, const LogReadOptions& options, Log360* log) {
  const fs::path images = root / "images";
  std::vector<fs::path> files;
  for (const auto& e : fs::directory_iterator(images))
    if (e.is_regular_file() && is_image_file(e.path())) files.push_back(e.path());
  std::sort(files.begin(), files.end());
  if (files.empty()) throw InputError(images.string(), 0, "no .png/.jpg images");
  bool all_numeric = true;
  std::vector<std::int64_t> ids(files.size());
  for (std::size_t i = 0; i < files.size(); ++i) all_numeric &= numeric_stem(files[i].stem().string(), &ids[i]);
  std::map<std::int64_t, std::size_t> index_of_id;
  for (std::size_t i = 0; i < files.size(); ++i) {
    if (!all_numeric) ids[i] = static_cast<std::int64_t>(i);
    if (!index_of_id.emplace(ids[i], i).second)
      throw InputError(files[i].string(), 0, "two images share frame id " + std::to_string(ids[i]));
    LogFrame f;
    f.name = files[i].filename().string();
    f.image_path = files[i].string();
    f.frame_id = ids[i];
    f.timestamp = static_cast<double>(i) / options.fps_without_gt;
    const fs::path depth = root / "depth" / (files[i].stem().string() + ".png");
    if (fs::exists(depth)) f.depth_path = depth.string();
    log->frames.push_back(f);
  }
  return index_of_id;
}

// Image size from the first frame; W = 2H is the ERP invariant.
void read_image_size(Log360* log) {
  const cv::Mat first = read_image_checked(log->frames[0].image_path);
  log->width = first.cols;
  log->height = first.rows;
  if (log->width != 2 * log->height) {
    throw InputError(log->frames[0].image_path, 0,
                     "ERP image must have width = 2 x height, got " + std::to_string(log->width) + "x" +
                         std::to_string(log->height));
  }
}

// Timestamps from timestamps.txt and poses (with their timestamps) from gt.txt. Marks the
// frames whose time came from a file; returns the file that set the times ("" if none).
std::string read_times_and_poses(const fs::path& root, const LogReadOptions& options,
                                 const std::map<std::int64_t, std::size_t>& index_of_id, Log360* log,
                                 std::vector<bool>* file_time) {
  const std::string images = (root / "images").string();
  file_time->assign(log->frames.size(), false);
  std::string time_source;
  const fs::path times = root / "timestamps.txt";
  if (fs::exists(times)) {
    const std::string path = times.string();
    time_source = path;
    for_each_timed_row(path, 2, "timestamp frame_id", index_of_id, images,
                       [&](const TextRow& row, std::size_t i, double t) {
                         if ((*file_time)[i])
                           throw InputError(path, row.line, "frame_id " + row.fields[1] + " appears twice");
                         (*file_time)[i] = true;
                         log->frames[i].timestamp = t;
                       });
  }
  const fs::path gt = root / "gt.txt";
  if (fs::exists(gt)) {
    const std::string path = gt.string();
    for_each_timed_row(path, 9, "timestamp frame_id tx ty tz qx qy qz qw", index_of_id, images,
                       [&](const TextRow& row, std::size_t i, double t) {
                         LogFrame& f = log->frames[i];
                         if (f.T_wc) throw InputError(path, row.line, "frame_id " + row.fields[1] + " appears twice");
                         f.T_wc = parse_pose_columns(path, row, 2, options.quat_order);
                         if ((*file_time)[i] && std::abs(f.timestamp - t) > 1e-6) {
                           throw InputError(path, row.line, "timestamp " + row.fields[0] + " of frame_id " +
                                                                row.fields[1] + " disagrees with " + times.string() +
                                                                " (" + std::to_string(f.timestamp) + ")");
                         }
                         f.timestamp = t;
                         (*file_time)[i] = true;
                       });
    if (time_source.empty()) time_source = path;
  }
  return time_source;
}

// Timestamps must increase in image order. Frames without a file timestamp keep
// index / fps_without_gt; mixed with times from a file, those can collide with them (a
// timestamps.txt giving only frame 0 the time 0.1 s while frame 1 keeps 1 / 10 Hz: found by
// fuzz_log_tables), so the whole sequence is checked, not only the file's rows.
void check_times_increase(const Log360& log, const std::vector<bool>& file_time, const std::string& time_source,
                          const LogReadOptions& options) {
  for (std::size_t i = 1; i < log.frames.size(); ++i) {
    if (log.frames[i].timestamp > log.frames[i - 1].timestamp) continue;
    auto source = [&](std::size_t k) {
      return file_time[k] ? std::string("from the file")
                          : "from its index at " + std::to_string(options.fps_without_gt) + " fps: it has no row there";
    };
    throw InputError(time_source, 0, "timestamps are not increasing in image order at " + log.frames[i].name + " (" +
                                         std::to_string(log.frames[i].timestamp) + " s, " + source(i) + ") after " +
                                         log.frames[i - 1].name + " (" + std::to_string(log.frames[i - 1].timestamp) +
                                         " s, " + source(i - 1) + ")");
  }
}

// One row of persp/views.txt: image, frame, pinhole intrinsics, size and pose.
PerspectiveView parse_view_row(const fs::path& root, const std::string& path, const TextRow& row,
                               const std::map<std::int64_t, std::size_t>& index_of_id, QuatOrder order) {
  expect_columns(path, row, 15, "file frame_id fx fy cx cy width height tx ty tz qx qy qz qw");
  PerspectiveView v;
  v.name = row.fields[0];
  v.image_path = (root / "persp" / v.name).string();
  v.frame_id = parse_integer(path, row, 1, "frame_id");
  if (index_of_id.find(v.frame_id) == index_of_id.end()) {
    throw InputError(path, row.line,
                     "frame_id " + std::to_string(v.frame_id) + " has no image in " + (root / "images").string());
  }
  const double fx = parse_finite(path, row, 2, "fx"), fy = parse_finite(path, row, 3, "fy");
  const double cx = parse_finite(path, row, 4, "cx"), cy = parse_finite(path, row, 5, "cy");
  const long long w = parse_integer(path, row, 6, "width"), h = parse_integer(path, row, 7, "height");
  for (const auto& [value, name] : {std::pair{w, "width"}, std::pair{h, "height"}}) {
    if (value < 1 || value > kMaxImageSide)
      throw InputError(path, row.line, std::string(name) + " " + std::to_string(value) + " is outside [1, " +
                                           std::to_string(kMaxImageSide) + "]");
  }
  try {
    v.camera = Pinhole(fx, fy, cx, cy, static_cast<int>(w), static_cast<int>(h));
  } catch (const InputError& e) {
    throw InputError(path, row.line, e.what());
  }
  v.T_wc = parse_pose_columns(path, row, 8, order);
  if (!fs::exists(checked_status(v.image_path))) throw InputError(path, row.line, "view image " + v.image_path + " is missing");
  return v;
}

}  // namespace

Log360 read_log(const std::string& dir, const LogReadOptions& options) {
  options.check();
  Log360 log;
  log.root = dir;
  const fs::path root(dir);
  if (!fs::is_directory(root)) throw InputError(dir, 0, "log directory does not exist");
  if (!fs::is_directory(root / "images")) throw InputError((root / "images").string(), 0, "log has no images/ directory");
  const std::map<std::int64_t, std::size_t> index_of_id = list_frames(root, options, &log);
  read_image_size(&log);
  std::vector<bool> file_time;
  const std::string time_source = read_times_and_poses(root, options, index_of_id, &log, &file_time);
  check_times_increase(log, file_time, time_source, options);
  if (options.require_poses) {
    for (const auto& f : log.frames)
      if (!f.T_wc) throw InputError((root / "gt.txt").string(), 0, "no pose for image " + f.name);
  }
  const fs::path views = root / "persp" / "views.txt";
  if (fs::exists(views)) {
    const std::string path = views.string();
    for (const TextRow& row : read_text_rows(path)) log.views.push_back(parse_view_row(root, path, row, index_of_id, options.quat_order));
  }
  return log;
}

LogWriter::LogWriter(const std::string& dir) : dir_(dir) {
  fs::create_directories(fs::path(dir) / "images");
}

std::string LogWriter::add_frame(const cv::Mat& image_bgr, double timestamp, const std::optional<Pose>& T_wc,
                                 const cv::Mat& range_m) {
  char name[32];
  std::snprintf(name, sizeof name, "%06lld.png", static_cast<long long>(next_id_));
  const fs::path img = fs::path(dir_) / "images" / name;
  if (image_bgr.empty() || image_bgr.cols != 2 * image_bgr.rows) {
    throw InputError(img.string(), 0, "ERP image must be non-empty with width = 2 x height, got " +
                                          std::to_string(image_bgr.cols) + "x" + std::to_string(image_bgr.rows));
  }
  if (!frames_.empty() && image_bgr.size() != size_) {
    throw InputError(img.string(), 0, "image is " + std::to_string(image_bgr.cols) + "x" + std::to_string(image_bgr.rows) +
                                          ", the log's first frame is " + std::to_string(size_.width) + "x" +
                                          std::to_string(size_.height));
  }
  if (!frames_.empty() && !(timestamp > frames_.back().timestamp)) {
    throw InputError(img.string(), 0, "timestamp " + std::to_string(timestamp) + " does not increase (previous " +
                                          std::to_string(frames_.back().timestamp) + ")");
  }
  if (!std::isfinite(timestamp)) throw InputError(img.string(), 0, "timestamp is not finite");
  size_ = image_bgr.size();
  if (!cv::imwrite(img.string(), image_bgr)) throw InputError(img.string(), 0, "cannot write image");
  LogFrame f;
  f.name = name;
  f.image_path = img.string();
  f.frame_id = next_id_++;
  f.timestamp = timestamp;
  f.T_wc = T_wc;
  any_pose_ |= T_wc.has_value();
  if (!range_m.empty()) {
    fs::create_directories(fs::path(dir_) / "depth");
    f.depth_path = (fs::path(dir_) / "depth" / name).string();
    write_depth_png(f.depth_path, range_m);
  }
  frames_.push_back(f);
  return name;
}

void LogWriter::add_view(const std::string& name, const cv::Mat& image_bgr, std::int64_t frame_id,
                         const Pinhole& camera, const Pose& T_wc) {
  fs::create_directories(fs::path(dir_) / "persp");
  const fs::path p = fs::path(dir_) / "persp" / name;
  if (!cv::imwrite(p.string(), image_bgr)) throw InputError(p.string(), 0, "cannot write view image");
  PerspectiveView v;
  v.name = name;
  v.image_path = p.string();
  v.frame_id = frame_id;
  v.camera = camera;
  v.T_wc = T_wc;
  views_.push_back(v);
}

void LogWriter::finish() {
  char buf[512];
  // gt.txt carries the times of posed frames; when some frame has no pose, every
  // frame's time also goes to timestamps.txt so that no timestamp is lost.
  const bool all_posed = std::all_of(frames_.begin(), frames_.end(), [](const LogFrame& f) { return f.T_wc.has_value(); });
  if (!all_posed) {
    std::ostringstream s;
    s << "# timestamp_s frame_id\n";
    for (const auto& f : frames_) {
      std::snprintf(buf, sizeof buf, "%.6f %lld\n", f.timestamp, static_cast<long long>(f.frame_id));
      s << buf;
    }
    write_file_atomic((fs::path(dir_) / "timestamps.txt").string(), s.str());
  }
  if (any_pose_) {
    std::ostringstream s;
    s << "# timestamp_s frame_id tx ty tz qx qy qz qw  (T_wc: camera x right, y down, z forward -> world z up, metres)\n";
    for (const auto& f : frames_) {
      if (!f.T_wc) continue;
      const auto& q = f.T_wc->q;
      const auto& t = f.T_wc->t;
      std::snprintf(buf, sizeof buf, "%.6f %lld %.9f %.9f %.9f %.9f %.9f %.9f %.9f\n", f.timestamp,
                    static_cast<long long>(f.frame_id), t.x(), t.y(), t.z(), q.x(), q.y(), q.z(), q.w());
      s << buf;
    }
    write_file_atomic((fs::path(dir_) / "gt.txt").string(), s.str());
  }
  if (!views_.empty()) {
    std::ostringstream s;
    s << "# file frame_id fx fy cx cy width height tx ty tz qx qy qz qw  (pinhole, u = fx*x/z + cx, pixel (i,j) "
         "centre at (i+0.5, j+0.5); T_wc of the view, OpenCV frame)\n";
    for (const auto& v : views_) {
      const auto& q = v.T_wc.q;
      const auto& t = v.T_wc.t;
      std::snprintf(buf, sizeof buf, "%s %lld %.6f %.6f %.6f %.6f %d %d %.9f %.9f %.9f %.9f %.9f %.9f %.9f\n",
                    v.name.c_str(), static_cast<long long>(v.frame_id), v.camera.fx(), v.camera.fy(), v.camera.cx(),
                    v.camera.cy(), v.camera.width(), v.camera.height(), t.x(), t.y(), t.z(), q.x(), q.y(), q.z(),
                    q.w());
      s << buf;
    }
    write_file_atomic((fs::path(dir_) / "persp" / "views.txt").string(), s.str());
  }
}

}  // namespace odgs
