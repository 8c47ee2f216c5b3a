#include "record_summary.h"

#include <cstdio>

namespace odgs::runtime {
namespace {

double duration_s(const RecordResult& r) { return r.frames > 1 ? r.last_timestamp - r.first_timestamp : 0.0; }

}  // namespace

Json record_summary_json(const std::string& device, const RecordResult& r) {
  const V4l2Counters& c = r.counters;
  const double duration = duration_s(r);
  Json j;
  j["device"] = device;
  j["frames"] = r.frames;
  j["duration_s"] = number_or_null(duration);
  j["mean_fps"] = number_or_null(duration > 0 ? (r.frames - 1) / duration : 0.0);
  j["gaps"] = r.gaps;
  j["driver_drops"] = c.driver_drops;
  j["rejected"] = c.rejected();
  j["error_flagged"] = c.error_flagged;
  j["empty"] = c.empty;
  j["truncated"] = c.truncated_jpeg;
  j["stale"] = c.stale;
  j["stale_tails_trimmed"] = c.stale_tail;
  j["poll_timeouts"] = c.poll_timeouts;
  j["stream_restarts"] = c.stream_restarts;
  j["reconnects"] = c.reconnects;
  j["timestamp_fallbacks"] = c.timestamp_fallbacks;
  j["end_reason"] = r.end_reason;
  return j;
}

std::string record_summary_line(const RecordResult& r) {
  const V4l2Counters& c = r.counters;
  char line[512];
  std::snprintf(line, sizeof line,
                "recorded %lld frames over %.3f s (%s): %lld driver drops, %lld rejected buffers, %lld reconnects, "
                "%lld gaps",
                static_cast<long long>(r.frames), duration_s(r), r.end_reason.c_str(),
                static_cast<long long>(c.driver_drops), static_cast<long long>(c.rejected()),
                static_cast<long long>(c.reconnects), static_cast<long long>(r.gaps));
  return line;
}

}  // namespace odgs::runtime
