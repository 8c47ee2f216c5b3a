#include "odgs/capture/stream_recorder.h"

#include <cmath>
#include <cstdio>
#include <sstream>

#include "odgs/capture/clock.h"
#include "odgs/capture/error.h"

namespace odgs {

RecordResult record_stream(V4l2Capture& capture, EurocWriter& writer, const RecordLimits& limits,
                           const std::function<bool()>& should_stop, const RawFrameEncoder& encode) {
  RecordResult result;
  RawFrame raw;
  const V4l2Format& fmt = capture.format();
  if (!is_jpeg_fourcc(fmt.pixel_format) && !encode)
    throw InputError(capture.options().device, 0,
                     "recording " + fourcc_to_string(fmt.pixel_format) + " needs an encoder (only MJPEG is stored as is)");
  // One offset per session so monotonic capture stamps can be related to wall-clock time.
  const double clock_offset = realtime_now() - monotonic_now();
  std::int64_t last_report = 0;
  for (;;) {
    if (limits.max_frames > 0 && result.frames >= limits.max_frames) {
      result.end_reason = "frame limit reached";
      break;
    }
    if (limits.max_seconds > 0 && result.frames > 0 && raw.timestamp - result.first_timestamp >= limits.max_seconds) {
      result.end_reason = "time limit reached";
      break;
    }
    const GrabStatus s = capture.grab(&raw, should_stop);
    if (s == GrabStatus::kStopped) {
      result.end_reason = "stopped";
      break;
    }
    if (s == GrabStatus::kDeviceLost) {
      result.end_reason = "device lost";
      break;
    }
    if (s != GrabStatus::kFrame) continue;
    const auto ns = static_cast<std::int64_t>(std::llround(raw.timestamp * 1e9));
    if (is_jpeg_fourcc(raw.pixel_format)) {
      writer.add(raw.data.data(), raw.data.size(), ns, ".jpg", raw.sequence, raw.lost_before, raw.reconnected_before);
    } else {
      const auto enc = encode(raw);
      writer.add(reinterpret_cast<const std::uint8_t*>(enc.first.data()), enc.first.size(), ns, enc.second, raw.sequence,
                 raw.lost_before, raw.reconnected_before);
    }
    if (result.frames == 0) result.first_timestamp = raw.timestamp;
    result.last_timestamp = raw.timestamp;
    ++result.frames;
    if (raw.gap_before()) ++result.gaps;
    if (result.frames - last_report >= 100) {
      last_report = result.frames;
      std::fprintf(stderr, "[record] %lld frames, %lld driver drops, %lld rejected\n",
                   static_cast<long long>(result.frames), static_cast<long long>(capture.counters().driver_drops),
                   static_cast<long long>(capture.counters().rejected()));
    }
  }
  result.counters = capture.counters();
  const V4l2Counters& c = result.counters;
  std::ostringstream os;
  os.precision(17);
  os << "device: \"" << capture.options().device << "\"\n"
     << "card: \"" << capture.card() << "\"\n"
     << "driver: \"" << capture.driver() << "\"\n"
     << "pixel_format: " << fourcc_to_string(fmt.pixel_format) << "\n"
     << "resolution: [" << fmt.width << ", " << fmt.height << "]\n"
     << "rate_hz: " << fmt.fps << "\n"
     << "timestamp_clock: CLOCK_MONOTONIC\n"
     << "realtime_minus_monotonic_s: " << clock_offset << "\n"
     << "driver_drops: " << c.driver_drops << "\n"
     << "rejected_buffers: " << c.rejected() << "\n"
     << "reconnects: " << c.reconnects << "\n"
     << "end_reason: \"" << result.end_reason << "\"\n";
  writer.finish(os.str());
  return result;
}

}  // namespace odgs
