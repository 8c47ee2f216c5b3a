#include "child_role.h"

#include <spawn.h>
#include <unistd.h>

#include <cstring>
#include <iostream>
#include <map>
#include <stdexcept>

extern char** environ;

namespace odgs::test {
namespace {

constexpr const char* kRoleFlag = "--odgs-child-role";

std::map<std::string, ChildRoleFn>& roles() {
  static std::map<std::string, ChildRoleFn> r;  // function-local: safe during static init
  return r;
}

}  // namespace

bool register_child_role(const char* name, ChildRoleFn fn) {
  return roles().emplace(name, fn).second;
}

pid_t spawn_child_role(const std::string& name, const std::vector<std::string>& args) {
  if (roles().count(name) == 0) throw std::runtime_error("spawn_child_role: no role named " + name);
  std::vector<std::string> words = {"/proc/self/exe", kRoleFlag, name};
  words.insert(words.end(), args.begin(), args.end());
  std::vector<char*> argv;
  for (std::string& w : words) argv.push_back(w.data());
  argv.push_back(nullptr);
  pid_t pid = -1;
  const int rc = posix_spawn(&pid, "/proc/self/exe", nullptr, nullptr, argv.data(), environ);
  if (rc != 0) throw std::runtime_error("spawn_child_role " + name + ": " + std::strerror(rc));
  return pid;
}

bool run_child_role_if_asked(int argc, char** argv, int* exit_code) {
  if (argc < 3 || std::strcmp(argv[1], kRoleFlag) != 0) return false;
  const auto it = roles().find(argv[2]);
  if (it == roles().end()) {
    std::cerr << argv[0] << ": no child role named " << argv[2] << "\n";
    *exit_code = 125;
    return true;
  }
  try {
    *exit_code = it->second(std::vector<std::string>(argv + 3, argv + argc));
  } catch (const std::exception& e) {
    std::cerr << "child role " << argv[2] << ": " << e.what() << "\n";
    *exit_code = 124;
  }
  return true;
}

}  // namespace odgs::test
