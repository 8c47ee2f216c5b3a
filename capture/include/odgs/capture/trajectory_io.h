#pragma once
// TUM trajectories: one row "timestamp tx ty tz qx qy qz qw" per pose (T_wc), '#' comments.
#include <string>
#include <vector>

#include "odgs/capture/pose.h"

namespace odgs {

struct StampedPose {
  double timestamp = 0.0;
  Pose T_wc;
};

// Reads a TUM file. Throws InputError naming file and line on: wrong column count,
// non-numeric or NaN values, non-unit quaternion (|q| off by > 1e-3), timestamps that do
// not strictly increase.
std::vector<StampedPose> read_tum(const std::string& path, QuatOrder order = QuatOrder::kXYZW);
// A TUM file (8 columns) or a 360VO gt.txt (9: timestamp frame_id tx ty tz qx qy qz qw),
// told apart by the first row's column count; a file named gt.txt must have 9 (a row that
// lost its frame id is not silently read as TUM). The same checks as read_tum. An empty
// file (only comments) gives no poses. timestamp_text, when given, receives each row's
// timestamp as written (file names that match the file's own stamps).
std::vector<StampedPose> read_trajectory(const std::string& path, QuatOrder order = QuatOrder::kXYZW,
                                         std::vector<std::string>* timestamp_text = nullptr);
// The pose of `trajectory` (sorted by timestamp, as the readers return it) nearest in time
// to t, or nullptr when none is within max_dt seconds.
const StampedPose* nearest_pose(const std::vector<StampedPose>& trajectory, double t, double max_dt);
// Writes atomically (temp file + fsync + rename).
void write_tum(const std::string& path, const std::vector<StampedPose>& poses);

}  // namespace odgs
