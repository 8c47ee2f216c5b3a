#pragma once
// A scripted V4L2 driver behind odgs::V4l2Sys, for tests of the capture backend without a
// kernel. It keeps the state a real driver keeps (format, buffers, queue, streaming,
// sequence counter) and plays a script of events, one per poll()/DQBUF: frames (with
// flags, bytesused, sequence, timestamp overrides), poll timeouts, EAGAIN, EIO, unplug.
// Its clock only moves when the code under test sleeps, polls into a timeout or takes a
// frame, so recovery back-offs cost no real time.
#include <linux/videodev2.h>
#include <sys/mman.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <deque>
#include <map>
#include <set>
#include <string>
#include <thread>
#include <vector>

#include "odgs/capture/v4l2_sys.h"

namespace odgs::test {

class FakeV4l2Device : public V4l2Sys {
 public:
  struct Mode {
    std::uint32_t pixel_format;
    int width, height;
  };
  struct Event {
    enum Kind { kFrame, kPollTimeout, kEagain, kEio, kUnplug } kind = kFrame;
    std::vector<std::uint8_t> payload;
    std::uint32_t flags = 0;          // extra buffer flags (e.g. V4L2_BUF_FLAG_ERROR)
    long bytesused = -1;              // -1: payload size
    long long sequence = -1;          // -1: next of the device counter
    double timestamp = NAN;           // NaN: the fake clock at dequeue
    int absent_opens = 0;             // kUnplug: failed open() attempts before it returns (-1: never)
  };

  static Event frame(std::vector<std::uint8_t> payload) {
    Event e;
    e.payload = std::move(payload);
    return e;
  }
  static Event of(Event::Kind k) {
    Event e;
    e.kind = k;
    return e;
  }
  static Event unplug(int absent_opens) {
    Event e;
    e.kind = Event::kUnplug;
    e.absent_opens = absent_opens;
    return e;
  }

  // --- configuration -----------------------------------------------------------
  std::string path = "/dev/v4l/by-id/usb-Fake_Theta-video-index0";
  std::uint32_t device_caps = V4L2_CAP_VIDEO_CAPTURE | V4L2_CAP_STREAMING;
  std::vector<Mode> modes;
  int max_buffers = 4;
  int enospc_streamons = 0;  // STREAMON fails with ENOSPC this many times
  std::uint32_t timestamp_flags = V4L2_BUF_FLAG_TIMESTAMP_MONOTONIC;
  bool g_fmt_einval = false;  // v4l2loopback before its producer wrote
  double max_fps = 30.0;
  double frame_period = 1.0 / 30.0;
  std::deque<Event> script;
  // Extra nodes for list_v4l2_devices (path -> device_caps).
  std::map<std::string, std::uint32_t> listing_nodes;

  // --- observation -------------------------------------------------------------
  double clock = 1000.0;
  double slept = 0.0;
  int opens = 0, failed_opens = 0, streamons = 0;
  int outstanding = 0, max_outstanding = 0;  // dequeued, not yet requeued
  int mapped = 0;
  std::set<int> fds;                         // open file descriptors
  Mode current{0, 0, 0};
  double current_fps = 30.0;
  int granted = 0;

  double now() override { return clock; }
  void sleep(double s) override {
    clock += s;
    slept += s;
  }

  int open(const std::string& p, int) override {
    ++opens;
    if (p != path && listing_nodes.count(p) == 0) return fail(ENOENT);
    if (p == path && !present_) {
      if (absent_opens_left_ == 0) {
        present_ = true;  // it came back, re-enumerated: fresh driver state
        buffers_.clear();
        queue_.clear();
        dequeued_.clear();
        granted = 0;
        outstanding = 0;
        current = Mode{0, 0, 0};
      } else {
        if (absent_opens_left_ > 0) --absent_opens_left_;
        ++failed_opens;
        return fail(ENOENT);
      }
    }
    const int fd = next_fd_++;
    fds.insert(fd);
    fd_path_[fd] = p;
    return fd;
  }
  int close(int fd) override {
    if (!fds.erase(fd)) return fail(EBADF);
    if (fd == stream_fd_) {
      streaming_ = false;
      stream_fd_ = -1;
    }
    return 0;
  }

