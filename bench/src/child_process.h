#pragma once
// Child processes of `odgs bench`: one measured run of a command, its stdout and stderr into
// a log file, so a failed run can be named and read afterwards.
#include <string>
#include <vector>

namespace odgs::bench {

struct ChildResult {
  int exit_code = -1;   // the child's exit status; 128 + N when signal N ended it
  double wall_s = 0.0;  // from start to exit
};

// Runs argv[0] (a path, not searched in PATH) with argv, stdout and stderr appended to
// log_path (created). Throws std::runtime_error when the process cannot be started.
ChildResult run_child(const std::vector<std::string>& argv, const std::string& log_path);

// The same in two steps, for a child that runs while this process does other work (clients
// of a node's render service): start_child returns its pid, wait_child blocks until it ends;
// child_exited polls (true once it ended, with `result` filled).
int start_child(const std::vector<std::string>& argv, const std::string& log_path);
ChildResult wait_child(int pid, double started_wall_s);
bool child_exited(int pid, double started_wall_s, ChildResult* result);
double wall_now_s();  // steady clock, seconds

// The last `lines` non-empty lines of a text file ("" when it cannot be read).
std::string tail_of_file(const std::string& path, int lines);

// Output of a shell command (popen), trailing newline removed; "" when it fails.
std::string command_output(const std::string& shell_command);

}  // namespace odgs::bench
