#pragma once
// Robust V4L2 streaming capture (capture.md §2): by-id path, capability checks, format
// negotiation with read-back, mmap buffers, poll with timeout, rejection of error-flagged /
// empty / truncated buffers, drops from sequence gaps, monotonic timestamps, ENOSPC at
// STREAMON reported, and ENODEV (unplug) -> close, back off, reopen, renegotiate, signal a
// gap. Buffers are copied and requeued at once; decoding is the consumer's job.
// OpenCV-free (see raw_frame.h).
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "odgs/capture/raw_frame.h"
#include "odgs/capture/v4l2_sys.h"

namespace odgs {

struct V4l2Options {
  std::string device = "/dev/video0";  // prefer /dev/v4l/by-id/...-video-index0: it survives re-enumeration
  std::string pixel_format = "MJPG";   // MJPG | YUYV (any fourcc the device lists)
  int width = 1280;
  int height = 720;
  double fps = 30.0;                   // 0: keep the driver's rate
  int buffers = 4;                     // asked for; the driver may grant fewer
  double poll_timeout_s = 1.0;         // poll waits max(this, 3 frame periods)
  int timeouts_before_restart = 3;     // consecutive poll timeouts -> STREAMOFF/STREAMON
  int restarts_before_reopen = 2;      // restarts without a frame -> close and reopen
  int eio_before_restart = 5;          // consecutive EIO from DQBUF -> restart
  double backoff_initial_s = 0.5;      // reopen back-off after ENODEV, doubling ...
  double backoff_max_s = 5.0;          // ... up to this
  double reconnect_timeout_s = 0.0;    // give up after this long without the device (0: never)
  bool reject_stale = true;            // drop buffers stamped before STREAMON (monotonic stamps only)
  bool verbose = true;                 // one stderr line per recoverable event
  void check() const;                  // throws InputError
};

struct V4l2Format {
  std::uint32_t pixel_format = 0;
  int width = 0;
  int height = 0;
  int bytes_per_line = 0;
  int size_image = 0;
  double fps = 0.0;               // read back with G_PARM (0: unknown)
  bool size_adjusted = false;     // the driver changed the requested size
  int buffers_granted = 0;
};

struct V4l2Counters {
  std::int64_t frames = 0;              // delivered
  std::int64_t driver_drops = 0;        // from sequence gaps
  std::int64_t error_flagged = 0;       // V4L2_BUF_FLAG_ERROR
  std::int64_t empty = 0;               // bytesused == 0
  std::int64_t truncated_jpeg = 0;      // MJPEG without SOI/EOI
  std::int64_t stale = 0;               // stamped before STREAMON
  std::int64_t eagain = 0;              // DQBUF said EAGAIN after poll
  std::int64_t eio = 0;
  std::int64_t poll_timeouts = 0;
  std::int64_t stream_restarts = 0;
  std::int64_t reconnects = 0;          // successful reopen after loss
  std::int64_t timestamp_fallbacks = 0; // frames stamped at dequeue (driver type UNKNOWN/COPY)
  std::int64_t stale_tail = 0;          // MJPEG delivered with non-zero bytes after its EOI (trimmed)
  std::int64_t rejected() const { return error_flagged + empty + truncated_jpeg + stale; }
};

enum class GrabStatus {
  kFrame,       // *out holds a frame
  kNoFrame,     // timeout / EAGAIN / rejected buffer / recovered: call again
  kStopped,     // should_stop() said so
  kDeviceLost,  // reconnect_timeout_s passed without the device
};

class V4l2Capture {
 public:
  V4l2Capture(V4l2Sys& sys, V4l2Options options);
  ~V4l2Capture();
  V4l2Capture(const V4l2Capture&) = delete;
  V4l2Capture& operator=(const V4l2Capture&) = delete;

  // Opens, checks, negotiates, maps and starts streaming. Throws InputError with the
  // reason (missing device, metadata node, format not offered, ENOSPC = USB bandwidth).
  void open();
  // Waits for one frame (at most one poll timeout). After an unplug it backs off and
  // reopens (calling should_stop between attempts), then resumes with a gap flagged.
  GrabStatus grab(RawFrame* out, const std::function<bool()>& should_stop = {});
  void close();
  bool is_open() const { return fd_ >= 0; }

  const V4l2Format& format() const { return format_; }
  const V4l2Counters& counters() const { return counters_; }
  const V4l2Options& options() const { return options_; }
  std::string card() const { return card_; }
  std::string driver() const { return driver_; }

 private:
  struct Buffer {
    void* address = nullptr;
    std::size_t length = 0;
  };
  void open_device();                    // throws InputError; the steps below in order
  void open_node();
  void check_capabilities();
  void check_offered_format(std::uint32_t fourcc);
  void negotiate_format(std::uint32_t fourcc);
  void negotiate_frame_rate();
  void start_stream();                   // REQBUFS/mmap/QBUF/STREAMON; throws
  void stop_stream();
  void teardown();                       // stop, unmap, close (never throws)
  bool restart_stream();                 // false when the device went away
  bool reconnect(const std::function<bool()>& should_stop, GrabStatus* status);
  void device_lost(const std::string& why);
  int poll_timeout_ms() const;
  // The steps of grab(), each applying its part of the recovery policy (capture.md §2).
  struct Dequeued {  // what grab() keeps of a dequeued v4l2_buffer
    std::uint32_t index = 0;
    std::size_t used = 0;          // payload bytes (bytesused within the buffer); 0 when the index is invalid
    bool valid_index = false, error_flagged = false, monotonic = false;
    std::int64_t sequence = 0;
    double timestamp = 0.0, dequeue_time = 0.0;
  };
  bool wait_readable(short* revents);                 // poll; timeouts restart / drop the stream
  bool dequeue(short revents, Dequeued* d);           // VIDIOC_DQBUF; EAGAIN / EIO / loss
  void copy_and_requeue(const Dequeued& d, RawFrame* out);
  void count_sequence_gap(std::int64_t sequence);
  bool accept_payload(const Dequeued& d, RawFrame* out);  // rejections counted; JPEG cut at its EOI
  void fill_frame(const Dequeued& d, RawFrame* out);
  void note(const std::string& message) const;
  [[noreturn]] void fail(const std::string& message) const;

  V4l2Sys& sys_;
  V4l2Options options_;
  int fd_ = -1;
  std::vector<Buffer> buffers_;
  bool streaming_ = false;
  V4l2Format format_;
  V4l2Counters counters_;
  std::string card_, driver_;
  double streamon_time_ = 0.0;
  bool have_last_sequence_ = false;
  std::int64_t last_sequence_ = 0;
  std::int64_t lost_pending_ = 0;
  bool reconnect_pending_ = false;
  int consecutive_timeouts_ = 0;
  int restarts_without_frame_ = 0;
  int consecutive_eio_ = 0;
  bool ever_opened_ = false;
};

}  // namespace odgs