  int ioctl(int fd, unsigned long request, void* arg) override {
    if (!fds.count(fd)) return fail(EBADF);
    if (dead_fds_.count(fd)) return fail(ENODEV);
    const std::uint32_t caps = fd_path_[fd] == path ? device_caps : listing_nodes[fd_path_[fd]];
    switch (request) {
      case VIDIOC_QUERYCAP: {
        auto* c = static_cast<v4l2_capability*>(arg);
        std::memset(c, 0, sizeof *c);
        std::strcpy(reinterpret_cast<char*>(c->driver), "fakecam");
        std::strcpy(reinterpret_cast<char*>(c->card), "Fake 360 camera");
        std::strcpy(reinterpret_cast<char*>(c->bus_info), "usb-fake-1");
        c->capabilities = caps | V4L2_CAP_DEVICE_CAPS;
        c->device_caps = caps;
        return 0;
      }
      case VIDIOC_ENUM_FMT: {
        auto* d = static_cast<v4l2_fmtdesc*>(arg);
        if (!(caps & V4L2_CAP_VIDEO_CAPTURE)) return fail(EINVAL);
        const auto f = formats();
        if (d->index >= f.size()) return fail(EINVAL);
        d->pixelformat = f[d->index];
        d->flags = f[d->index] == V4L2_PIX_FMT_MJPEG ? V4L2_FMT_FLAG_COMPRESSED : 0;
        std::strcpy(reinterpret_cast<char*>(d->description), f[d->index] == V4L2_PIX_FMT_MJPEG ? "Motion-JPEG" : "YUYV 4:2:2");
        return 0;
      }
      case VIDIOC_ENUM_FRAMESIZES: {
        auto* s = static_cast<v4l2_frmsizeenum*>(arg);
        std::vector<Mode> m;
        for (const Mode& x : modes)
          if (x.pixel_format == s->pixel_format) m.push_back(x);
        if (s->index >= m.size()) return fail(EINVAL);
        s->type = V4L2_FRMSIZE_TYPE_DISCRETE;
        s->discrete.width = static_cast<std::uint32_t>(m[s->index].width);
        s->discrete.height = static_cast<std::uint32_t>(m[s->index].height);
        return 0;
      }
      case VIDIOC_ENUM_FRAMEINTERVALS: {
        auto* iv = static_cast<v4l2_frmivalenum*>(arg);
        if (iv->index > 0) return fail(EINVAL);
        iv->type = V4L2_FRMIVAL_TYPE_DISCRETE;
        iv->discrete.numerator = 1;
        iv->discrete.denominator = static_cast<std::uint32_t>(max_fps);
        return 0;
      }
      case VIDIOC_S_FMT: {
        auto* f = static_cast<v4l2_format*>(arg);
        if (streaming_ || granted > 0) return fail(EBUSY);
        std::vector<Mode> m;
        for (const Mode& x : modes)
          if (x.pixel_format == f->fmt.pix.pixelformat) m.push_back(x);
        if (m.empty()) m.push_back(modes.front());  // drivers switch to a format they have
        const int w = static_cast<int>(f->fmt.pix.width), h = static_cast<int>(f->fmt.pix.height);
        current = *std::min_element(m.begin(), m.end(), [&](const Mode& a, const Mode& b) {
          return std::abs(a.width - w) + std::abs(a.height - h) < std::abs(b.width - w) + std::abs(b.height - h);
        });
        fill_format(f);
        return 0;
      }
      case VIDIOC_G_FMT: {
        if (g_fmt_einval || current.width == 0) return fail(EINVAL);
        fill_format(static_cast<v4l2_format*>(arg));
        return 0;
      }
      case VIDIOC_S_PARM: {
        auto* p = static_cast<v4l2_streamparm*>(arg);
        const auto& t = p->parm.capture.timeperframe;
        if (t.numerator > 0) current_fps = std::min(max_fps, static_cast<double>(t.denominator) / t.numerator);
        return 0;
      }
      case VIDIOC_G_PARM: {
        auto* p = static_cast<v4l2_streamparm*>(arg);
        p->parm.capture.capability = V4L2_CAP_TIMEPERFRAME;
        p->parm.capture.timeperframe.numerator = 1000;
        p->parm.capture.timeperframe.denominator = static_cast<std::uint32_t>(std::lround(current_fps * 1000));
        return 0;
      }
      case VIDIOC_REQBUFS: {
        auto* r = static_cast<v4l2_requestbuffers*>(arg);
        if (r->memory != V4L2_MEMORY_MMAP) return fail(EINVAL);
        if (r->count == 0) {
          if (mapped > 0) return fail(EBUSY);  // the kernel refuses while buffers are mapped
          buffers_.clear();
          queue_.clear();
          granted = 0;
          return 0;
        }
        if (streaming_) return fail(EBUSY);
        granted = std::min<int>(static_cast<int>(r->count), max_buffers);
        r->count = static_cast<std::uint32_t>(granted);
        buffers_.assign(granted, std::vector<std::uint8_t>(size_image(), 0));
        queue_.clear();
        return 0;
      }
      case VIDIOC_QUERYBUF: {
        auto* b = static_cast<v4l2_buffer*>(arg);
        if (b->index >= buffers_.size()) return fail(EINVAL);
        b->length = static_cast<std::uint32_t>(buffers_[b->index].size());
        b->m.offset = b->index * 0x100000u;
        return 0;
      }
      case VIDIOC_QBUF: {
        auto* b = static_cast<v4l2_buffer*>(arg);
        if (b->index >= buffers_.size()) return fail(EINVAL);
        if (std::find(queue_.begin(), queue_.end(), b->index) != queue_.end()) return fail(EINVAL);
        if (dequeued_.erase(b->index)) --outstanding;
        queue_.push_back(b->index);
        return 0;
      }
      case VIDIOC_DQBUF:
        return dequeue(static_cast<v4l2_buffer*>(arg));
      case VIDIOC_STREAMON: {
        if (enospc_streamons > 0) {
          --enospc_streamons;
          return fail(ENOSPC);
        }
        streaming_ = true;
        stream_fd_ = fd;
        next_sequence_ = 0;
        ++streamons;
        return 0;
      }
      case VIDIOC_STREAMOFF: {
        streaming_ = false;
        queue_.clear();
        dequeued_.clear();
        outstanding = 0;
        return 0;
      }
      default:
        return fail(ENOTTY);
    }
  }

