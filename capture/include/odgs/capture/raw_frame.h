#pragma once
// A frame as the camera delivered it, before decoding: the compressed (MJPEG) or packed
// (YUYV) bytes copied out of the driver's buffer. The capture thread only copies and
// requeues; decoding happens on the consumer side (capture.md §5). No OpenCV here, so the
// V4L2 backend also builds into the static in-VM test program.
#include <cstdint>
#include <string>
#include <vector>

namespace odgs {

// V4L2 fourcc codes as host integers (same values as <linux/videodev2.h>).
constexpr std::uint32_t fourcc(char a, char b, char c, char d) {
  return static_cast<std::uint32_t>(static_cast<unsigned char>(a)) |
         (static_cast<std::uint32_t>(static_cast<unsigned char>(b)) << 8) |
         (static_cast<std::uint32_t>(static_cast<unsigned char>(c)) << 16) |
         (static_cast<std::uint32_t>(static_cast<unsigned char>(d)) << 24);
}
constexpr std::uint32_t kFourccMJPG = fourcc('M', 'J', 'P', 'G');
constexpr std::uint32_t kFourccJPEG = fourcc('J', 'P', 'E', 'G');
constexpr std::uint32_t kFourccYUYV = fourcc('Y', 'U', 'Y', 'V');
std::string fourcc_to_string(std::uint32_t code);
// "MJPG" -> code; throws InputError for a string that is not 4 characters.
std::uint32_t fourcc_from_string(const std::string& text);
inline bool is_jpeg_fourcc(std::uint32_t code) { return code == kFourccMJPG || code == kFourccJPEG; }

enum class TimestampSource {
  kDriverMonotonic,  // V4L2_BUF_FLAG_TIMESTAMP_MONOTONIC / libcamera metadata: time of capture
  kDequeueTime,      // driver stamp unusable (type UNKNOWN / COPY): CLOCK_MONOTONIC at dequeue
  kRecorded,         // replay: the time stored in the recording
};

struct RawFrame {
  std::vector<std::uint8_t> data;  // exactly the bytes the driver marked used
  std::uint32_t pixel_format = 0;  // fourcc
  int width = 0;
  int height = 0;
  int bytes_per_line = 0;          // packed formats; 0 for compressed
  double timestamp = 0.0;          // seconds, CLOCK_MONOTONIC at capture
  TimestampSource timestamp_source = TimestampSource::kDriverMonotonic;
  std::int64_t sequence = 0;       // driver sequence number
  std::int64_t lost_before = 0;    // frames lost since the previous delivered one (drops + rejected)
  bool reconnected_before = false; // the device was reopened since the previous delivered frame
  bool gap_before() const { return lost_before > 0 || reconnected_before; }
};

// JPEG sanity check used on every MJPEG buffer: starts with SOI (FF D8) and ends with EOI
// (FF D9), ignoring zero padding after EOI. A truncated transfer (missing EOI) fails.
bool jpeg_looks_complete(const std::uint8_t* data, std::size_t size);

}  // namespace odgs
