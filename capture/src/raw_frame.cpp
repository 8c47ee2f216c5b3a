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

std::size_t jpeg_end_of_image(const std::uint8_t* data, std::size_t size) {
  if (data == nullptr || size < 4 || data[0] != 0xFF || data[1] != 0xD8) return 0;
  std::size_t pos = 2;
  while (pos + 1 < size) {
    if (data[pos] != 0xFF) return 0;  // a marker must follow a segment
    while (pos + 1 < size && data[pos + 1] == 0xFF) ++pos;  // fill bytes
    if (pos + 1 >= size) return 0;
    const std::uint8_t marker = data[pos + 1];
    if (marker == 0xD9) return pos + 2;  // EOI
    if (marker == 0x01 || (marker >= 0xD0 && marker <= 0xD7)) {  // standalone: TEM, RSTn
      pos += 2;
      continue;
    }
    if (pos + 3 >= size) return 0;
    const std::size_t length = (static_cast<std::size_t>(data[pos + 2]) << 8) | data[pos + 3];
    if (length < 2 || pos + 2 + length > size) return 0;
    pos += 2 + length;
    if (marker != 0xDA) continue;  // not SOS: the next marker follows the segment
    // Entropy-coded data of the scan: FF 00 is a stuffed FF, FF D0-D7 a restart marker,
    // any other FF xx ends the scan (EOI, or DHT / SOS of the next scan).
    while (pos + 1 < size) {
      if (data[pos] == 0xFF && data[pos + 1] != 0x00 && !(data[pos + 1] >= 0xD0 && data[pos + 1] <= 0xD7) &&
          data[pos + 1] != 0xFF)
        break;
      ++pos;
    }
    if (pos + 1 >= size) return 0;
  }
  return 0;
}

bool jpeg_looks_complete(const std::uint8_t* data, std::size_t size) { return jpeg_end_of_image(data, size) > 0; }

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
