// Image-sequence replays: 360VO log, EuRoC folder, folder + timestamps.txt.
#include "odgs/capture/replay_source.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <opencv2/imgcodecs.hpp>

#include "odgs/capture/error.h"
#include "odgs/capture/euroc.h"
#include "text_rows.h"

namespace odgs {
namespace fs = std::filesystem;

void ReplayOptions::check() const {
  if (!(speed > 0) || !std::isfinite(speed)) throw InputError("replay options", 0, "speed must be > 0");
}

namespace {

struct SequenceItem {
  std::string path;
  std::string name;
  double timestamp = 0.0;
  std::int64_t sequence = 0;
  std::optional<Pose> T_wc;
  std::string depth_path;
  bool gap_before = false;  // recorded gap (EuRoC frames.csv)
};

bool is_image_name(const fs::path& p) {
  std::string ext = p.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), ::tolower);
  return ext == ".png" || ext == ".jpg" || ext == ".jpeg";
}

// Shared by the three image-sequence formats.
class ImageSequenceSource final : public FrameSource {
 public:
  ImageSequenceSource(std::string description, std::vector<SequenceItem> items, ReplayOptions options)
      : description_(std::move(description)), items_(std::move(items)), options_(std::move(options)) {
    options_.check();
    for (std::size_t i = 1; i < items_.size(); ++i)
      if (!(items_[i].timestamp > items_[i - 1].timestamp))
        throw InputError(items_[i].path, 0, "timestamp does not increase (previous frame " + items_[i - 1].name + ")");
  }

  std::optional<Frame> next() override {
    while (index_ < items_.size()) {
      const SequenceItem& it = items_[index_++];
      if (!fs::exists(it.path)) throw InputError(it.path, 0, "image file is missing (deleted during replay?)");
      cv::Mat img = cv::imread(it.path, cv::IMREAD_COLOR);
      std::string problem;
      if (img.empty()) {
        problem = "cannot be decoded (corrupt)";
      } else if (width_ > 0 && (img.cols != width_ || img.rows != height_)) {
        problem = "is " + std::to_string(img.cols) + "x" + std::to_string(img.rows) + ", the stream is " +
                  std::to_string(width_) + "x" + std::to_string(height_);
      }
      if (!problem.empty()) {
        ++stats_.corrupt;
        pending_gap_ = true;
        if (options_.verbose) std::fprintf(stderr, "[replay] %s %s: skipped\n", it.path.c_str(), problem.c_str());
        continue;
      }
      if (width_ == 0) {
        width_ = img.cols;
        height_ = img.rows;
        camera_ = options_.camera;
        if (!camera_ && width_ == 2 * height_) camera_ = std::make_shared<Equirectangular>(width_, height_);
      }
      Frame f;
      f.image = std::move(img);
      f.timestamp = it.timestamp;
      f.sequence = it.sequence;
      f.camera = camera_;
      f.name = it.name;
      f.ground_truth = it.T_wc;
      if (options_.with_depth && !it.depth_path.empty()) f.depth = read_depth_png(it.depth_path);
      f.gap_before = pending_gap_ || it.gap_before;
      pending_gap_ = false;
      if (f.gap_before) ++stats_.gaps;
      ++stats_.frames;
      return f;
    }
    stats_.end_reason = "end of recording";
    return std::nullopt;
  }
  SourceStats stats() const override { return stats_; }
  std::string describe() const override { return description_ + " (" + std::to_string(items_.size()) + " frames)"; }

 private:
  std::string description_;
  std::vector<SequenceItem> items_;
  ReplayOptions options_;
  std::size_t index_ = 0;
  int width_ = 0, height_ = 0;
  std::shared_ptr<const CameraModel> camera_;
  bool pending_gap_ = false;
  SourceStats stats_;
};

std::unique_ptr<FrameSource> wrap_mode(std::unique_ptr<FrameSource> src, const ReplayOptions& options) {
  if (options.mode == ReplayMode::kRealTime) return make_real_time(std::move(src), options.speed);
  return src;
}

}  // namespace

std::unique_ptr<FrameSource> make_log_replay(const std::string& dir, const LogReadOptions& log_options,
                                             const ReplayOptions& options) {
  const Log360 log = read_log(dir, log_options);
  std::vector<SequenceItem> items;
  for (const LogFrame& lf : log.frames) {
    SequenceItem it;
    it.path = lf.image_path;
    it.name = lf.name;
    it.timestamp = lf.timestamp;
    it.sequence = lf.frame_id;
    it.T_wc = lf.T_wc;
    it.depth_path = lf.depth_path;
    items.push_back(it);
  }
  ReplayOptions o = options;
  if (!o.camera) o.camera = log.camera();
  return wrap_mode(std::make_unique<ImageSequenceSource>("360VO log " + dir, std::move(items), o), options);
}

