#pragma once
// Records a live V4L2 stream into a EuRoC folder (`odgs record`): every delivered buffer is
// written unchanged (MJPEG -> <ns>.jpg) with its capture timestamp, so record -> replay is
// symmetric. Runs in the capture thread: no decode, one file write per frame. OpenCV-free;
// packed formats need an encoder from the caller.
#include <cstdint>
#include <functional>
#include <string>
#include <utility>

#include "odgs/capture/euroc.h"
#include "odgs/capture/v4l2_capture.h"

namespace odgs {

struct RecordLimits {
  std::int64_t max_frames = 0;  // 0: unlimited
  double max_seconds = 0.0;     // 0: unlimited (span of the capture timestamps)
};

struct RecordResult {
  std::int64_t frames = 0;
  std::int64_t gaps = 0;
  double first_timestamp = 0.0, last_timestamp = 0.0;
  V4l2Counters counters;
  std::string end_reason;
};

// Encodes a non-JPEG raw frame: returns {bytes, extension} (e.g. PNG via OpenCV).
using RawFrameEncoder = std::function<std::pair<std::string, std::string>(const RawFrame&)>;

// `capture` must be open. Stops at the limits, when should_stop() says so, or when the
// device is lost for good. Writes sensor.yaml at the end.
RecordResult record_stream(V4l2Capture& capture, EurocWriter& writer, const RecordLimits& limits,
                           const std::function<bool()>& should_stop = {}, const RawFrameEncoder& encode = {});

}  // namespace odgs