  void* mmap(std::size_t length, int, int, int fd, off_t offset) override {
    if (!fds.count(fd) || dead_fds_.count(fd)) {
      errno = ENODEV;
      return MAP_FAILED;
    }
    const std::size_t index = static_cast<std::size_t>(offset) / 0x100000u;
    if (index >= buffers_.size() || length != buffers_[index].size()) {
      errno = EINVAL;
      return MAP_FAILED;
    }
    ++mapped;
    return buffers_[index].data();
  }
  int munmap(void*, std::size_t) override {
    --mapped;
    return 0;
  }

  int poll(struct pollfd* p, nfds_t, int timeout_ms) override {
    p->revents = 0;
    if (dead_fds_.count(p->fd)) {
      p->revents = POLLERR | POLLPRI;
      return 1;
    }
    if (script.empty()) {
      std::this_thread::sleep_for(std::chrono::microseconds(200));  // keeps a threaded test from spinning
      clock += timeout_ms * 1e-3;
      return 0;
    }
    Event& e = script.front();
    if (e.kind == Event::kPollTimeout) {
      script.pop_front();
      clock += timeout_ms * 1e-3;
      return 0;
    }
    if (e.kind == Event::kUnplug) {
      absent_opens_left_ = e.absent_opens;
      script.pop_front();  // `e` is gone from here on
      present_ = false;
      for (int fd : fds) dead_fds_.insert(fd);
      streaming_ = false;
      p->revents = POLLERR | POLLPRI;
      return 1;
    }
    p->revents = POLLIN;
    return 1;
  }

