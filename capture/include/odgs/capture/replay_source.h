#pragma once
// Replay sources behind FrameSource (see frame_source.h for the contract):
//  * 360VO-style log (log_io.h), with ground-truth poses and optional depth;
//  * EuRoC/ASL folder: mav0/cam0/data.csv + data/<ns>.jpg|png (euroc.h; what `odgs record` writes);
//  * plain folder + timestamps.txt: rows "timestamp [filename]" (seconds; integer values
//    above 1e12 are taken as nanoseconds); without file names the rows pair with the
//    folder's images in name order;
//  * ERP video through OpenCV/FFmpeg, stamped with the stream's PTS (CAP_PROP_POS_MSEC).
// A missing file or folder throws InputError at construction; an image that cannot be
// decoded in the middle is reported on stderr, counted in stats().corrupt, skipped, and
// the next frame carries gap_before.
#include <memory>
#include <string>

#include "odgs/capture/camera_model.h"
#include "odgs/capture/frame_source.h"
#include "odgs/capture/log_io.h"

namespace odgs {

struct ReplayOptions {
  ReplayMode mode = ReplayMode::kDeterministic;
  double speed = 1.0;                           // real-time mode: playback rate (2 = twice as fast)
  std::shared_ptr<const CameraModel> camera;    // model of the images; default: ERP when W == 2H, else none
  bool with_depth = false;                      // 360VO logs: load depth/ when present
  bool verbose = true;                          // report skipped frames on stderr
  void check() const;                           // throws InputError
};

std::unique_ptr<FrameSource> make_log_replay(const std::string& dir, const LogReadOptions& log_options = {},
                                             const ReplayOptions& options = {});
std::unique_ptr<FrameSource> make_euroc_replay(const std::string& root, const ReplayOptions& options = {});
std::unique_ptr<FrameSource> make_folder_replay(const std::string& dir, const ReplayOptions& options = {});
std::unique_ptr<FrameSource> make_video_replay(const std::string& path, const ReplayOptions& options = {});

// Picks the reader from what `path` holds: a video file, a EuRoC folder (mav0/ or data.csv),
// a folder with timestamps.txt, or a 360VO log (images/).
std::unique_ptr<FrameSource> open_replay(const std::string& path, const ReplayOptions& options = {},
                                         const LogReadOptions& log_options = {});

// Real-time replay: a thread pulls `inner` (deterministic) and releases each frame when
// its timestamp comes due (relative to the first, divided by `speed`) into a keep-latest
// mailbox; next() takes from the mailbox, so a slow consumer loses frames (counted as
// mailbox_overwrites, gap_before set) exactly like with a live camera.
std::unique_ptr<FrameSource> make_real_time(std::unique_ptr<FrameSource> inner, double speed = 1.0);

}  // namespace odgs
