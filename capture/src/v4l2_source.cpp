#include "odgs/capture/v4l2_source.h"

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "odgs/capture/error.h"

namespace odgs {

void LiveOptions::check() const {
  if (decode_scale != 1 && decode_scale != 2 && decode_scale != 4 && decode_scale != 8)
    throw InputError("live options", 0, "decode_scale must be 1, 2, 4 or 8");
}

cv::Mat decode_raw_frame(const RawFrame& raw, int scale) {
  if (is_jpeg_fourcc(raw.pixel_format)) {
    if (!jpeg_looks_complete(raw.data.data(), raw.data.size())) return cv::Mat();
    int flags = cv::IMREAD_COLOR;
    if (scale == 2) flags = cv::IMREAD_REDUCED_COLOR_2;
    if (scale == 4) flags = cv::IMREAD_REDUCED_COLOR_4;
    if (scale == 8) flags = cv::IMREAD_REDUCED_COLOR_8;
    const cv::Mat buf(1, static_cast<int>(raw.data.size()), CV_8UC1, const_cast<std::uint8_t*>(raw.data.data()));
    return cv::imdecode(buf, flags);
  }
  if (raw.pixel_format == kFourccYUYV) {
    const int stride = raw.bytes_per_line > 0 ? raw.bytes_per_line : 2 * raw.width;
    if (raw.width <= 0 || raw.height <= 0 ||
        raw.data.size() < static_cast<std::size_t>(stride) * static_cast<std::size_t>(raw.height))
      return cv::Mat();
    const cv::Mat yuyv(raw.height, raw.width, CV_8UC2, const_cast<std::uint8_t*>(raw.data.data()),
                       static_cast<std::size_t>(stride));
    cv::Mat bgr;
    cv::cvtColor(yuyv, bgr, cv::COLOR_YUV2BGR_YUYV);
    if (scale > 1) cv::resize(bgr, bgr, cv::Size(raw.width / scale, raw.height / scale), 0, 0, cv::INTER_AREA);
    return bgr;
  }
  return cv::Mat();
}

V4l2Source::V4l2Source(std::shared_ptr<V4l2Sys> sys, V4l2Options options, LiveOptions live)
    : sys_(std::move(sys)), capture_(*sys_, std::move(options)), live_(std::move(live)) {
  live_.check();
  capture_.open();
  counters_snapshot_ = capture_.counters();
  if (live_.threaded) thread_ = std::thread([this] { capture_loop(); });
}

V4l2Source::~V4l2Source() {
  stop();
  if (thread_.joinable()) thread_.join();
}

void V4l2Source::stop() {
  stop_ = true;
  {
    std::lock_guard<std::mutex> lock(stats_mutex_);
    if (end_reason_.empty()) end_reason_ = "stopped";
  }
  mailbox_.close();
}

void V4l2Source::capture_loop() {
  const auto should_stop = [this] { return stop_.load(); };
  std::string reason;
  try {
    for (;;) {
      RawFrame raw;
      const GrabStatus s = capture_.grab(&raw, should_stop);
      {
        std::lock_guard<std::mutex> lock(stats_mutex_);
        counters_snapshot_ = capture_.counters();
      }
      if (s == GrabStatus::kFrame) {
        const double t = raw.timestamp;
        mailbox_.put(std::move(raw), t);
      } else if (s == GrabStatus::kStopped) {
        reason = "stopped";
        break;
      } else if (s == GrabStatus::kDeviceLost) {
        reason = "device lost";
        break;
      }
    }
  } catch (const std::exception& e) {
    reason = e.what();
  }
  {
    std::lock_guard<std::mutex> lock(stats_mutex_);
    if (end_reason_.empty()) end_reason_ = reason;
  }
  mailbox_.close();
}

std::optional<Frame> V4l2Source::to_frame(RawFrame raw, bool lost_in_mailbox) {
  cv::Mat img = decode_raw_frame(raw, live_.decode_scale);
  std::lock_guard<std::mutex> lock(stats_mutex_);
  if (img.empty()) {
    ++stats_.corrupt;
    pending_gap_ = true;
    return std::nullopt;
  }
  Frame f;
  f.image = std::move(img);
  f.timestamp = raw.timestamp;
  f.sequence = raw.sequence;
  f.camera = live_.camera;
  if (!f.camera && f.image.cols == 2 * f.image.rows)
    f.camera = std::make_shared<Equirectangular>(f.image.cols, f.image.rows);
  f.gap_before = raw.gap_before() || lost_in_mailbox || pending_gap_;
  pending_gap_ = false;
  if (f.gap_before) ++stats_.gaps;
  ++stats_.frames;
  return f;
}

std::optional<Frame> V4l2Source::next() {
  for (;;) {
    if (live_.threaded) {
      bool overwritten = false;
      std::optional<RawFrame> raw = mailbox_.take(-1.0, &overwritten);
      if (!raw) return std::nullopt;
      if (auto f = to_frame(std::move(*raw), overwritten)) return f;
      continue;
    }
    RawFrame raw;
    const GrabStatus s = capture_.grab(&raw, [this] { return stop_.load(); });
    {
      std::lock_guard<std::mutex> lock(stats_mutex_);
      counters_snapshot_ = capture_.counters();
      if (s == GrabStatus::kStopped) end_reason_ = "stopped";
      if (s == GrabStatus::kDeviceLost) end_reason_ = "device lost";
    }
    if (s == GrabStatus::kStopped || s == GrabStatus::kDeviceLost) return std::nullopt;
    if (s != GrabStatus::kFrame) continue;
    if (auto f = to_frame(std::move(raw), false)) return f;
  }
}

SourceStats V4l2Source::stats() const {
  std::lock_guard<std::mutex> lock(stats_mutex_);
  SourceStats s = stats_;
  const V4l2Counters& c = counters_snapshot_;
  s.driver_drops = c.driver_drops;
  s.rejected = c.rejected();
  s.poll_timeouts = c.poll_timeouts;
  s.stream_restarts = c.stream_restarts;
  s.reconnects = c.reconnects;
  const MailboxStats m = mailbox_.stats();
  s.mailbox_overwrites = m.overwrites;
  s.last_age_s = m.last_age_s;
  s.max_age_s = m.max_age_s;
  s.mean_age_s = m.mean_age_s();
  s.end_reason = end_reason_;
  return s;
}

std::string V4l2Source::describe() const {
  const V4l2Format& f = capture_.format();
  return "V4L2 " + capture_.options().device + " (" + capture_.card() + ", " + fourcc_to_string(f.pixel_format) + " " +
         std::to_string(f.width) + "x" + std::to_string(f.height) + ")";
}

}  // namespace odgs
