#pragma once
// What `odgs record` reports when it stops: record_summary.json and the one-line summary.
#include <string>

#include "json.h"
#include "odgs/capture/stream_recorder.h"

namespace odgs::runtime {

// Frames, duration, mean rate, gaps, the capture counters and why the recording ended.
Json record_summary_json(const std::string& device, const RecordResult& r);

// "recorded N frames over T s (reason): D driver drops, R rejected buffers, ..."
std::string record_summary_line(const RecordResult& r);

}  // namespace odgs::runtime
