// `odgs devices`: lists V4L2 devices and their formats (like v4l2-ctl --list-formats-ext).
#include <cstdio>
#include <cstdlib>
#include <sstream>

#include "command.h"
#include "odgs/capture/libcamera_source.h"
#include "odgs/capture/raw_frame.h"
#include "odgs/capture/v4l2_devices.h"

namespace {

std::string json_escape(const std::string& s) {
  std::string o;
  for (char c : s) {
    if (c == '"' || c == '\\') o += '\\';
    if (static_cast<unsigned char>(c) < 0x20) continue;
    o += c;
  }
  return o;
}

std::string to_json(const std::vector<odgs::V4l2DeviceInfo>& devices) {
  std::ostringstream os;
  os << "{\"devices\": [";
  for (std::size_t i = 0; i < devices.size(); ++i) {
    const auto& d = devices[i];
    os << (i ? ", " : "") << "{\"path\": \"" << json_escape(d.path) << "\", \"by_id\": [";
    for (std::size_t k = 0; k < d.by_id.size(); ++k) os << (k ? ", " : "") << "\"" << json_escape(d.by_id[k]) << "\"";
    os << "], \"card\": \"" << json_escape(d.card) << "\", \"driver\": \"" << json_escape(d.driver)
       << "\", \"video_capture\": " << (d.video_capture ? "true" : "false") << ", \"error\": \"" << json_escape(d.error)
       << "\", \"formats\": [";
    for (std::size_t f = 0; f < d.formats.size(); ++f) {
      const auto& fm = d.formats[f];
      os << (f ? ", " : "") << "{\"fourcc\": \"" << odgs::fourcc_to_string(fm.pixel_format) << "\", \"sizes\": [";
      for (std::size_t s = 0; s < fm.sizes.size(); ++s) {
        os << (s ? ", " : "") << "{\"width\": " << fm.sizes[s].width << ", \"height\": " << fm.sizes[s].height
           << ", \"fps\": [";
        for (std::size_t r = 0; r < fm.sizes[s].fps.size(); ++r) os << (r ? ", " : "") << fm.sizes[s].fps[r];
        os << "]}";
      }
      os << "]}";
    }
    os << "]}";
  }
  os << "]}\n";
  return os.str();
}

int run_devices(odgs::runtime::Args& a) {
  const std::string dev_dir = a.get("dev-dir", "/dev");
  const bool json = a.flag("json");
  a.finish();
  odgs::KernelV4l2Sys sys;
  const auto devices = odgs::list_v4l2_devices(sys, dev_dir);
  if (json) {
    std::fputs(to_json(devices).c_str(), stdout);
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
