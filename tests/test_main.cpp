// The main of every GoogleTest suite: gtest_main's, plus the child roles of child_role.h,
// plus one scratch folder per test process: TMPDIR points into it (so every
// fs::temp_directory_path() fixture, and every child process, writes there) and it is
// removed when the tests end, whatever they left behind (ODGS_KEEP_TEST_FILES=1 keeps it
// and prints where). A process killed by ctest's timeout leaves it; nothing else does.
#include <gmock/gmock.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <system_error>

#include "child_role.h"

namespace {

std::filesystem::path make_scratch_dir() {
  const char* t = std::getenv("TMPDIR");
  const std::filesystem::path base = t && *t ? t : "/tmp";
  const std::filesystem::path dir = base / ("odgs_test_" + std::to_string(::getpid()));
  std::error_code ec;
  std::filesystem::remove_all(dir, ec);
  std::filesystem::create_directories(dir, ec);
  if (ec) {
    std::fprintf(stderr, "test main: cannot create the scratch folder %s (%s); using %s\n", dir.c_str(),
                 ec.message().c_str(), base.c_str());
    return {};
  }
  ::setenv("TMPDIR", dir.c_str(), 1);
  return dir;
}

}  // namespace

int main(int argc, char** argv) {
  int exit_code = 0;
  // Child roles run inside their parent's scratch folder (TMPDIR inherited).
  if (odgs::test::run_child_role_if_asked(argc, argv, &exit_code)) return exit_code;
  const std::filesystem::path scratch = make_scratch_dir();
  ::testing::InitGoogleMock(&argc, argv);
  const int rc = RUN_ALL_TESTS();
  if (!scratch.empty()) {
    const char* keep = std::getenv("ODGS_KEEP_TEST_FILES");
    if (keep && *keep && std::string(keep) != "0") {
      std::printf("test main: kept the test files in %s\n", scratch.c_str());
    } else {
      std::error_code ec;
      std::filesystem::remove_all(scratch, ec);
    }
  }
  return rc;
}