std::unique_ptr<FrameSource> make_euroc_replay(const std::string& root, const ReplayOptions& options) {
  const std::string cam = find_euroc_camera_dir(root);
  std::vector<SequenceItem> items;
  std::int64_t index = 0;
  for (const EurocEntry& e : read_euroc_csv(cam)) {
    SequenceItem it;
    it.path = e.path;
    it.name = e.filename;
    it.timestamp = static_cast<double>(e.timestamp_ns) * 1e-9;
    it.sequence = e.sequence >= 0 ? e.sequence : index;
    it.gap_before = e.lost_before > 0 || e.reconnected;
    items.push_back(it);
    ++index;
  }
  return wrap_mode(std::make_unique<ImageSequenceSource>("EuRoC folder " + cam, std::move(items), options), options);
}

std::unique_ptr<FrameSource> make_folder_replay(const std::string& dir, const ReplayOptions& options) {
  const fs::path root(dir);
  if (!fs::is_directory(root)) throw InputError(dir, 0, "folder does not exist");
  const fs::path ts_path = root / "timestamps.txt";
  if (!fs::is_regular_file(ts_path)) throw InputError(ts_path.string(), 0, "missing (one row per image: 'timestamp [filename]')");
  const fs::path image_dir = fs::is_directory(root / "images") ? root / "images" : root;
  const std::string tsfile = ts_path.string();
  const auto rows = read_text_rows(tsfile);
  if (rows.empty()) throw InputError(tsfile, 0, "no rows");
  const bool named = rows[0].fields.size() >= 2;
  std::vector<fs::path> sorted;
  if (!named) {
    for (const auto& e : fs::directory_iterator(image_dir))
      if (e.is_regular_file() && is_image_name(e.path())) sorted.push_back(e.path());
    std::sort(sorted.begin(), sorted.end());
    if (sorted.size() != rows.size())
      throw InputError(tsfile, 0, std::to_string(rows.size()) + " timestamps for " + std::to_string(sorted.size()) +
                                      " images in " + image_dir.string() + " (add file names as a second column)");
  }
  // Integer stamps above 1e12 are nanoseconds (EuRoC style); everything else is seconds.
  bool nanoseconds = true;
  for (const TextRow& r : rows) {
    const std::string& t = r.fields[0];
    nanoseconds &= t.find_first_not_of("0123456789") == std::string::npos && t.size() >= 13;
  }
  std::vector<SequenceItem> items;
  for (std::size_t i = 0; i < rows.size(); ++i) {
    const TextRow& r = rows[i];
    if (r.fields.size() != (named ? 2u : 1u))
      throw InputError(tsfile, r.line, named ? "expected 'timestamp filename'" : "expected 'timestamp'");
    SequenceItem it;
    it.timestamp = nanoseconds ? static_cast<double>(parse_integer(tsfile, r, 0, "timestamp")) * 1e-9
                               : parse_finite(tsfile, r, 0, "timestamp");
    const fs::path p = named ? image_dir / r.fields[1] : sorted[i];
    if (!fs::is_regular_file(p)) throw InputError(tsfile, r.line, "listed image is missing: " + p.string());
    it.path = p.string();
    it.name = p.filename().string();
    it.sequence = static_cast<std::int64_t>(i);
    items.push_back(it);
  }
  return wrap_mode(std::make_unique<ImageSequenceSource>("folder " + dir, std::move(items), options), options);
}

std::unique_ptr<FrameSource> open_replay(const std::string& path, const ReplayOptions& options,
                                         const LogReadOptions& log_options) {
  const fs::path p(path);
  if (!fs::exists(p)) throw InputError(path, 0, "does not exist");
  if (fs::is_regular_file(p)) return make_video_replay(path, options);
  if (fs::exists(p / "mav0") || fs::exists(p / "data.csv")) return make_euroc_replay(path, options);
  if (fs::exists(p / "timestamps.txt")) return make_folder_replay(path, options);
  if (fs::is_directory(p / "images")) return make_log_replay(path, log_options, options);
  throw InputError(path, 0, "not a recording: expected a video file, mav0/ (EuRoC), timestamps.txt or images/ (360VO log)");
}

}  // namespace odgs
