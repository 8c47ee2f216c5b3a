#include "json.h"

#include <cmath>

#include "odgs/capture/log_io.h"

namespace odgs::runtime {

namespace {

std::string scalar_text(const Json& j) {
  // nlohmann writes the shortest text that reads back as the same double, and null for
  // non-finite numbers; replacing invalid UTF-8 keeps a path with odd bytes from aborting a report.
  return j.dump(-1, ' ', false, Json::error_handler_t::replace);
}

bool is_flat(const Json& j) {
  for (const auto& e : j) {
    if (e.is_structured()) return false;
  }
  return true;
}

void append(const Json& j, int indent, std::string* out);

void append_inline(const Json& j, std::string* out) {
  const bool object = j.is_object();
  *out += object ? "{" : "[";
  bool first = true;
  for (auto it = j.begin(); it != j.end(); ++it) {
    if (!first) *out += ", ";
    first = false;
    if (object) *out += scalar_text(Json(it.key())) + ": ";
    *out += scalar_text(*it);
  }
  *out += object ? "}" : "]";
}

void append_expanded(const Json& j, int indent, std::string* out) {
  const bool object = j.is_object();
  const std::string pad(static_cast<std::size_t>(indent + 2), ' ');
  *out += object ? "{\n" : "[\n";
  bool first = true;
  for (auto it = j.begin(); it != j.end(); ++it) {
    if (!first) *out += ",\n";
    first = false;
    *out += pad;
    if (object) *out += scalar_text(Json(it.key())) + ": ";
    append(*it, indent + 2, out);
  }
  *out += "\n" + std::string(static_cast<std::size_t>(indent), ' ') + (object ? "}" : "]");
}

void append(const Json& j, int indent, std::string* out) {
  if (!j.is_structured()) {
    *out += scalar_text(j);
  } else if (j.empty() || is_flat(j)) {
    append_inline(j, out);
  } else {
    append_expanded(j, indent, out);
  }
}

}  // namespace

Json number_or_null(double v) { return std::isfinite(v) ? Json(v) : Json(nullptr); }

std::string json_text(const Json& j) {
  std::string out;
  // The top level is always expanded, so every top-level key starts a line.
  if (j.is_structured() && !j.empty())
    append_expanded(j, 0, &out);
  else
    append(j, 0, &out);
  return out + "\n";
}

void write_json_atomic(const std::string& path, const Json& j) { odgs::write_file_atomic(path, json_text(j)); }

}  // namespace odgs::runtime
