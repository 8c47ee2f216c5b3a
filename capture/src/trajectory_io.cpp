#include "odgs/capture/trajectory_io.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <sstream>

#include "odgs/capture/error.h"
#include "odgs/capture/log_io.h"
#include "text_rows.h"

namespace odgs {

namespace {

// Rows of a TUM file (with_frame_id = false) or a gt.txt (true: the frame id after the stamp).
std::vector<StampedPose> parse_pose_rows(const std::string& path, const std::vector<TextRow>& rows, bool with_frame_id,
                                         QuatOrder order) {
  std::vector<StampedPose> out;
  const std::size_t o = with_frame_id ? 1 : 0;
  for (const TextRow& row : rows) {
    if (with_frame_id)
      expect_columns(path, row, 9, "timestamp frame_id tx ty tz qx qy qz qw (360VO gt.txt)");
    else
      expect_columns(path, row, 8, "timestamp tx ty tz qx qy qz qw");
    StampedPose p;
    p.timestamp = parse_finite(path, row, 0, "timestamp");
    if (with_frame_id) parse_integer(path, row, 1, "frame_id");
    for (int k = 0; k < 3; ++k) p.T_wc.t[k] = parse_finite(path, row, o + 1 + k, "translation");
    double q[4];
    for (int k = 0; k < 4; ++k) q[k] = parse_finite(path, row, o + 4 + k, "quaternion");
    p.T_wc.q = quaternion_from_file_values(q, order, InputError::format(path, row.line, "pose"));
    if (!out.empty() && !(p.timestamp > out.back().timestamp)) {
      throw InputError(path, row.line, "timestamp " + row.fields[0] + " does not increase (previous " +
                                           std::to_string(out.back().timestamp) + ")");
    }
    out.push_back(p);
  }
  return out;
}

}  // namespace

std::vector<StampedPose> read_tum(const std::string& path, QuatOrder order) {
  return parse_pose_rows(path, read_text_rows(path), false, order);
}

std::vector<StampedPose> read_trajectory(const std::string& path, QuatOrder order,
                                         std::vector<std::string>* timestamp_text) {
  const std::vector<TextRow> rows = read_text_rows(path);
  if (rows.empty()) return {};
  const bool named_gt = std::filesystem::path(path).filename() == "gt.txt";
  const bool gt = named_gt || rows.front().fields.size() == 9;
  if (!gt && rows.front().fields.size() != 8)
    throw InputError(path, rows.front().line,
                     "expected 8 columns (TUM: timestamp tx ty tz qx qy qz qw) or 9 (gt.txt: timestamp frame_id tx ty tz "
                     "qx qy qz qw), got " + std::to_string(rows.front().fields.size()));
  std::vector<StampedPose> poses = parse_pose_rows(path, rows, gt, order);
  if (timestamp_text) {
    timestamp_text->clear();
    for (const TextRow& row : rows) timestamp_text->push_back(row.fields[0]);
  }
  return poses;
}

const StampedPose* nearest_pose(const std::vector<StampedPose>& trajectory, double t, double max_dt) {
  const auto it = std::lower_bound(trajectory.begin(), trajectory.end(), t,
                                   [](const StampedPose& p, double v) { return p.timestamp < v; });
  const StampedPose* best = it != trajectory.end() ? &*it : nullptr;
  if (it != trajectory.begin() && (!best || std::abs((it - 1)->timestamp - t) < std::abs(best->timestamp - t)))
    best = &*(it - 1);
  return best && std::abs(best->timestamp - t) <= max_dt ? best : nullptr;
}

void write_tum(const std::string& path, const std::vector<StampedPose>& poses) {
  std::ostringstream s;
  s << "# timestamp tx ty tz qx qy qz qw  (T_wc, camera OpenCV frame, world z up, metres)\n";
  char buf[256];
  for (const auto& p : poses) {
    const auto& q = p.T_wc.q;
    std::snprintf(buf, sizeof buf, "%.6f %.9f %.9f %.9f %.9f %.9f %.9f %.9f\n", p.timestamp, p.T_wc.t.x(),
                  p.T_wc.t.y(), p.T_wc.t.z(), q.x(), q.y(), q.z(), q.w());
    s << buf;
  }
  write_file_atomic(path, s.str());
}

}  // namespace odgs
