#include "odgs/capture/raw_frame.h"

#include <time.h>

#include "odgs/capture/clock.h"
#include "odgs/capture/error.h"

namespace odgs {

std::string fourcc_to_string(std::uint32_t code) {
  std::string s(4, ' ');
  for (int k = 0; k < 4; ++k) {
    const char c = static_cast<char>((code >> (8 * k)) & 0xff);
    s[k] = (c >= 32 && c < 127) ? c : '?';
  }
  return s;
}

std::uint32_t fourcc_from_string(const std::string& text) {
  if (text.size() != 4) throw InputError("pixel format", 0, "'" + text + "' is not a 4-character fourcc (e.g. MJPG, YUYV)");
  return fourcc(text[0], text[1], text[2], text[3]);
}

bool jpeg_looks_complete(const std::uint8_t* data, std::size_t size) {
  if (data == nullptr || size < 4) return false;
  if (data[0] != 0xFF || data[1] != 0xD8) return false;
  std::size_t end = size;
  while (end > 2 && data[end - 1] == 0x00) --end;  // some cameras pad the payload with zeros
  return end >= 4 && data[end - 2] == 0xFF && data[end - 1] == 0xD9;
}

double monotonic_now() {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

double realtime_now() {
  timespec ts{};
  clock_gettime(CLOCK_REALTIME, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

}  // namespace odgs
