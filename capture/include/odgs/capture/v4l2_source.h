#pragma once
// V4L2 camera as a FrameSource. The capture thread runs V4l2Capture (copy, requeue) and
// hands RawFrames to a keep-latest mailbox; next() takes the latest and decodes it on the
// consumer's thread (MJPEG via cv::imdecode, optionally at 1/2, 1/4, 1/8 scale; YUYV via
// cvtColor). Timestamps are the driver's CLOCK_MONOTONIC capture stamps.
#include <atomic>
#include <memory>
#include <mutex>
#include <thread>

#include "odgs/capture/camera_model.h"
#include "odgs/capture/frame_source.h"
#include "odgs/capture/mailbox.h"
#include "odgs/capture/v4l2_capture.h"

namespace odgs {

struct LiveOptions {
  bool threaded = true;                       // false: grab on the consumer's thread (no mailbox)
  int decode_scale = 1;                       // 1, 2, 4, 8: MJPEG decoded at 1/scale size
  std::shared_ptr<const CameraModel> camera;  // model of the decoded image; default: ERP when W == 2H
  void check() const;
};

// Decodes MJPEG / YUYV to CV_8UC3 BGR; returns an empty Mat when the bytes do not decode.
cv::Mat decode_raw_frame(const RawFrame& raw, int scale = 1);

class V4l2Source final : public FrameSource {
 public:
  // Opens the device at once (throws InputError with the reason).
  V4l2Source(std::shared_ptr<V4l2Sys> sys, V4l2Options options, LiveOptions live = {});
  ~V4l2Source() override;
  std::optional<Frame> next() override;
  SourceStats stats() const override;
  std::string describe() const override;
  void stop() override;
  const V4l2Format& format() const { return capture_.format(); }

 private:
  void capture_loop();
  std::optional<Frame> to_frame(RawFrame raw, bool lost_in_mailbox);

  std::shared_ptr<V4l2Sys> sys_;
  V4l2Capture capture_;
  LiveOptions live_;
  KeepLatestMailbox<RawFrame> mailbox_;
  std::thread thread_;
  std::atomic<bool> stop_{false};
  mutable std::mutex stats_mutex_;
  V4l2Counters counters_snapshot_;
  SourceStats stats_;
  bool pending_gap_ = false;
  std::string end_reason_;
};

}  // namespace odgs
