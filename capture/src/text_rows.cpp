#include "text_rows.h"

#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <sstream>

#include "odgs/capture/error.h"

namespace odgs {

std::vector<TextRow> read_text_rows(const std::string& path) {
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec)) throw InputError(path, 0, "is a directory, not a text file");
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(path, 0, "cannot open file");
  std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  // A UTF-8 byte-order mark (Windows editors) is not part of the first field.
  if (text.compare(0, 3, "\xEF\xBB\xBF") == 0) text.erase(0, 3);
  std::vector<TextRow> rows;
  int n = 0;
  std::size_t pos = 0;
  while (pos < text.size()) {
    // Lines end in \n, \r\n or a lone \r (old Mac files): each counts as one line.
    std::size_t end = text.find_first_of("\r\n", pos);
    if (end == std::string::npos) end = text.size();
    std::string line = text.substr(pos, end - pos);
    pos = end + (end < text.size() && text[end] == '\r' && end + 1 < text.size() && text[end + 1] == '\n' ? 2 : 1);
    ++n;
    const auto hash = line.find('#');
    if (hash != std::string::npos) line.resize(hash);
    std::istringstream s(line);
    TextRow row;
    row.line = n;
    for (std::string f; s >> f;) row.fields.push_back(f);
    if (!row.fields.empty()) rows.push_back(std::move(row));
  }
  return rows;
}

double parse_finite(const std::string& path, const TextRow& row, std::size_t index, const char* what) {
  const std::string& text = row.fields.at(index);
  char* end = nullptr;
  errno = 0;
  const double v = std::strtod(text.c_str(), &end);
  if (end == text.c_str() || *end != '\0' || errno == ERANGE || !std::isfinite(v)) {
    throw InputError(path, row.line, std::string(what) + " '" + text + "' is not a finite number");
  }
  return v;
}

long long parse_integer(const std::string& path, const TextRow& row, std::size_t index, const char* what) {
  const std::string& text = row.fields.at(index);
  char* end = nullptr;
  errno = 0;
  const long long v = std::strtoll(text.c_str(), &end, 10);
  if (end == text.c_str() || *end != '\0' || errno == ERANGE) {
    throw InputError(path, row.line, std::string(what) + " '" + text + "' is not an integer");
  }
  return v;
}

void expect_columns(const std::string& path, const TextRow& row, std::size_t n, const char* layout) {
  if (row.fields.size() != n) {
    throw InputError(path, row.line,
                     "expected " + std::to_string(n) + " columns (" + layout + "), found " +
                         std::to_string(row.fields.size()));
  }
}

}  // namespace odgs
