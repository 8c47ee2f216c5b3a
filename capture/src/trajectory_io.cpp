#include "odgs/capture/trajectory_io.h"

#include <cstdio>
#include <sstream>

#include "odgs/capture/error.h"
#include "odgs/capture/log_io.h"
#include "text_rows.h"

namespace odgs {

std::vector<StampedPose> read_tum(const std::string& path, QuatOrder order) {
  std::vector<StampedPose> out;
  for (const TextRow& row : read_text_rows(path)) {
    expect_columns(path, row, 8, "timestamp tx ty tz qx qy qz qw");
    StampedPose p;
    p.timestamp = parse_finite(path, row, 0, "timestamp");
    for (int k = 0; k < 3; ++k) p.T_wc.t[k] = parse_finite(path, row, 1 + k, "translation");
    double q[4];
    for (int k = 0; k < 4; ++k) q[k] = parse_finite(path, row, 4 + k, "quaternion");
    p.T_wc.q = quaternion_from_file_values(q, order, InputError::format(path, row.line, "pose"));
    if (!out.empty() && !(p.timestamp > out.back().timestamp)) {
      throw InputError(path, row.line, "timestamp " + row.fields[0] + " does not increase (previous " +
                                           std::to_string(out.back().timestamp) + ")");
    }
    out.push_back(p);
  }
  return out;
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
