#pragma once
// The message of an expected odgs::InputError, shared by every test suite.
#include <gtest/gtest.h>

#include <exception>
#include <string>
#include <utility>

#include "odgs/capture/error.h"

namespace odgs::test {

// Runs f, which must throw odgs::InputError; returns its message ("" plus a test failure
// when it throws nothing or something else).
template <typename F>
std::string input_error_message(F&& f) {
  try {
    std::forward<F>(f)();
  } catch (const InputError& e) {
    return e.what();
  } catch (const std::exception& e) {
    ADD_FAILURE() << "expected odgs::InputError, got another exception: " << e.what();
    return "";
  }
  ADD_FAILURE() << "expected odgs::InputError, nothing was thrown";
  return "";
}

}  // namespace odgs::test
