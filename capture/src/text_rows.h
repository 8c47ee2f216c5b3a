#pragma once
// Whitespace-separated text tables with '#' comments, parsed with line numbers so
// errors can name "file:line".
#include <string>
#include <vector>

namespace odgs {

struct TextRow {
  int line = 0;
  std::vector<std::string> fields;
};

// Reads every non-blank, non-comment row. Throws InputError if the file cannot be opened.
std::vector<TextRow> read_text_rows(const std::string& path);

// Parses a finite double; throws InputError("file:line: <what> '<text>' is not a finite number").
double parse_finite(const std::string& path, const TextRow& row, std::size_t index, const char* what);
long long parse_integer(const std::string& path, const TextRow& row, std::size_t index, const char* what);
// Throws unless the row has exactly `n` fields, naming the expected layout.
void expect_columns(const std::string& path, const TextRow& row, std::size_t n, const char* layout);

}  // namespace odgs
