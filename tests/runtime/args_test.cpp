#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <vector>

#include "input_error_message.h"
#include "command.h"
#include "odgs/capture/error.h"

using odgs::test::input_error_message;
using odgs::InputError;
using odgs::runtime::Args;
using ::testing::HasSubstr;

namespace {

Args make(std::vector<std::string> words) {
  static std::vector<std::string> storage;
  storage = std::move(words);
  static std::vector<char*> argv;
  argv.clear();
  for (auto& w : storage) argv.push_back(w.data());
  return Args(static_cast<int>(argv.size()), argv.data());
}

}  // namespace

TEST(Args, ParsesValuesFlagsAndNegativeNumbers) {
  Args a = make({"render", "--map", "m.ply", "--pose", "1", "-2.5", "3", "0", "0", "0", "1", "--verbose", "--erp=512"});
  EXPECT_EQ(a.command(), "render");
  EXPECT_EQ(a.get("map", ""), "m.ply");
  const auto pose = a.get_doubles("pose", 7);
  ASSERT_EQ(pose.size(), 7u);
  EXPECT_DOUBLE_EQ(pose[1], -2.5);
  EXPECT_TRUE(a.flag("verbose"));
  EXPECT_EQ(a.get_int("erp", 0), 512);
  EXPECT_EQ(a.get_double("missing", 4.5), 4.5);
  EXPECT_NO_THROW(a.finish());
}

TEST(Args, RejectsUnknownOptionsAndBadNumbers) {
  Args a = make({"train", "--itertions", "5", "--log", "x"});
  a.get("log", "");
  EXPECT_THAT(input_error_message([&] { a.finish(); }), HasSubstr("unknown option --itertions"));

  Args b = make({"train", "--iterations", "five"});
  EXPECT_THAT(input_error_message([&] { b.get_int("iterations", 0); }), HasSubstr("is not an integer"));

  Args c = make({"train"});
  EXPECT_THAT(input_error_message([&] { c.require("log"); }), HasSubstr("--log is required"));

  Args d = make({"render", "--pinhole", "1", "2"});
  EXPECT_THAT(input_error_message([&] { d.get_doubles("pinhole", 6); }), HasSubstr("takes 6 numbers, got 2"));

  Args e = make({"render", "--out"});
  EXPECT_THAT(input_error_message([&] { e.get("out", ""); }), HasSubstr("--out needs a value"));

  Args f = make({"render", "stray"});
  EXPECT_THAT(input_error_message([&] { f.finish(); }), HasSubstr("unexpected argument 'stray'"));
}

// Issue 11: integer flags used as sizes were cast unchecked (--erp 20000000000 printed a
// negative size, --max-gaussians -1 meant unlimited).
TEST(Args, IntegerRangesAndOverflowAreRefused) {
  Args a = make({"render", "--erp", "20000000000", "--sh", "-5", "--big", "99999999999999999999", "--ok", "7"});
  EXPECT_THAT(input_error_message([&] { a.get_int("erp", 0, 0, 16384); }), HasSubstr("--erp must be in [0, 16384], got 20000000000"));
  EXPECT_THAT(input_error_message([&] { a.get_int("sh", -1, -1, 3); }), HasSubstr("--sh must be in [-1, 3], got -5"));
  EXPECT_THAT(input_error_message([&] { a.get_int("big", 0); }), HasSubstr("is out of range"));
  EXPECT_EQ(a.get_int("ok", 0, 0, 7), 7);
  EXPECT_EQ(a.get_int("absent", 3, 0, 7), 3);
}
