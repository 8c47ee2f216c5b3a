#pragma once
// The capture clock. Live timestamps (V4L2 TIMESTAMP_MONOTONIC, libcamera FrameMetadata)
// are CLOCK_MONOTONIC; everything that compares against them uses this function.
namespace odgs {

// Seconds on CLOCK_MONOTONIC.
double monotonic_now();
// Seconds on CLOCK_REALTIME (for the per-recording monotonic <-> wall-clock offset).
double realtime_now();

}  // namespace odgs
