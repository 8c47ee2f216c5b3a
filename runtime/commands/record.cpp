// `odgs record`: records a live V4L2 stream as a EuRoC-style folder, MJPEG bytes unchanged.
#include <atomic>
#include <csignal>
#include <cstdio>

#include <opencv2/imgcodecs.hpp>

#include "command.h"
#include "config.h"
#include "config_bind.h"
#include "odgs/capture/camera_model.h"
#include "record_summary.h"
#include "odgs/capture/error.h"
#include "odgs/capture/log_io.h"
#include "odgs/capture/stream_recorder.h"
#include "odgs/capture/v4l2_source.h"

namespace {

std::atomic<bool> g_stop{false};
void on_signal(int) { g_stop = true; }

int run_record(odgs::runtime::Args& a) {
  const std::string out = a.require("out");
  const std::string config_path = a.get("config", odgs::runtime::default_config_path());
  const std::string device = a.get("device", "");
  const std::string format = a.get("format", "");
  const long long width = a.get_int("width", 0, 0, odgs::kMaxImageSide);
  const long long height = a.get_int("height", 0, 0, odgs::kMaxImageSide);
  const double fps = a.get_double("fps", -1);
  odgs::RecordLimits limits;
  limits.max_frames = a.get_int("frames", 0, 0, 1000000000);
  limits.max_seconds = a.get_double("seconds", 0);
  a.finish();

  odgs::V4l2Options o = odgs::runtime::bind_capture(odgs::runtime::load_checked_config(config_path));
  if (!device.empty()) o.device = device;
  if (!format.empty()) o.pixel_format = format;
  if (width > 0) o.width = static_cast<int>(width);
  if (height > 0) o.height = static_cast<int>(height);
  if (fps >= 0) o.fps = fps;
  o.check();

  odgs::KernelV4l2Sys sys;
  odgs::V4l2Capture capture(sys, o);
  capture.open();
  const odgs::V4l2Format& f = capture.format();
  std::printf("recording %s (%s, %s): %s %dx%d at %.3f fps, %d buffers -> %s\n", o.device.c_str(), capture.card().c_str(),
              capture.driver().c_str(), odgs::fourcc_to_string(f.pixel_format).c_str(), f.width, f.height, f.fps,
              f.buffers_granted, out.c_str());
  std::printf("stop with Ctrl-C%s\n", limits.max_frames > 0 || limits.max_seconds > 0 ? " or at the limit" : "");
  std::signal(SIGINT, on_signal);
  std::signal(SIGTERM, on_signal);
  odgs::EurocWriter writer(out);
  // Packed formats (YUYV) are stored losslessly as PNG; MJPEG is stored as it came.
  const odgs::RawFrameEncoder png = [](const odgs::RawFrame& raw) {
    std::vector<unsigned char> bytes;
    const cv::Mat img = odgs::decode_raw_frame(raw);
    if (img.empty() || !cv::imencode(".png", img, bytes)) throw odgs::InputError("record", 0, "cannot encode a frame as PNG");
    return std::make_pair(std::string(bytes.begin(), bytes.end()), std::string(".png"));
  };
  const odgs::RecordResult r = odgs::record_stream(capture, writer, limits, [] { return g_stop.load(); }, png);
  std::signal(SIGINT, SIG_DFL);
  std::signal(SIGTERM, SIG_DFL);

  odgs::runtime::write_json_atomic(out + "/record_summary.json", odgs::runtime::record_summary_json(o.device, r));
  std::printf("%s\nsummary: %s/record_summary.json; replay with the EuRoC reader (folder %s)\n",
              odgs::runtime::record_summary_line(r).c_str(), out.c_str(), out.c_str());
  if (r.frames == 0) {  // nothing to replay: an error, said as one
    std::fprintf(stderr, "odgs record: error: no frame recorded (%s); %s holds an empty recording\n", r.end_reason.c_str(),
                 out.c_str());
    return 1;
  }
  return 0;
}

}  // namespace

ODGS_COMMAND(odgs::runtime::Command{
    "record", "record a live V4L2 camera as a EuRoC folder (MJPEG stored unchanged)",
    "odgs record --out DIR [--device PATH] [--format MJPG|YUYV] [--width W --height H] [--fps F]\n"
    "            [--frames N] [--seconds S] [--config FILE]\n"
    "  Writes DIR/mav0/cam0/data.csv + data/<ns>.jpg with CLOCK_MONOTONIC capture timestamps,\n"
    "  frames.csv (driver sequence, losses, reconnects), sensor.yaml and record_summary.json.\n"
    "  MJPEG frames are stored byte for byte (YUYV as PNG), so replaying DIR gives the frames\n"
    "  the camera sent. Unplugging the camera pauses the recording until it returns (a gap is\n"
    "  noted). Defaults come from the `capture:` section of the configuration.\n"
    "  --device  prefer /dev/v4l/by-id/...-video-index0 (stable across re-enumeration)\n"
    "  --frames, --seconds  stop after that many frames / seconds of stream (default: Ctrl-C)\n",
    run_record});
