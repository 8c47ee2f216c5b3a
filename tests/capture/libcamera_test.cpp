// libcamera source: compiled in when pkg-config finds libcamera. No camera exists in CI, so
// the test checks the clear error for "no camera" and the option checks.
#include <gtest/gtest.h>

#include "odgs/capture/error.h"
#include "odgs/capture/libcamera_source.h"

namespace odgs {
namespace {

TEST(Libcamera, OptionsAreChecked) {
  LibcameraOptions o;
  o.decode_scale = 3;
  EXPECT_THROW(o.check(), InputError);
  o = LibcameraOptions{};
  o.pixel_format = "MJPEG";
  EXPECT_THROW(o.check(), InputError);
}

TEST(Libcamera, NoCameraIsAClearError) {
  if (!libcamera_available()) {
    try {
      LibcameraSource src(LibcameraOptions{});
      FAIL() << "expected InputError";
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find("without libcamera"), std::string::npos);
    }
    return;
  }
  if (!list_libcamera_cameras().empty()) GTEST_SKIP() << "a real libcamera camera is present; test it by hand";
  try {
    LibcameraSource src(LibcameraOptions{});
    FAIL() << "expected InputError";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("no libcamera cameras found"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace odgs
