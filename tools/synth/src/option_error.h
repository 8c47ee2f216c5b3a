#pragma once
// The error of a bad generator option, naming the option and its command-line flag.
#include <string>

#include "odgs/capture/error.h"

namespace odgs::synth {

[[noreturn]] inline void bad_option(const std::string& field, const std::string& message) {
  throw InputError("synth option '" + field + "' (--" + field + ")", 0, message);
}

}  // namespace odgs::synth
