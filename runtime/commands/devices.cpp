// `odgs devices`: lists V4L2 devices and their formats (like v4l2-ctl --list-formats-ext).
#include <cstdio>
#include <cstdlib>

#include "command.h"
#include "json.h"
#include "odgs/capture/libcamera_source.h"
#include "odgs/capture/raw_frame.h"
#include "odgs/capture/v4l2_devices.h"

namespace {

odgs::runtime::Json to_json(const std::vector<odgs::V4l2DeviceInfo>& devices) {
  odgs::runtime::Json list = odgs::runtime::Json::array();
  for (const auto& d : devices) {
    odgs::runtime::Json formats = odgs::runtime::Json::array();
    for (const auto& fm : d.formats) {
      odgs::runtime::Json sizes = odgs::runtime::Json::array();
      for (const auto& sz : fm.sizes) sizes.push_back({{"width", sz.width}, {"height", sz.height}, {"fps", sz.fps}});
      formats.push_back({{"fourcc", odgs::fourcc_to_string(fm.pixel_format)}, {"sizes", sizes}});
    }
    list.push_back({{"path", d.path}, {"by_id", d.by_id}, {"card", d.card}, {"driver", d.driver},
                    {"video_capture", d.video_capture}, {"error", d.error}, {"formats", formats}});
  }
  return {{"devices", list}};
}

int run_devices(odgs::runtime::Args& a) {
  const std::string dev_dir = a.get("dev-dir", "/dev");
  const bool json = a.flag("json");
  a.finish();
  odgs::KernelV4l2Sys sys;
  const auto devices = odgs::list_v4l2_devices(sys, dev_dir);
  if (json) {
    std::fputs(odgs::runtime::json_text(to_json(devices)).c_str(), stdout);
  } else {
    std::fputs(odgs::format_device_list(devices, dev_dir).c_str(), stdout);
    if (odgs::libcamera_available()) {
      ::setenv("LIBCAMERA_LOG_LEVELS", "*:ERROR", 0);  // keep libcamera's INFO lines out of the listing
      const auto ids = odgs::list_libcamera_cameras();
      std::printf("libcamera: %s\n", ids.empty() ? "no cameras" : (std::to_string(ids.size()) + " camera(s)").c_str());
      for (const auto& id : ids) std::printf("  %s\n", id.c_str());
    } else {
      std::printf("libcamera: not built in\n");
    }
  }
  return 0;
}

}  // namespace

ODGS_COMMAND(odgs::runtime::Command{
    "devices", "list V4L2 cameras and their formats (like v4l2-ctl --list-formats-ext)",
    "odgs devices [--dev-dir /dev] [--json]\n"
    "  Lists every /dev/videoN node with its /dev/v4l/by-id names, driver, capabilities, and for\n"
    "  video capture nodes each pixel format, frame size and frame rate. Metadata nodes (UVC\n"
    "  cameras create two) are shown as skipped. Says so plainly when there is no device.\n"
    "  --json   machine-readable listing on stdout\n",
    run_devices});
