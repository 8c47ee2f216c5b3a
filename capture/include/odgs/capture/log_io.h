#pragma once
// 360VO-style logs:
//   DIR/images/NNNNNN.png|jpg       ERP frames, sorted by name (W = 2H, all the same size)
//   DIR/gt.txt                      optional: "timestamp frame_id tx ty tz qx qy qz qw" (T_wc)
//   DIR/depth/NNNNNN.png            optional: 16-bit ray range in mm (0 = no hit)
//   DIR/persp/views.txt             optional: "file frame_id fx fy cx cy w h tx ty tz qx qy qz qw"
//   DIR/timestamps.txt              optional: "timestamp frame_id" (our extension: written by
//                                   LogWriter when some frame has no pose, so times survive)
// frame_id is the numeric stem of the image file (or its index when stems are not numeric).
#include <opencv2/core.hpp>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "odgs/capture/camera_model.h"
#include "odgs/capture/frame.h"
#include "odgs/capture/pose.h"

namespace odgs {

struct LogReadOptions {
  QuatOrder quat_order = QuatOrder::kXYZW;  // public 360VO files are ambiguous
  double fps_without_gt = 10.0;             // timestamp = index / fps for frames without a file time
  bool require_poses = false;               // every frame must have a gt row
  void check() const;                       // throws InputError (fps_without_gt must be > 0)
};

struct LogFrame {
  std::string name;        // "000012.png"
  std::string image_path;  // absolute or relative to the cwd
  std::string depth_path;  // "" when there is none
  std::int64_t frame_id = 0;
  double timestamp = 0.0;
  std::optional<Pose> T_wc;
};

struct PerspectiveView {
  std::string name;        // file name inside persp/
  std::string image_path;
  std::int64_t frame_id = 0;
  Pinhole camera{1, 1, 0.5, 0.5, 1, 1};
  Pose T_wc;
};

struct Log360 {
  std::string root;
  int width = 0;
  int height = 0;
  std::vector<LogFrame> frames;
  std::vector<PerspectiveView> views;

  bool all_frames_have_poses() const;
  std::shared_ptr<const Equirectangular> camera() const;
  // Loads frame i: image checked against the log size; depth (metres) when asked and present.
  Frame load_frame(std::size_t i, bool with_depth = false) const;
};

// Reads and validates a log directory (throws InputError naming file and line).
Log360 read_log(const std::string& dir, const LogReadOptions& options = {});

// Reads an image, throwing InputError when missing, unreadable, or (if expected > 0)
// of another size. Returns CV_8UC3 BGR.
cv::Mat read_image_checked(const std::string& path, int expected_width = 0, int expected_height = 0);
// 16-bit mm range PNG <-> CV_32F metres (0 = no hit; >= 65.535 m clamps).
cv::Mat read_depth_png(const std::string& path);
void write_depth_png(const std::string& path, const cv::Mat& range_m);

// Writes a log incrementally. Images are PNG; gt.txt, views.txt written by finish().
class LogWriter {
 public:
  explicit LogWriter(const std::string& dir);
  // Returns the file name used ("%06d.png" of the running index). Throws InputError
  // when the image is empty, not W = 2H, of another size than the first frame, or when
  // the timestamp does not increase (the reader would reject the log).
  std::string add_frame(const cv::Mat& image_bgr, double timestamp, const std::optional<Pose>& T_wc,
                        const cv::Mat& range_m = cv::Mat());
  void add_view(const std::string& name, const cv::Mat& image_bgr, std::int64_t frame_id,
                const Pinhole& camera, const Pose& T_wc);
  void finish();

 private:
  std::string dir_;
  std::int64_t next_id_ = 0;
  std::vector<LogFrame> frames_;
  std::vector<PerspectiveView> views_;
  bool any_pose_ = false;
  cv::Size size_;
};

// Writes `data` to `path` atomically: temp file in the same directory, fsync, rename.
// A kill at any moment leaves the previous file intact; temp files of earlier writes of
// `path` whose process is gone are removed first. Errors name `path` (and the temp file).
void write_file_atomic(const std::string& path, const std::string& data);
// Removes the temp files that killed writes of `path` left behind (their pid is gone).
void remove_stale_temp_files(const std::string& path);

}  // namespace odgs
