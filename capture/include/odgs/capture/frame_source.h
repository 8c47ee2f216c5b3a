#pragma once
// One interface for everything that yields frames: live cameras (V4L2, libcamera) and
// replays (360VO log, EuRoC/ASL folder, folder + timestamps.txt, ERP video).
//
// Contract of next():
//  * returns the next Frame, or std::nullopt at the end of the stream (replay) or when the
//    source was stopped / gave up (live; stats().end_reason says why);
//  * Frame::timestamp is the capture time in seconds: CLOCK_MONOTONIC at capture for live
//    sources, the recorded time for replays (never the time of processing);
//  * Frame::sequence increases; Frame::gap_before is set when frames were lost (driver
//    drops, rejected/corrupt frames, mailbox overwrites) or the device reconnected since
//    the previous frame returned, so the mapper can treat it as a tracking gap;
//  * recoverable problems (a corrupt frame in a replay, an error-flagged buffer) are
//    counted in stats() and reported on stderr, never fatal; bad input (missing file,
//    unsupported device) throws InputError at construction.
#include <cstdint>
#include <memory>
#include <optional>
#include <string>

#include "odgs/capture/clock.h"
#include "odgs/capture/frame.h"

namespace odgs {

// Counters every source exports (the ones that do not apply stay 0).
struct SourceStats {
  std::int64_t frames = 0;              // frames returned by next()
  std::int64_t driver_drops = 0;        // frames lost before us (V4L2 sequence gaps)
  std::int64_t rejected = 0;            // frames we received but rejected (error flag, empty, truncated JPEG)
  std::int64_t corrupt = 0;             // replay frames that could not be decoded (skipped)
  std::int64_t mailbox_overwrites = 0;  // frames the consumer never saw (keep-latest policy)
  std::int64_t poll_timeouts = 0;       // live: poll() returned with no frame
  std::int64_t stream_restarts = 0;     // live: STREAMOFF/STREAMON after repeated timeouts or errors
  std::int64_t reconnects = 0;          // live: device lost (ENODEV) and reopened
  std::int64_t gaps = 0;                // frames returned with gap_before set
  double last_age_s = 0.0;              // age (now - capture time) of the last frame at consumption
  double max_age_s = 0.0;
  double mean_age_s = 0.0;
  std::string end_reason;               // why next() returned nullopt ("" while running)
};

// Deterministic: every frame, as fast as the consumer pulls (tests, offline mapping).
// Real time: frames are released on their timestamps through a keep-latest mailbox, so a
// slow consumer loses frames the way it would with a live camera.
enum class ReplayMode { kDeterministic, kRealTime };

class FrameSource {
 public:
  virtual ~FrameSource() = default;
  virtual std::optional<Frame> next() = 0;
  virtual SourceStats stats() const = 0;
  virtual std::string describe() const = 0;
  // Asks a live/threaded source to stop; next() then returns nullopt. Replays ignore it.
  virtual void stop() {}
};

}  // namespace odgs
