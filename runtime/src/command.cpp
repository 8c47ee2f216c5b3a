#include "command.h"

#include <cerrno>

#include <cmath>
#include <cstdlib>
#include <iostream>

#include "odgs/capture/error.h"

namespace odgs::runtime {

Args::Args(int argc, char** argv) {
  if (argc > 0) command_ = argv[0];
  for (int i = 1; i < argc; ++i) {
    std::string a = argv[i];
    if (a.rfind("--", 0) == 0 && a.size() > 2) {
      std::string key = a.substr(2);
      const auto eq = key.find('=');
      if (eq != std::string::npos) {
        values_[key.substr(0, eq)].push_back(key.substr(eq + 1));
        continue;
      }
      // Collect following values until the next option. A negative number is a value.
      std::vector<std::string> vals;
      while (i + 1 < argc) {
        const std::string next = argv[i + 1];
        const bool is_option = next.rfind("--", 0) == 0 && next.size() > 2 && !std::isdigit(static_cast<unsigned char>(next[2]));
        if (is_option) break;
        vals.push_back(next);
        ++i;
      }
      if (vals.empty()) {
        flags_.insert(key);
      } else {
        auto& dst = values_[key];
        dst.insert(dst.end(), vals.begin(), vals.end());
      }
    } else {
      positional_.push_back(a);
    }
  }
}

bool Args::flag(const std::string& name) {
  used_.insert(name);
  if (values_.count(name)) throw InputError("--" + name + " takes no value");
  return flags_.count(name) > 0;
}

std::optional<std::string> Args::flag_or_value(const std::string& name) {
  used_.insert(name);
  if (flags_.count(name)) return std::string();
  if (!values_.count(name)) return std::nullopt;
  return get(name, "");
}

bool Args::has(const std::string& name) const {
  return values_.count(name) > 0 || flags_.count(name) > 0;
}

std::string Args::get(const std::string& name, const std::string& fallback) {
  used_.insert(name);
  const auto it = values_.find(name);
  if (it == values_.end()) {
    if (flags_.count(name)) throw InputError("--" + name + " needs a value");
    return fallback;
  }
  if (it->second.size() != 1) throw InputError("--" + name + " takes exactly one value");
  return it->second[0];
}

std::vector<std::string> Args::get_list(const std::string& name, const std::vector<std::string>& fallback) {
  used_.insert(name);
  const auto it = values_.find(name);
  if (it == values_.end()) {
    if (flags_.count(name)) throw InputError("--" + name + " needs a value");
    return fallback;
  }
  std::vector<std::string> out;
  for (const std::string& v : it->second) {
    std::size_t start = 0;
    while (true) {
      const std::size_t comma = v.find(',', start);
      const std::string item = v.substr(start, comma == std::string::npos ? std::string::npos : comma - start);
      if (item.empty()) throw InputError("--" + name + ": empty item in '" + v + "'");
      out.push_back(item);
      if (comma == std::string::npos) break;
      start = comma + 1;
    }
  }
  return out;
}

std::string Args::require(const std::string& name) {
  if (!has(name)) throw InputError("--" + name + " is required (see odgs " + command_ + " --help)");
  return get(name, "");
}

static double to_double(const std::string& name, const std::string& text) {
  char* end = nullptr;
  const double v = std::strtod(text.c_str(), &end);
  if (end == text.c_str() || *end != '\0' || !std::isfinite(v))
    throw InputError("--" + name + " value '" + text + "' is not a finite number");
  return v;
}

double Args::get_double(const std::string& name, double fallback) {
  const std::string s = get(name, "");
  return s.empty() ? fallback : to_double(name, s);
}

long long Args::get_int(const std::string& name, long long fallback) {
  const std::string s = get(name, "");
  if (s.empty()) return fallback;
  char* end = nullptr;
  errno = 0;
  const long long v = std::strtoll(s.c_str(), &end, 10);
  if (end == s.c_str() || *end != '\0') throw InputError("--" + name + " value '" + s + "' is not an integer");
  if (errno == ERANGE) throw InputError("--" + name + " value '" + s + "' is out of range");
  return v;
}

long long Args::get_int(const std::string& name, long long fallback, long long lo, long long hi) {
  const long long v = get_int(name, fallback);
  if (v < lo || v > hi)
    throw InputError("--" + name + " must be in [" + std::to_string(lo) + ", " + std::to_string(hi) + "], got " +
                     std::to_string(v));
  return v;
}

std::vector<double> Args::get_doubles(const std::string& name, std::size_t count) {
  used_.insert(name);
  const auto it = values_.find(name);
  if (it == values_.end()) return {};
  if (it->second.size() != count)
    throw InputError("--" + name + " takes " + std::to_string(count) + " numbers, got " +
                     std::to_string(it->second.size()));
  std::vector<double> out;
  for (const auto& s : it->second) out.push_back(to_double(name, s));
  return out;
}

std::string Args::take_positional() {
  if (positional_.empty()) return "";
  std::string first = positional_.front();
  positional_.erase(positional_.begin());
  return first;
}

void Args::finish() const {
  for (const auto& kv : values_)
    if (!used_.count(kv.first)) throw InputError("unknown option --" + kv.first + " (see odgs " + command_ + " --help)");
  for (const auto& f : flags_)
    if (!used_.count(f)) throw InputError("unknown option --" + f + " (see odgs " + command_ + " --help)");
  if (!positional_.empty()) throw InputError("unexpected argument '" + positional_[0] + "'");
}

static std::map<std::string, Command>& registry() {
  static std::map<std::string, Command> r;
  return r;
}

bool register_command(Command command) {
  registry()[command.name] = std::move(command);
  return true;
}

const std::map<std::string, Command>& commands() { return registry(); }

static void print_help() {
  std::cout << "odgs — omnidirectional Gaussian-splatting mapping node\n\n"
               "usage: odgs <command> [options]      odgs <command> --help\n\ncommands:\n";
  for (const auto& kv : registry()) {
    std::string pad(kv.first.size() < 10 ? 10 - kv.first.size() : 1, ' ');
    std::cout << "  " << kv.first << pad << kv.second.summary << "\n";
  }
}

int run_main(int argc, char** argv) {
  if (argc < 2 || std::string(argv[1]) == "--help" || std::string(argv[1]) == "-h" || std::string(argv[1]) == "help") {
    print_help();
    return argc < 2 ? 2 : 0;
  }
  const auto it = registry().find(argv[1]);
  if (it == registry().end()) {
    std::cerr << "odgs: unknown command '" << argv[1] << "'\n";
    print_help();
    return 2;
  }
  for (int i = 2; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--help" || a == "-h") {
      std::cout << "odgs " << it->first << " — " << it->second.summary << "\n\n" << it->second.usage << "\n";
      return 0;
    }
  }
  try {
    Args args(argc - 1, argv + 1);
    return it->second.run(args);
  } catch (const InputError& e) {
    // Errors raised by the command's own flag checks already carry "odgs <command>[ <sub>]: ":
    // print that prefix once.
    std::string prefix = "odgs " + it->first + ": ";
    std::string what = e.what();
    if (what.rfind("odgs " + it->first, 0) == 0) {
      const std::size_t colon = what.find(": ");
      if (colon != std::string::npos) {
        prefix = what.substr(0, colon + 2);
        what.erase(0, colon + 2);
      }
    }
    std::cerr << prefix << "error: " << what << "\n";
    return 1;
  } catch (const std::exception& e) {
    std::cerr << "odgs " << it->first << ": internal error: " << e.what() << "\n";
    return 3;
  }
}

}  // namespace odgs::runtime
