#pragma once
// Errors for bad input. Every message names the file (and line / field where
// there is one) so a user can fix the input without reading our code.
#include <stdexcept>
#include <string>

namespace odgs {

// Thrown for malformed or missing user input (files, YAML, command lines).
class InputError : public std::runtime_error {
 public:
  explicit InputError(const std::string& what) : std::runtime_error(what) {}
  // "<file>:<line>: <message>" (line <= 0 omits the line).
  InputError(const std::string& file, int line, const std::string& message)
      : std::runtime_error(format(file, line, message)) {}

  static std::string format(const std::string& file, int line, const std::string& message) {
    return line > 0 ? file + ":" + std::to_string(line) + ": " + message : file + ": " + message;
  }
};

}  // namespace odgs
