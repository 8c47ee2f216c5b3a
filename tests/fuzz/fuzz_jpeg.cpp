// Fuzz target: the MJPEG buffer checks of the live capture (jpeg_end_of_image, the cut at
// EOI) and the decoder the sources use. The end lies inside the buffer and is an EOI;
// decoding never throws (a bad buffer decodes to an empty image).
#include <linux/videodev2.h>

#include "fuzz_util.h"
#include "odgs/capture/raw_frame.h"
#include "odgs/capture/v4l2_source.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace odgs;
  const std::size_t end = jpeg_end_of_image(data, size);
  if (end > size) odgs::fuzz::finding("jpeg", "end of image past the buffer");
  if (end > 0 && !(end >= 4 && data[end - 2] == 0xFF && data[end - 1] == 0xD9))
    odgs::fuzz::finding("jpeg", "end of image is not after an EOI marker");
  if (jpeg_looks_complete(data, size) != (end > 0)) odgs::fuzz::finding("jpeg", "checks disagree");
  if (end > 0 && size < (1u << 16)) {  // the decoder itself only on small inputs (speed)
    RawFrame raw;
    raw.data.assign(data, data + end);
    raw.pixel_format = V4L2_PIX_FMT_MJPEG;
    raw.width = 64;
    raw.height = 32;
    try {
      (void)decode_raw_frame(raw);
    } catch (const std::exception& e) {
      odgs::fuzz::finding("jpeg", std::string("decode threw: ") + e.what());
    }
  }
  return 0;
}
