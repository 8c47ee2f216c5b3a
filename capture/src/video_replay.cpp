// ERP video replay through OpenCV/FFmpeg, stamped with the stream's PTS.
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <opencv2/videoio.hpp>

#include "odgs/capture/error.h"
#include "odgs/capture/replay_source.h"

namespace odgs {

namespace {

class VideoReplaySource final : public FrameSource {
 public:
  VideoReplaySource(const std::string& path, ReplayOptions options) : path_(path), options_(std::move(options)) {
    options_.check();
    if (!std::filesystem::is_regular_file(path)) throw InputError(path, 0, "video file does not exist");
    if (!capture_.open(path, cv::CAP_FFMPEG) || !capture_.isOpened())
      throw InputError(path, 0, "cannot open as a video (OpenCV/FFmpeg)");
    frame_count_ = static_cast<std::int64_t>(capture_.get(cv::CAP_PROP_FRAME_COUNT));
    fps_ = capture_.get(cv::CAP_PROP_FPS);
  }

  std::optional<Frame> next() override {
    // A failed read is either a corrupt frame (a later read succeeds) or the end of the
    // stream (all further reads fail); only the first kind is counted, once it is known.
    int failures = 0;
    cv::Mat img;
    for (;;) {
      if (capture_.read(img) && !img.empty()) break;
      if (++failures > kMaxConsecutiveFailures) {
        stats_.end_reason = "end of video";
        return std::nullopt;
      }
    }
    if (failures > 0) {
      stats_.corrupt += failures;
      pending_gap_ = true;
      if (options_.verbose)
        std::fprintf(stderr, "[replay] %s: %d frame(s) before frame %lld cannot be decoded: skipped\n", path_.c_str(),
                     failures, static_cast<long long>(index_));
    }
    const double t = capture_.get(cv::CAP_PROP_POS_MSEC) * 1e-3;
    if (index_ > 0 && !(t > last_t_))
      throw InputError(path_, 0, "frame " + std::to_string(index_) + ": presentation timestamp " + std::to_string(t) +
                                     " s does not increase; the container has no usable PTS");
    last_t_ = t;
    if (!camera_) {
      camera_ = options_.camera;
      if (!camera_ && img.cols == 2 * img.rows) camera_ = std::make_shared<Equirectangular>(img.cols, img.rows);
      width_ = img.cols;
      height_ = img.rows;
    }
    Frame f;
    f.image = img;
    f.timestamp = t;
    f.sequence = index_++;
    f.camera = camera_;
    f.gap_before = pending_gap_;
    pending_gap_ = false;
    if (f.gap_before) ++stats_.gaps;
    ++stats_.frames;
    return f;
  }
  SourceStats stats() const override { return stats_; }
  std::string describe() const override {
    char buf[64];
    std::snprintf(buf, sizeof buf, " (%lld frames, %.3f fps)", static_cast<long long>(frame_count_), fps_);
    return "video " + path_ + buf;
  }

 private:
  static constexpr int kMaxConsecutiveFailures = 8;
  std::string path_;
  ReplayOptions options_;
  cv::VideoCapture capture_;
  std::int64_t frame_count_ = 0;
  double fps_ = 0.0;
  std::int64_t index_ = 0;
  double last_t_ = 0.0;
  int width_ = 0, height_ = 0;
  std::shared_ptr<const CameraModel> camera_;
  bool pending_gap_ = false;
  SourceStats stats_;
};

}  // namespace

std::unique_ptr<FrameSource> make_video_replay(const std::string& path, const ReplayOptions& options) {
  auto src = std::make_unique<VideoReplaySource>(path, options);
  if (options.mode == ReplayMode::kRealTime) return make_real_time(std::move(src), options.speed);
  return src;
}

}  // namespace odgs
