// In-VM test program for tools/vm/run_vm_test.sh: drives odgs's real V4L2 backend
// (KernelV4l2Sys + V4l2Capture + the EuRoC recorder) against kernel drivers.
//   vm_probe list
//   vm_probe vivid DEVICE                      loop, timestamps, drops, disconnect/reconnect
//   vm_probe loopback DEVICE FIXTURE_DIR OUT   MJPEG through v4l2loopback, recorded as EuRoC
// Prints "ODGS-VM: PASS <check>" / "ODGS-VM: FAIL <check>: why". Static, OpenCV-free.
#include <dirent.h>
#include <fcntl.h>
#include <linux/videodev2.h>
#include <signal.h>
#include <sys/ioctl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#include "odgs/capture/clock.h"
#include "odgs/capture/error.h"
#include "odgs/capture/euroc.h"
#include "odgs/capture/stream_recorder.h"
#include "odgs/capture/v4l2_capture.h"
#include "odgs/capture/v4l2_devices.h"

namespace {

int failures = 0;

void check(bool ok, const std::string& name, const std::string& detail = "") {
  std::printf("ODGS-VM: %s %s%s%s\n", ok ? "PASS" : "FAIL", name.c_str(), detail.empty() ? "" : ": ", detail.c_str());
  std::fflush(stdout);
  if (!ok) ++failures;
}

std::string counters_text(const odgs::V4l2Counters& c) {
  char b[320];
  std::snprintf(b, sizeof b,
                "frames=%lld drops=%lld error_flagged=%lld empty=%lld truncated=%lld stale=%lld eagain=%lld "
                "timeouts=%lld restarts=%lld reconnects=%lld ts_fallbacks=%lld",
                (long long)c.frames, (long long)c.driver_drops, (long long)c.error_flagged, (long long)c.empty,
                (long long)c.truncated_jpeg, (long long)c.stale, (long long)c.eagain, (long long)c.poll_timeouts,
                (long long)c.stream_restarts, (long long)c.reconnects, (long long)c.timestamp_fallbacks);
  return b;
}

// Finds a control by name (vivid names them "Percentage of Dropped Buffers", "Disconnect").
bool find_control(int fd, const char* name, v4l2_queryctrl* out) {
  v4l2_queryctrl q{};
  q.id = V4L2_CTRL_FLAG_NEXT_CTRL | V4L2_CTRL_FLAG_NEXT_COMPOUND;
  while (ioctl(fd, VIDIOC_QUERYCTRL, &q) == 0) {
    if (std::strcmp(reinterpret_cast<const char*>(q.name), name) == 0) {
      *out = q;
      return true;
    }
    q.id |= V4L2_CTRL_FLAG_NEXT_CTRL | V4L2_CTRL_FLAG_NEXT_COMPOUND;
  }
  return false;
}

bool set_control(const std::string& dev, const char* name, int value) {
  const int fd = ::open(dev.c_str(), O_RDWR);
  if (fd < 0) return false;
  v4l2_queryctrl q{};
  bool ok = find_control(fd, name, &q);
  if (ok) {
    v4l2_control c{};
    c.id = q.id;
    c.value = value;
    ok = ioctl(fd, VIDIOC_S_CTRL, &c) == 0;
    if (!ok) std::printf("S_CTRL '%s' failed: %s\n", name, std::strerror(errno));
  } else {
    std::printf("control '%s' not found\n", name);
  }
  ::close(fd);
  return ok;
}

std::vector<odgs::RawFrame> grab(odgs::V4l2Capture& cap, int n, int max_calls) {
  std::vector<odgs::RawFrame> out;
  for (int i = 0; i < max_calls && static_cast<int>(out.size()) < n; ++i) {
    odgs::RawFrame r;
    if (cap.grab(&r) == odgs::GrabStatus::kFrame) out.push_back(std::move(r));
  }
  return out;
}

int run_list() {
  odgs::KernelV4l2Sys sys;
  const auto devices = odgs::list_v4l2_devices(sys);
  std::fputs(odgs::format_device_list(devices).c_str(), stdout);
  check(!devices.empty(), "list-devices", std::to_string(devices.size()) + " nodes");
  return 0;
}

int run_vivid(const std::string& dev) {
  odgs::KernelV4l2Sys sys;
  odgs::V4l2Options o;
  o.device = dev;
  o.pixel_format = "YUYV";
  o.width = 640;
  o.height = 480;
  o.fps = 30;
  o.reconnect_timeout_s = 30;
  odgs::V4l2Capture cap(sys, o);
  try {
    cap.open();
  } catch (const odgs::InputError& e) {
    check(false, "vivid-open", e.what());
    return 1;
  }
  check(cap.format().width == 640 && cap.format().height == 480, "vivid-negotiate",
        odgs::fourcc_to_string(cap.format().pixel_format) + " " + std::to_string(cap.format().width) + "x" +
            std::to_string(cap.format().height) + " fps " + std::to_string(cap.format().fps) + " buffers " +
            std::to_string(cap.format().buffers_granted));
  // Plain loop: monotonic driver stamps, increasing, close to now.
  auto frames = grab(cap, 30, 400);
  bool mono = !frames.empty(), increasing = true;
  for (std::size_t i = 0; i < frames.size(); ++i) {
    mono &= frames[i].timestamp_source == odgs::TimestampSource::kDriverMonotonic;
    if (i > 0) increasing &= frames[i].timestamp > frames[i - 1].timestamp;
  }
  const double age = frames.empty() ? -1 : odgs::monotonic_now() - frames.back().timestamp;
  check(frames.size() == 30, "vivid-loop", counters_text(cap.counters()));
  // vivid synthesises its stamps (stream start + sequence x period), so the newest can
  // lie up to a frame period in the future; anything else means a clock mix-up.
  const double period = cap.format().fps > 0 ? 1.0 / cap.format().fps : 0.04;
  check(mono && increasing && age > -2 * period && age < 5.0, "vivid-monotonic-timestamps",
        "last frame age " + std::to_string(age) + " s");
  check(frames.size() == 30 && frames[10].data.size() == 640u * 480u * 2u, "vivid-yuyv-payload");

  // Driver drops: vivid's "Percentage of Dropped Buffers" makes sequence gaps.
  const auto drops_before = cap.counters().driver_drops;
  if (set_control(dev, "Percentage of Dropped Buffers", 30)) {
    frames = grab(cap, 40, 600);
    const auto drops = cap.counters().driver_drops - drops_before;
    int gaps = 0;
    for (const auto& f : frames) gaps += f.gap_before() ? 1 : 0;
    check(frames.size() == 40 && drops > 0 && gaps > 0, "vivid-drops-from-sequence-gaps",
          "drops " + std::to_string(drops) + " in " + std::to_string(frames.size()) + " frames, " + std::to_string(gaps) +
              " frames flagged");
    set_control(dev, "Percentage of Dropped Buffers", 0);
  } else {
    check(false, "vivid-drops-from-sequence-gaps", "cannot set the control");
  }

  // Disconnect: ENODEV on the stream, back off, reopen once vivid reconnects, gap flagged.
  if (set_control(dev, "Disconnect", 1)) {
    const double t0 = odgs::monotonic_now();
    frames = grab(cap, 10, 400);
    bool reconnect_flag = false;
    for (const auto& f : frames) reconnect_flag |= f.reconnected_before;
    check(cap.counters().reconnects >= 1 && reconnect_flag && frames.size() == 10, "vivid-disconnect-reconnect",
          counters_text(cap.counters()) + ", recovered in " + std::to_string(odgs::monotonic_now() - t0) + " s");
  } else {
    check(false, "vivid-disconnect-reconnect", "cannot set the Disconnect control");
  }
  cap.close();
  return 0;
}

std::vector<std::vector<std::uint8_t>> read_fixtures(const std::string& dir) {
  std::vector<std::string> names;
  if (DIR* d = opendir(dir.c_str())) {
    while (dirent* e = readdir(d))
      if (std::strstr(e->d_name, ".jpg")) names.push_back(dir + "/" + e->d_name);
    closedir(d);
  }
  std::sort(names.begin(), names.end());
  std::vector<std::vector<std::uint8_t>> out;
  for (const auto& n : names) {
    std::ifstream in(n, std::ios::binary);
    out.emplace_back(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
  }
  return out;
}

// Producer side of v4l2loopback: set the OUTPUT format, then write() JPEGs at ~30 fps.
[[noreturn]] void produce(const std::string& dev, const std::vector<std::vector<std::uint8_t>>& jpegs, int w, int h) {
  const int fd = ::open(dev.c_str(), O_RDWR);
  if (fd < 0) {
    std::printf("producer: open %s: %s\n", dev.c_str(), std::strerror(errno));
    _exit(2);
  }
  v4l2_format f{};
  f.type = V4L2_BUF_TYPE_VIDEO_OUTPUT;
  f.fmt.pix.width = static_cast<std::uint32_t>(w);
  f.fmt.pix.height = static_cast<std::uint32_t>(h);
  f.fmt.pix.pixelformat = V4L2_PIX_FMT_MJPEG;
  f.fmt.pix.field = V4L2_FIELD_NONE;
  f.fmt.pix.sizeimage = static_cast<std::uint32_t>(w * h * 2);
  if (ioctl(fd, VIDIOC_S_FMT, &f) < 0) std::printf("producer: S_FMT output: %s\n", std::strerror(errno));
  for (std::size_t i = 0;; ++i) {
    const auto& j = jpegs[i % jpegs.size()];
    if (::write(fd, j.data(), j.size()) < 0) std::printf("producer: write: %s\n", std::strerror(errno));
    usleep(33000);
  }
}

int run_loopback(const std::string& dev, const std::string& fixture_dir, const std::string& out_dir) {
  const auto jpegs = read_fixtures(fixture_dir);
  if (jpegs.empty()) {
    check(false, "loopback-fixtures", "no .jpg in " + fixture_dir);
    return 1;
  }
  const int w = 960, h = 480;
  const pid_t child = fork();
  if (child == 0) produce(dev, jpegs, w, h);
  odgs::KernelV4l2Sys sys;
  odgs::V4l2Options o;
  o.device = dev;
  o.pixel_format = "MJPG";
  o.width = w;
  o.height = h;
  o.fps = 0;  // v4l2loopback follows its producer
  o.buffers = 4;
  odgs::V4l2Capture cap(sys, o);
  // The capture side has no format until the producer has written (capture.md §3f).
  std::string last_error;
  bool opened = false;
  for (int attempt = 0; attempt < 50 && !opened; ++attempt) {
    try {
      cap.open();
      opened = true;
    } catch (const odgs::InputError& e) {
      last_error = e.what();
      usleep(200000);
    }
  }
  check(opened, "loopback-open", opened ? "granted " + std::to_string(cap.format().buffers_granted) + " buffers"
                                        : last_error);
  if (!opened) {
    kill(child, SIGKILL);
    waitpid(child, nullptr, 0);
    return 1;
  }
  odgs::RecordResult r;
  try {
    odgs::EurocWriter writer(out_dir);
    odgs::RecordLimits limits;
    limits.max_frames = 30;
    r = odgs::record_stream(cap, writer, limits);
  } catch (const odgs::InputError& e) {
    check(false, "loopback-record", e.what());
  }
  // A producer stall (thermal / firmware stall on a real camera): poll timeouts, then a
  // stream restart, then frames again once the producer resumes.
  kill(child, SIGSTOP);
  const auto timeouts_before = cap.counters().poll_timeouts;
  const auto restarts_before = cap.counters().stream_restarts;
  odgs::RawFrame raw;
  int no_frame_calls = 0;
  for (int i = 0; i < 4; ++i) no_frame_calls += cap.grab(&raw) == odgs::GrabStatus::kNoFrame ? 1 : 0;
  kill(child, SIGCONT);
  const auto resumed = grab(cap, 5, 100);
  check(no_frame_calls >= 3 && cap.counters().poll_timeouts - timeouts_before >= 3 &&
            cap.counters().stream_restarts - restarts_before >= 1 && resumed.size() == 5,
        "loopback-stall-timeouts-restart-resume",
        "timeouts " + std::to_string(cap.counters().poll_timeouts - timeouts_before) + ", restarts " +
            std::to_string(cap.counters().stream_restarts - restarts_before) + ", " + std::to_string(resumed.size()) +
            " frames after resume");
  kill(child, SIGKILL);
  waitpid(child, nullptr, 0);
  cap.close();
  check(r.frames == 30, "loopback-record", counters_text(r.counters));
  // Every stored frame is byte-identical to one the producer wrote.
  int identical = 0, total = 0;
  bool increasing = true;
  std::int64_t last_ns = -1;
  try {
    for (const auto& e : odgs::read_euroc_csv(odgs::find_euroc_camera_dir(out_dir))) {
      std::ifstream in(e.path, std::ios::binary);
      const std::vector<std::uint8_t> bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
      ++total;
      identical += std::find(jpegs.begin(), jpegs.end(), bytes) != jpegs.end() ? 1 : 0;
      increasing &= e.timestamp_ns > last_ns;
      last_ns = e.timestamp_ns;
    }
  } catch (const odgs::InputError& e) {
    check(false, "loopback-readback", e.what());
  }
  check(total == 30 && identical == total, "loopback-mjpeg-bytes-unchanged",
        std::to_string(identical) + "/" + std::to_string(total) + " byte-identical");
  check(increasing, "loopback-timestamps-increase",
        r.counters.timestamp_fallbacks > 0 ? "driver type UNKNOWN: stamped at dequeue" : "driver stamps");
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  const std::string mode = argc > 1 ? argv[1] : "";
  try {
    if (mode == "list") run_list();
    else if (mode == "vivid" && argc == 3) run_vivid(argv[2]);
    else if (mode == "loopback" && argc == 5) run_loopback(argv[2], argv[3], argv[4]);
    else {
      std::fprintf(stderr, "usage: vm_probe list | vivid DEV | loopback DEV FIXTURES OUT\n");
      return 2;
    }
  } catch (const std::exception& e) {
    check(false, mode, std::string("exception: ") + e.what());
  }
  return failures == 0 ? 0 : 1;
}
