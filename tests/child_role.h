// Child processes for tests that must kill or signal a process: the test binary re-executes
// itself (posix_spawn of /proc/self/exe) with `--odgs-child-role NAME ARGS...`, and the suite's
// main runs the registered role instead of the tests. A fresh exec, unlike a bare fork() of a
// test process that already runs thread pools, is also what ThreadSanitizer supports (it
// refuses to start threads after a multi-threaded fork).
#pragma once

#include <sys/types.h>

#include <string>
#include <vector>

namespace odgs::test {

// A role's body: returns the child's exit code (or does not return, e.g. killed by a signal).
using ChildRoleFn = int (*)(const std::vector<std::string>& args);

// Registers a role under `name` (at static-initialisation time; see ODGS_CHILD_ROLE).
bool register_child_role(const char* name, ChildRoleFn fn);

// Starts this test binary in role `name` with `args`; returns the child's pid (throws
// std::runtime_error when the spawn fails). The caller waits for it with waitpid.
pid_t spawn_child_role(const std::string& name, const std::vector<std::string>& args = {});

// For the suite's main: when argv asks for a role, runs it and returns true with its exit code.
bool run_child_role_if_asked(int argc, char** argv, int* exit_code);

}  // namespace odgs::test

// Defines a role: ODGS_CHILD_ROLE(kill_me) { ...; return 0; }  (args: the strings passed to
// spawn_child_role). The body runs in the child's main, after static initialisation.
#define ODGS_CHILD_ROLE(name)                                                                  \
  static int odgs_child_role_##name(const std::vector<std::string>& args);                   \
  [[maybe_unused]] static const bool odgs_child_role_registered_##name =                      \
      ::odgs::test::register_child_role(#name, &odgs_child_role_##name);                      \
  static int odgs_child_role_##name([[maybe_unused]] const std::vector<std::string>& args)