  std::size_t queued() const { return queue_.size(); }

 private:
  int fail(int e) {
    errno = e;
    return -1;
  }
  std::vector<std::uint32_t> formats() const {
    std::vector<std::uint32_t> f;
    for (const Mode& m : modes)
      if (std::find(f.begin(), f.end(), m.pixel_format) == f.end()) f.push_back(m.pixel_format);
    return f;
  }
  std::size_t size_image() const {
    return static_cast<std::size_t>(current.width) * current.height * 2;
  }
  void fill_format(v4l2_format* f) const {
    f->fmt.pix.pixelformat = current.pixel_format;
    f->fmt.pix.width = static_cast<std::uint32_t>(current.width);
    f->fmt.pix.height = static_cast<std::uint32_t>(current.height);
    f->fmt.pix.bytesperline = current.pixel_format == V4L2_PIX_FMT_YUYV ? 2u * current.width : 0u;
    f->fmt.pix.sizeimage = static_cast<std::uint32_t>(size_image());
    f->fmt.pix.field = V4L2_FIELD_NONE;
  }
  int dequeue(v4l2_buffer* b) {
    if (!streaming_) return fail(EINVAL);
    if (script.empty()) return fail(EAGAIN);
    Event e = script.front();
    if (e.kind == Event::kEagain) {
      script.pop_front();
      return fail(EAGAIN);
    }
    if (e.kind == Event::kEio) {
      script.pop_front();
      return fail(EIO);
    }
    if (e.kind != Event::kFrame || queue_.empty()) return fail(EAGAIN);
    script.pop_front();
    const std::uint32_t index = queue_.front();
    queue_.pop_front();
    dequeued_.insert(index);
    max_outstanding = std::max(max_outstanding, ++outstanding);
    std::vector<std::uint8_t>& buf = buffers_[index];
    const std::size_t n = std::min(buf.size(), e.payload.size());
    std::copy(e.payload.begin(), e.payload.begin() + static_cast<long>(n), buf.begin());
    if (e.sequence >= 0) next_sequence_ = static_cast<std::uint32_t>(e.sequence);
    const double ts = std::isnan(e.timestamp) ? clock : e.timestamp;
    b->index = index;
    b->bytesused = e.bytesused >= 0 ? static_cast<std::uint32_t>(e.bytesused) : static_cast<std::uint32_t>(n);
    b->flags = timestamp_flags | e.flags | V4L2_BUF_FLAG_DONE;
    b->sequence = next_sequence_++;
    b->timestamp.tv_sec = static_cast<long>(std::floor(ts));
    b->timestamp.tv_usec = static_cast<long>(std::llround((ts - std::floor(ts)) * 1e6));
    b->length = static_cast<std::uint32_t>(buf.size());
    clock += frame_period;
    return 0;
  }

  bool present_ = true;
  int absent_opens_left_ = 0;
  int next_fd_ = 100;
  std::map<int, std::string> fd_path_;
  std::set<int> dead_fds_;
  bool streaming_ = false;
  int stream_fd_ = -1;
  std::uint32_t next_sequence_ = 0;
  std::vector<std::vector<std::uint8_t>> buffers_;
  std::deque<std::uint32_t> queue_;
  std::set<std::uint32_t> dequeued_;
};

}  // namespace odgs::test
