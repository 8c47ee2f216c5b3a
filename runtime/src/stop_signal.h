#pragma once
// Cooperative stopping. Long loops in library code (run_training, the mapping node) poll a
// StopToken between units of work and wind down cleanly (save a checkpoint, write their
// report) instead of dying mid-write. SignalStopGuard turns SIGINT (Ctrl-C) and SIGTERM
// (systemd, docker stop) into such a request.
#include <atomic>

namespace odgs::runtime {

// A read-only view of a stop flag. Default-constructed: never requests a stop.
class StopToken {
 public:
  StopToken() = default;
  explicit StopToken(const std::atomic<bool>* flag) : flag_(flag) {}
  bool stop_requested() const { return flag_ != nullptr && flag_->load(); }

 private:
  const std::atomic<bool>* flag_ = nullptr;
};

// Owns a stop flag; request_stop() may be called from any thread. Must outlive its tokens.
class StopSource {
 public:
  void request_stop() { flag_.store(true); }
  StopToken token() const { return StopToken(&flag_); }

 private:
  std::atomic<bool> flag_{false};
};

// While a guard lives, SIGINT and SIGTERM only set a process-wide flag (the handler does
// nothing else, so it is async-signal-safe), which token() reports; a second signal before
// the guard goes ends the process with that signal's default action (the atomic writes
// leave the previous outputs intact). Guards nest: the
// outermost installs the handlers and clears the flag, and restores the previous handlers
// when it goes; an inner guard keeps a request already made. Create and destroy guards on
// one thread (the main thread).
class SignalStopGuard {
 public:
  SignalStopGuard();
  ~SignalStopGuard();
  SignalStopGuard(const SignalStopGuard&) = delete;
  SignalStopGuard& operator=(const SignalStopGuard&) = delete;
  StopToken token() const;
};

}  // namespace odgs::runtime
