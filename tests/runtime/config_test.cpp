#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "config.h"
#include "odgs/capture/error.h"

using odgs::InputError;
using namespace odgs::runtime;
using ::testing::HasSubstr;

namespace {

std::string write_yaml(const std::string& name, const std::string& text) {
  const auto dir = std::filesystem::temp_directory_path() / "odgs_config_test";
  std::filesystem::create_directories(dir);
  const auto p = (dir / name).string();
  std::ofstream(p) << text;
  return p;
}

std::string error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

}  // namespace

TEST(Config, TypedLookupsAndErrorsNameFileAndKey) {
  const auto path = write_yaml("a.yaml", "train:\n  iterations: 100\n  lr: 0.5\n  name: x\n  flag: true\n");
  const ConfigSection root = load_config(path);
  const ConfigSection train = root.section("train");
  EXPECT_EQ(train.get_int("iterations"), 100);
  EXPECT_DOUBLE_EQ(train.get_double("lr"), 0.5);
  EXPECT_TRUE(train.get_bool("flag"));
  EXPECT_EQ(train.get_int("absent", 7), 7);
  const std::string missing = error_of([&] { train.get_double("absent"); });
  EXPECT_THAT(missing, HasSubstr(path));
  EXPECT_THAT(missing, HasSubstr("'train.absent' is missing"));
  const std::string wrong = error_of([&] { train.get_int("name"); });
  EXPECT_THAT(wrong, HasSubstr("'train.name' must be an integer"));
  EXPECT_THAT(wrong, HasSubstr(":4:"));
}

TEST(Config, UnknownKeysAndSyntaxErrorsAreReported) {
  const auto path = write_yaml("b.yaml", "train:\n  iterations: 1\n  typo_key: 2\n");
  const ConfigSection train = load_config(path).section("train");
  const std::string unknown = error_of([&] { train.check_keys({"iterations"}); });
  EXPECT_THAT(unknown, HasSubstr("unknown key 'train.typo_key'"));
  EXPECT_THAT(unknown, HasSubstr(":3:"));

  const auto bad = write_yaml("c.yaml", "train: [1, 2\n");
  EXPECT_THAT(error_of([&] { load_config(bad); }), HasSubstr("YAML syntax error"));
  EXPECT_THAT(error_of([&] { load_config("/nonexistent/x.yaml"); }), HasSubstr("configuration file is missing"));
}

TEST(Config, BundledDefaultLoads) {
  const ConfigSection root = load_config(default_config_path());
  EXPECT_TRUE(root.has("log"));
  EXPECT_EQ(root.section("log").get_string("quat_order"), "xyzw");
}
