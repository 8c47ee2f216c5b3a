#include "odgs/capture/v4l2_capture.h"

#include <fcntl.h>
#include <linux/videodev2.h>
#include <sys/mman.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>

#include "odgs/capture/error.h"

namespace odgs {

namespace {

std::string errno_text(int e) { return std::string(std::strerror(e)) + " (errno " + std::to_string(e) + ")"; }

double timeval_seconds(const timeval& tv) {
  return static_cast<double>(tv.tv_sec) + 1e-6 * static_cast<double>(tv.tv_usec);
}

}  // namespace

void V4l2Options::check() const {
  if (device.empty()) throw InputError("v4l2 options", 0, "device path is empty");
  fourcc_from_string(pixel_format);
  if (width <= 0 || height <= 0) throw InputError("v4l2 options", 0, "width and height must be > 0");
  if (fps < 0 || !std::isfinite(fps)) throw InputError("v4l2 options", 0, "fps must be >= 0");
  if (buffers < 1 || buffers > 32) throw InputError("v4l2 options", 0, "buffers must be in [1, 32]");
  if (!(poll_timeout_s > 0)) throw InputError("v4l2 options", 0, "poll_timeout_s must be > 0");
  if (timeouts_before_restart < 1 || restarts_before_reopen < 1 || eio_before_restart < 1)
    throw InputError("v4l2 options", 0, "timeouts/restarts/eio thresholds must be >= 1");
  if (!(backoff_initial_s > 0) || backoff_max_s < backoff_initial_s)
    throw InputError("v4l2 options", 0, "need 0 < backoff_initial_s <= backoff_max_s");
  if (reconnect_timeout_s < 0) throw InputError("v4l2 options", 0, "reconnect_timeout_s must be >= 0");
}

V4l2Capture::V4l2Capture(V4l2Sys& sys, V4l2Options options) : sys_(sys), options_(std::move(options)) {
  options_.check();
}

V4l2Capture::~V4l2Capture() { teardown(); }

void V4l2Capture::note(const std::string& message) const {
  if (options_.verbose) std::fprintf(stderr, "[v4l2] %s: %s\n", options_.device.c_str(), message.c_str());
}

void V4l2Capture::fail(const std::string& message) const { throw InputError(options_.device, 0, message); }

int V4l2Capture::poll_timeout_ms() const {
  double t = options_.poll_timeout_s;
  const double fps = format_.fps > 0 ? format_.fps : options_.fps;
  if (fps > 0) t = std::max(t, 3.0 / fps);
  return static_cast<int>(std::ceil(t * 1000.0));
}

void V4l2Capture::open() {
  teardown();
  try {
    open_device();
    start_stream();
  } catch (...) {
    teardown();
    throw;
  }
  ever_opened_ = true;
}

void V4l2Capture::open_device() {
  open_node();
  check_capabilities();
  const std::uint32_t want = fourcc_from_string(options_.pixel_format);
  check_offered_format(want);
  negotiate_format(want);
  negotiate_frame_rate();
}

void V4l2Capture::open_node() {
  fd_ = sys_.open(options_.device, O_RDWR | O_NONBLOCK | O_CLOEXEC);
  if (fd_ >= 0) return;
  const int e = errno;
  if (e == ENOENT || e == ENODEV || e == ENXIO)
    fail("no such device (" + errno_text(e) + "); is the camera plugged in? `odgs devices` lists what is there");
  if (e == EACCES) fail("permission denied: add the user to the 'video' group");
  if (e == EBUSY) fail("device is busy (another program is streaming from it)");
  fail("cannot open: " + errno_text(e));
}

void V4l2Capture::check_capabilities() {
  v4l2_capability cap{};
  if (sys_.ioctl(fd_, VIDIOC_QUERYCAP, &cap) < 0) fail("VIDIOC_QUERYCAP failed: " + errno_text(errno) + "; not a V4L2 device?");
  const std::uint32_t caps = (cap.capabilities & V4L2_CAP_DEVICE_CAPS) ? cap.device_caps : cap.capabilities;
  card_ = reinterpret_cast<const char*>(cap.card);
  driver_ = reinterpret_cast<const char*>(cap.driver);
  char hex[16];
  std::snprintf(hex, sizeof hex, "0x%08x", caps);
  if (!(caps & V4L2_CAP_VIDEO_CAPTURE)) {
    if (caps & V4L2_CAP_META_CAPTURE)
      fail(std::string("is a metadata node (device_caps ") + hex +
           "), not video: use the camera's other node, /dev/v4l/by-id/...-video-index0");
    fail(std::string("is not a single-planar video capture node (device_caps ") + hex + ")");
  }
  if (!(caps & V4L2_CAP_STREAMING)) fail(std::string("does not support streaming I/O (device_caps ") + hex + ")");
}

void V4l2Capture::check_offered_format(std::uint32_t want) {
  std::vector<std::uint32_t> offered;
  for (std::uint32_t i = 0; i < 64; ++i) {
    v4l2_fmtdesc d{};
    d.index = i;
    d.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    if (sys_.ioctl(fd_, VIDIOC_ENUM_FMT, &d) < 0) break;
    offered.push_back(d.pixelformat);
  }
  if (offered.empty() || std::find(offered.begin(), offered.end(), want) != offered.end()) return;
  std::string list;
  for (auto f : offered) list += (list.empty() ? "" : ", ") + fourcc_to_string(f);
  fail("does not offer pixel format " + options_.pixel_format + " (it offers: " + list + ")");
}

// S_FMT, then read back: drivers adjust sizes silently.
void V4l2Capture::negotiate_format(std::uint32_t want) {
  v4l2_format fmt{};
  fmt.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  fmt.fmt.pix.width = static_cast<std::uint32_t>(options_.width);
  fmt.fmt.pix.height = static_cast<std::uint32_t>(options_.height);
  fmt.fmt.pix.pixelformat = want;
  fmt.fmt.pix.field = V4L2_FIELD_ANY;
  if (sys_.ioctl(fd_, VIDIOC_S_FMT, &fmt) < 0) {
    const int e = errno;
    if (e == ENODEV) fail("device disappeared during format negotiation");
    fail("VIDIOC_S_FMT " + options_.pixel_format + " " + std::to_string(options_.width) + "x" +
         std::to_string(options_.height) + " failed: " + errno_text(e));
  }
  v4l2_format readback{};
  readback.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  if (sys_.ioctl(fd_, VIDIOC_G_FMT, &readback) == 0) {
    fmt = readback;
  } else {
    note("VIDIOC_G_FMT failed (" + errno_text(errno) + "); using what S_FMT returned");
  }
  if (fmt.fmt.pix.pixelformat != want)
    fail("driver switched pixel format " + options_.pixel_format + " to " + fourcc_to_string(fmt.fmt.pix.pixelformat));
  format_ = V4l2Format{};
  format_.pixel_format = fmt.fmt.pix.pixelformat;
  format_.width = static_cast<int>(fmt.fmt.pix.width);
  format_.height = static_cast<int>(fmt.fmt.pix.height);
  format_.bytes_per_line = static_cast<int>(fmt.fmt.pix.bytesperline);
  format_.size_image = static_cast<int>(fmt.fmt.pix.sizeimage);
  if (format_.width <= 0 || format_.height <= 0) fail("driver returned an empty frame size");
  format_.size_adjusted = format_.width != options_.width || format_.height != options_.height;
  if (format_.size_adjusted)
    note("driver adjusted " + std::to_string(options_.width) + "x" + std::to_string(options_.height) + " to " +
         std::to_string(format_.width) + "x" + std::to_string(format_.height));
  if (format_.pixel_format == kFourccYUYV && format_.bytes_per_line < 2 * format_.width)
    format_.bytes_per_line = 2 * format_.width;
}

// S_PARM, then G_PARM to confirm (not every driver supports it).
void V4l2Capture::negotiate_frame_rate() {
  v4l2_streamparm parm{};
  parm.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  if (options_.fps > 0) {
    parm.parm.capture.timeperframe.numerator = 1000;
    parm.parm.capture.timeperframe.denominator = static_cast<std::uint32_t>(std::lround(options_.fps * 1000.0));
    if (sys_.ioctl(fd_, VIDIOC_S_PARM, &parm) < 0) note("VIDIOC_S_PARM not supported (" + errno_text(errno) + ")");
  }
  v4l2_streamparm got{};
  got.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  if (sys_.ioctl(fd_, VIDIOC_G_PARM, &got) != 0 || got.parm.capture.timeperframe.numerator == 0) return;
  format_.fps = static_cast<double>(got.parm.capture.timeperframe.denominator) /
                static_cast<double>(got.parm.capture.timeperframe.numerator);
  if (options_.fps > 0 && std::fabs(format_.fps - options_.fps) > 0.01 * options_.fps) {
    char buf[96];
    std::snprintf(buf, sizeof buf, "driver runs at %.3f fps (asked %.3f)", format_.fps, options_.fps);
    note(buf);
  }
}

void V4l2Capture::start_stream() {
  v4l2_requestbuffers req{};
  req.count = static_cast<std::uint32_t>(options_.buffers);
  req.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  req.memory = V4L2_MEMORY_MMAP;
  if (sys_.ioctl(fd_, VIDIOC_REQBUFS, &req) < 0) fail("VIDIOC_REQBUFS (mmap) failed: " + errno_text(errno));
  if (req.count == 0) fail("driver granted no mmap buffers");
  if (static_cast<int>(req.count) < options_.buffers)
    note("driver granted " + std::to_string(req.count) + " of " + std::to_string(options_.buffers) + " buffers");
  format_.buffers_granted = static_cast<int>(req.count);
  buffers_.assign(req.count, Buffer{});
  for (std::uint32_t i = 0; i < req.count; ++i) {
    v4l2_buffer b{};
    b.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    b.memory = V4L2_MEMORY_MMAP;
    b.index = i;
    if (sys_.ioctl(fd_, VIDIOC_QUERYBUF, &b) < 0) fail("VIDIOC_QUERYBUF " + std::to_string(i) + " failed: " + errno_text(errno));
    void* p = sys_.mmap(b.length, PROT_READ | PROT_WRITE, MAP_SHARED, fd_, static_cast<off_t>(b.m.offset));
    if (p == MAP_FAILED) fail("mmap of buffer " + std::to_string(i) + " failed: " + errno_text(errno));
    buffers_[i] = Buffer{p, b.length};
  }
  for (std::uint32_t i = 0; i < req.count; ++i) {
    v4l2_buffer b{};
    b.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    b.memory = V4L2_MEMORY_MMAP;
    b.index = i;
    if (sys_.ioctl(fd_, VIDIOC_QBUF, &b) < 0) fail("VIDIOC_QBUF " + std::to_string(i) + " failed: " + errno_text(errno));
  }
  int type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  if (sys_.ioctl(fd_, VIDIOC_STREAMON, &type) < 0) {
    const int e = errno;
    if (e == ENOSPC)
      fail("VIDIOC_STREAMON failed with ENOSPC: not enough USB bandwidth for " + fourcc_to_string(format_.pixel_format) +
           " " + std::to_string(format_.width) + "x" + std::to_string(format_.height) +
           " (another camera on the same USB controller?). Use MJPEG, a smaller size or a lower fps, or another port");
    fail("VIDIOC_STREAMON failed: " + errno_text(e));
  }
  streaming_ = true;
  streamon_time_ = sys_.now();
  have_last_sequence_ = false;
  consecutive_timeouts_ = 0;
  consecutive_eio_ = 0;
}

void V4l2Capture::stop_stream() {
  if (fd_ < 0) return;
  if (streaming_) {
    int type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    sys_.ioctl(fd_, VIDIOC_STREAMOFF, &type);  // may fail with ENODEV after unplug: nothing to do
    streaming_ = false;
  }
  for (Buffer& b : buffers_)
    if (b.address) sys_.munmap(b.address, b.length);
  buffers_.clear();
  v4l2_requestbuffers req{};
  req.count = 0;
  req.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  req.memory = V4L2_MEMORY_MMAP;
  sys_.ioctl(fd_, VIDIOC_REQBUFS, &req);
}

void V4l2Capture::teardown() {
  stop_stream();
  if (fd_ >= 0) {
    sys_.close(fd_);
    fd_ = -1;
  }
}

void V4l2Capture::close() {
  teardown();
  ever_opened_ = false;  // grab() after close() is a usage error, not an unplug
}

bool V4l2Capture::restart_stream() {
  ++counters_.stream_restarts;
  note("restarting the stream (STREAMOFF/STREAMON)");
  try {
    stop_stream();
    start_stream();
  } catch (const InputError& e) {
    device_lost(std::string("restart failed: ") + e.what());
    return false;
  }
  return true;
}

void V4l2Capture::device_lost(const std::string& why) {
  note("device lost (" + why + "); closing and waiting for it to return");
  teardown();
}

bool V4l2Capture::reconnect(const std::function<bool()>& should_stop, GrabStatus* status) {
  double backoff = options_.backoff_initial_s;
  const double started = sys_.now();
  std::string last_error;
  for (;;) {
    // Sleep in slices so a stop request is honoured quickly.
    double left = backoff;
    while (left > 0) {
      if (should_stop && should_stop()) {
        *status = GrabStatus::kStopped;
        return false;
      }
      const double slice = std::min(left, 0.1);
      sys_.sleep(slice);
      left -= slice;
    }
    try {
      open_device();
      start_stream();
      ++counters_.reconnects;
      reconnect_pending_ = true;
      restarts_without_frame_ = 0;
      note("reopened and renegotiated " + fourcc_to_string(format_.pixel_format) + " " + std::to_string(format_.width) +
           "x" + std::to_string(format_.height));
      return true;
    } catch (const InputError& e) {
      teardown();
      if (last_error != e.what()) note(std::string("reopen failed: ") + e.what());
      last_error = e.what();
    }
    if (options_.reconnect_timeout_s > 0 && sys_.now() - started > options_.reconnect_timeout_s) {
      note("giving up: device absent for more than " + std::to_string(options_.reconnect_timeout_s) + " s");
      *status = GrabStatus::kDeviceLost;
      return false;
    }
    backoff = std::min(2.0 * backoff, options_.backoff_max_s);
  }
}

GrabStatus V4l2Capture::grab(RawFrame* out, const std::function<bool()>& should_stop) {
  if (should_stop && should_stop()) return GrabStatus::kStopped;
  if (fd_ < 0) {
    if (!ever_opened_) fail("grab() before open()");
    GrabStatus status = GrabStatus::kNoFrame;
    if (!reconnect(should_stop, &status)) return status;
  }
  short revents = 0;
  if (!wait_readable(&revents)) return GrabStatus::kNoFrame;
  Dequeued d;
  if (!dequeue(revents, &d)) return GrabStatus::kNoFrame;
  copy_and_requeue(d, out);  // the buffer goes back to the driver at once
  count_sequence_gap(d.sequence);
  if (!accept_payload(d, out)) return GrabStatus::kNoFrame;
  fill_frame(d, out);
  return GrabStatus::kFrame;
}

bool V4l2Capture::wait_readable(short* revents) {
  pollfd p{};
  p.fd = fd_;
  p.events = POLLIN | POLLPRI;
  const int r = sys_.poll(&p, 1, poll_timeout_ms());
  if (r < 0) {
    const int e = errno;
    if (e != EINTR) device_lost("poll: " + errno_text(e));
    return false;
  }
  if (r == 0) {
    ++counters_.poll_timeouts;
    if (++consecutive_timeouts_ >= options_.timeouts_before_restart) {
      consecutive_timeouts_ = 0;
      if (++restarts_without_frame_ > options_.restarts_before_reopen) {
        restarts_without_frame_ = 0;
        device_lost("no frames after " + std::to_string(options_.restarts_before_reopen) + " stream restarts");
        ++lost_pending_;  // we do not know how many; make sure a gap is flagged
        return false;
      }
      restart_stream();
    }
    return false;
  }
  consecutive_timeouts_ = 0;
  *revents = p.revents;
  return true;
}

bool V4l2Capture::dequeue(short revents, Dequeued* d) {
  v4l2_buffer b{};
  b.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  b.memory = V4L2_MEMORY_MMAP;
  if (sys_.ioctl(fd_, VIDIOC_DQBUF, &b) < 0) {
    const int e = errno;
    if (e == EAGAIN) {
      ++counters_.eagain;
      if (revents & (POLLERR | POLLHUP)) device_lost("poll reported an error and nothing can be dequeued");
      return false;
    }
    if (e == EIO) {
      ++counters_.eio;
      ++lost_pending_;
      if (++consecutive_eio_ >= options_.eio_before_restart) {
        consecutive_eio_ = 0;
        restart_stream();
      }
      return false;
    }
    device_lost("VIDIOC_DQBUF: " + errno_text(e));
    return false;
  }
  consecutive_eio_ = 0;
  d->dequeue_time = sys_.now();
  d->index = b.index;
  d->valid_index = b.index < buffers_.size();
  d->used = d->valid_index ? std::min<std::size_t>(b.bytesused, buffers_[b.index].length) : 0;
  d->error_flagged = (b.flags & V4L2_BUF_FLAG_ERROR) != 0;
  d->monotonic = (b.flags & V4L2_BUF_FLAG_TIMESTAMP_MASK) == V4L2_BUF_FLAG_TIMESTAMP_MONOTONIC;
  d->sequence = static_cast<std::int64_t>(b.sequence);
  d->timestamp = timeval_seconds(b.timestamp);
  return true;
}

void V4l2Capture::copy_and_requeue(const Dequeued& d, RawFrame* out) {
  if (!d.valid_index) return;
  if (!d.error_flagged && d.used > 0) {
    const auto* src = static_cast<const std::uint8_t*>(buffers_[d.index].address);
    out->data.assign(src, src + d.used);
  }
  v4l2_buffer q{};
  q.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  q.memory = V4L2_MEMORY_MMAP;
  q.index = d.index;
  if (sys_.ioctl(fd_, VIDIOC_QBUF, &q) < 0) {
    const int e = errno;
    if (e == ENODEV) {
      device_lost("VIDIOC_QBUF: " + errno_text(e));
    } else {
      note("VIDIOC_QBUF failed: " + errno_text(e));
    }
  }
}

// Driver drops from sequence gaps (a restart resets the sequence).
void V4l2Capture::count_sequence_gap(std::int64_t seq) {
  if (have_last_sequence_ && seq > last_sequence_ + 1) {
    counters_.driver_drops += seq - last_sequence_ - 1;
    lost_pending_ += seq - last_sequence_ - 1;
  }
  have_last_sequence_ = true;
  last_sequence_ = seq;
}

bool V4l2Capture::accept_payload(const Dequeued& d, RawFrame* out) {
  auto reject = [&](std::int64_t* counter) {
    if (counter) ++*counter;
    ++lost_pending_;
    return false;
  };
  if (!d.valid_index) {
    note("driver returned buffer index " + std::to_string(d.index) + " out of range");
    return reject(nullptr);
  }
  if (d.error_flagged) return reject(&counters_.error_flagged);
  if (d.used == 0) return reject(&counters_.empty);
  if (options_.reject_stale && d.monotonic && d.timestamp + 1e-3 < streamon_time_) return reject(&counters_.stale);
  const bool jpeg = is_jpeg_fourcc(format_.pixel_format);
  // One walk of the JPEG structure: its end tells completeness and where to cut (below).
  const std::size_t jpeg_end = jpeg ? jpeg_end_of_image(out->data.data(), out->data.size()) : 0;
  if (jpeg && jpeg_end == 0) return reject(&counters_.truncated_jpeg);
  if (format_.pixel_format == kFourccYUYV &&
      out->data.size() < static_cast<std::size_t>(format_.bytes_per_line) * static_cast<std::size_t>(format_.height))
    return reject(&counters_.truncated_jpeg);  // short packed frame: same class of rejection
  if (jpeg) {
    // Keep the JPEG up to its EOI: what follows is zero padding (UVC cameras, v4l2loopback's
    // full-size first buffer) or the stale tail of an earlier, longer frame in a re-used
    // buffer (v4l2loopback reports the larger bytesused). The stored JPEG is then exactly
    // the camera's.
    if (std::any_of(out->data.begin() + static_cast<std::ptrdiff_t>(jpeg_end), out->data.end(),
                    [](std::uint8_t b) { return b != 0; }))
      ++counters_.stale_tail;
    out->data.resize(jpeg_end);
  }
  return true;
}

void V4l2Capture::fill_frame(const Dequeued& d, RawFrame* out) {
  out->pixel_format = format_.pixel_format;
  out->width = format_.width;
  out->height = format_.height;
  out->bytes_per_line = is_jpeg_fourcc(format_.pixel_format) ? 0 : format_.bytes_per_line;
  out->sequence = d.sequence;
  if (d.monotonic) {
    out->timestamp = d.timestamp;
    out->timestamp_source = TimestampSource::kDriverMonotonic;
  } else {
    out->timestamp = d.dequeue_time;
    out->timestamp_source = TimestampSource::kDequeueTime;
    ++counters_.timestamp_fallbacks;
  }
  out->lost_before = lost_pending_;
  out->reconnected_before = reconnect_pending_;
  lost_pending_ = 0;
  reconnect_pending_ = false;
  restarts_without_frame_ = 0;
  ++counters_.frames;
}

}  // namespace odgs
