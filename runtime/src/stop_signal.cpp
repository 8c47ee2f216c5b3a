#include "stop_signal.h"

#include <csignal>

namespace odgs::runtime {

namespace {

// A signal handler may only touch lock-free atomics.
static_assert(std::atomic<bool>::is_always_lock_free, "the signal flag must be lock-free");
std::atomic<bool> g_signalled{false};
int g_depth = 0;
struct sigaction g_old_int, g_old_term;

// The first signal asks the loops to wind down (save, report); a second one while that
// runs (a save or an evaluation taking long, a user pressing Ctrl-C again, a supervisor's
// repeated SIGTERM) ends the process at once with the signal's default action. Every map,
// checkpoint and report is written atomically, so the previous files stay intact.
// sigaction and raise are async-signal-safe.
extern "C" void on_stop_signal(int sig) {
  if (g_signalled.exchange(true)) {
    struct sigaction dfl {};
    dfl.sa_handler = SIG_DFL;
    sigemptyset(&dfl.sa_mask);
    sigaction(sig, &dfl, nullptr);
    raise(sig);
  }
}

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
