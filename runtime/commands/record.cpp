// `odgs record`: records a live V4L2 stream as a EuRoC-style folder, MJPEG bytes unchanged.
#include <atomic>
#include <csignal>
#include <cstdio>
#include <sstream>

#include <opencv2/imgcodecs.hpp>

#include "command.h"
#include "config.h"
#include "config_bind.h"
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
  const long long width = a.get_int("width", 0, 0, 16384);
  const long long height = a.get_int("height", 0, 0, 16384);
  const double fps = a.get_double("fps", -1);
  odgs::RecordLimits limits;
  limits.max_frames = a.get_int("frames", 0, 0, 1000000000);
  limits.max_seconds = a.get_double("seconds", 0);
  a.finish();

  odgs::V4l2Options o = odgs::runtime::bind_capture(odgs::runtime::load_config(config_path));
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

  const odgs::V4l2Counters& c = r.counters;
  const double duration = r.frames > 1 ? r.last_timestamp - r.first_timestamp : 0.0;
  std::ostringstream js;
  js << "{\n  \"device\": \"" << o.device << "\",\n  \"frames\": " << r.frames << ",\n  \"duration_s\": " << duration
     << ",\n  \"mean_fps\": " << (duration > 0 ? (r.frames - 1) / duration : 0.0) << ",\n  \"gaps\": " << r.gaps
     << ",\n  \"driver_drops\": " << c.driver_drops << ",\n  \"rejected\": " << c.rejected()
     << ",\n  \"error_flagged\": " << c.error_flagged << ",\n  \"empty\": " << c.empty
     << ",\n  \"truncated\": " << c.truncated_jpeg << ",\n  \"stale\": " << c.stale
     << ",\n  \"poll_timeouts\": " << c.poll_timeouts << ",\n  \"stream_restarts\": " << c.stream_restarts
     << ",\n  \"reconnects\": " << c.reconnects << ",\n  \"timestamp_fallbacks\": " << c.timestamp_fallbacks
     << ",\n  \"stale_tails_trimmed\": " << c.stale_tail
     << ",\n  \"end_reason\": \"" << r.end_reason << "\"\n}\n";
  odgs::write_file_atomic(out + "/record_summary.json", js.str());
  std::printf("recorded %lld frames over %.3f s (%s): %lld driver drops, %lld rejected buffers, %lld reconnects, "
              "%lld gaps\nsummary: %s/record_summary.json; replay with the EuRoC reader (folder %s)\n",
              static_cast<long long>(r.frames), duration, r.end_reason.c_str(), static_cast<long long>(c.driver_drops),
              static_cast<long long>(c.rejected()), static_cast<long long>(c.reconnects),
              static_cast<long long>(r.gaps), out.c_str(), out.c_str());
  return r.frames > 0 ? 0 : 1;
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
