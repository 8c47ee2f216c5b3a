#pragma once
// JSON output of odgs (metrics.json, checkpoint.json, track.json, `odgs eval --json`, the
// mapping node's report.json): documents are built as nlohmann::ordered_json, so keys stay in
// the order they are written, and go through one writer so every file has the same layout
// and rules (non-finite numbers are null, invalid UTF-8 in strings is replaced, atomic write).
#include <nlohmann/json.hpp>

#include <string>

namespace odgs::runtime {

using Json = nlohmann::ordered_json;

// `v`, or null when it is NaN or infinite (JSON has no such numbers).
Json number_or_null(double v);

// Text of a document: containers holding only scalars on one line ("resolution": [512, 256],
// one per-frame record per line), the others one member per line, indented by 2; ends with
// a newline (readable in a diff; every reader of these files parses them as JSON).
std::string json_text(const Json& j);

// json_text(j) written atomically (odgs::write_file_atomic: temp file, fsync, rename).
void write_json_atomic(const std::string& path, const Json& j);

}  // namespace odgs::runtime
