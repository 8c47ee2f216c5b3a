// The main of every GoogleTest suite: gtest_main's, plus the child roles of child_role.h.
#include <gmock/gmock.h>

#include "child_role.h"

int main(int argc, char** argv) {
  int exit_code = 0;
  if (odgs::test::run_child_role_if_asked(argc, argv, &exit_code)) return exit_code;
  ::testing::InitGoogleMock(&argc, argv);
  return RUN_ALL_TESTS();
}
