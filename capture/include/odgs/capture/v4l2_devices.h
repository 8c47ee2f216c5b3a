#pragma once
// Enumerates V4L2 devices and their formats, like `v4l2-ctl --list-formats-ext`
// (used by `odgs devices`). OpenCV-free.
#include <cstdint>
#include <string>
#include <vector>

#include "odgs/capture/v4l2_sys.h"

namespace odgs {

struct V4l2FrameSize {
  int width = 0, height = 0;                 // discrete size, or the minimum of a range
  int max_width = 0, max_height = 0;         // > 0 for stepwise/continuous ranges
  int step_width = 0, step_height = 0;
  std::vector<double> fps;                   // discrete frame rates, fastest first when known
};

struct V4l2FormatInfo {
  std::uint32_t pixel_format = 0;
  std::string description;
  bool compressed = false;
  std::vector<V4l2FrameSize> sizes;
};

struct V4l2DeviceInfo {
  std::string path;                  // /dev/videoN
  std::vector<std::string> by_id;    // /dev/v4l/by-id links pointing at it
  std::string card, driver, bus;
  std::uint32_t device_caps = 0;
  bool video_capture = false;        // single-planar VIDEO_CAPTURE + STREAMING
  std::string error;                 // why it could not be queried, or ""
  std::vector<V4l2FormatInfo> formats;
};

std::vector<V4l2DeviceInfo> list_v4l2_devices(V4l2Sys& sys, const std::string& dev_dir = "/dev");
// Human-readable listing; says clearly when there are no devices.
std::string format_device_list(const std::vector<V4l2DeviceInfo>& devices, const std::string& dev_dir = "/dev");

}  // namespace odgs
