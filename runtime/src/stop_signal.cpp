#include "stop_signal.h"

#include <csignal>

namespace odgs::runtime {

namespace {

// A signal handler may only touch lock-free atomics.
static_assert(std::atomic<bool>::is_always_lock_free, "the signal flag must be lock-free");
std::atomic<bool> g_signalled{false};
int g_depth = 0;
struct sigaction g_old_int, g_old_term;

extern "C" void on_stop_signal(int) { g_signalled.store(true); }

}  // namespace

SignalStopGuard::SignalStopGuard() {
  if (g_depth++ > 0) return;
  g_signalled.store(false);
  struct sigaction sa {};
  sa.sa_handler = on_stop_signal;
  sigemptyset(&sa.sa_mask);
  // Restart interrupted system calls (file writes, poll) as std::signal does on glibc: the
  // loops notice the flag at their next poll.
  sa.sa_flags = SA_RESTART;
  sigaction(SIGINT, &sa, &g_old_int);
  sigaction(SIGTERM, &sa, &g_old_term);
}

SignalStopGuard::~SignalStopGuard() {
  if (--g_depth > 0) return;
  sigaction(SIGINT, &g_old_int, nullptr);
  sigaction(SIGTERM, &g_old_term, nullptr);
}

StopToken SignalStopGuard::token() const { return StopToken(&g_signalled); }

}  // namespace odgs::runtime
