#pragma once
// Subcommands of the `odgs` executable. Each lives in runtime/commands/<name>.cpp and
// registers itself with ODGS_COMMAND, so adding one needs no edit elsewhere.
#include <functional>
#include <map>
#include <optional>
#include <set>
#include <string>
#include <vector>

namespace odgs::runtime {

// Minimal "--key value" / "--flag" parser. Every option a command reads is marked used;
// finish() rejects the rest, so a typo is an error, never silently ignored.
class Args {
 public:
  // argv[0] is the subcommand name.
  Args(int argc, char** argv);
  const std::string& command() const { return command_; }
  bool flag(const std::string& name);  // "--name" with no value
  bool has(const std::string& name) const;
  // An option with an optional value ("--depth" or "--depth z"): nullopt when absent, ""
  // for the bare flag, else its one value.
  std::optional<std::string> flag_or_value(const std::string& name);
  std::string get(const std::string& name, const std::string& fallback);
  std::string require(const std::string& name);  // throws InputError when absent
  double get_double(const std::string& name, double fallback);
  long long get_int(const std::string& name, long long fallback);
  // The same, refused (InputError naming the flag) outside [lo, hi]: every integer flag a
  // command casts to a narrower type or uses as a size goes through this.
  long long get_int(const std::string& name, long long fallback, long long lo, long long hi);
  // Values of an option that takes several numbers ("--pinhole fx fy cx cy w h").
  std::vector<double> get_doubles(const std::string& name, std::size_t count);
  // Every value of a list option, given as separate words and/or comma-separated
  // ("--budgets 60,120 300"); `fallback` when absent. Empty items are refused.
  std::vector<std::string> get_list(const std::string& name, const std::vector<std::string>& fallback);
  const std::vector<std::string>& positional() const { return positional_; }
  // Removes and returns the first positional argument ("" when none), e.g. the metric of
  // `odgs eval ate`, so finish() does not reject it.
  std::string take_positional();
  void finish() const;  // throws InputError on unused options

 private:
  std::string command_;
  std::map<std::string, std::vector<std::string>> values_;
  std::set<std::string> flags_;
  std::vector<std::string> positional_;
  mutable std::set<std::string> used_;
};

struct Command {
  std::string name;
  std::string summary;  // one line for `odgs --help`
  std::string usage;    // full help for `odgs <name> --help`
  std::function<int(Args&)> run;
};

bool register_command(Command command);
const std::map<std::string, Command>& commands();
int run_main(int argc, char** argv);

}  // namespace odgs::runtime

#define ODGS_CONCAT_INNER(a, b) a##b
#define ODGS_CONCAT(a, b) ODGS_CONCAT_INNER(a, b)
#define ODGS_COMMAND(...) \
  static const bool ODGS_CONCAT(odgs_command_registered_, __LINE__) = ::odgs::runtime::register_command(__VA_ARGS__)
