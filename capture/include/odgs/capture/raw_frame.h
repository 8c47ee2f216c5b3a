#pragma once
// A frame as the camera delivered it, before decoding: the compressed (MJPEG) or packed
// (YUYV) bytes copied out of the driver's buffer. The capture thread only copies and
// requeues; decoding happens on the consumer side (capture.md §5). No OpenCV here, so the
// V4L2 backend also builds into the static in-VM test program.
#include <cstddef>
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

// Length of the JPEG at the start of `data`: the offset just past its EOI (FF D9), found by
// walking the marker segments and the entropy-coded data (byte stuffing, RST markers,
// several scans), or 0 when the data does not start with SOI, a segment runs past the
// end, or no EOI follows the scans (a truncated transfer). Bytes after the EOI are not
// the camera's: zero padding (UVC payloads, v4l2loopback's full-size first buffer) or the
// stale tail of an earlier, longer frame left in a re-used buffer (v4l2loopback reports
// the larger bytesused), which itself ends in that frame's EOI, so "ends in FF D9" is no
// test of where this frame ends.
std::size_t jpeg_end_of_image(const std::uint8_t* data, std::size_t size);

// JPEG sanity check used on every MJPEG buffer: jpeg_end_of_image(data, size) > 0.
bool jpeg_looks_complete(const std::uint8_t* data, std::size_t size);

}  // namespace odgs
