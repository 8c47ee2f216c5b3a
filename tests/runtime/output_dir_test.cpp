// Output folders are proven writable before any long work (issue 11: an unwritable folder
// was found only after the training budget, and the map was lost).
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <unistd.h>

#include <filesystem>
#include <fstream>

#include "input_error_message.h"
#include "odgs/capture/error.h"
#include "output_dir.h"

using odgs::test::input_error_message;
namespace fs = std::filesystem;
using ::testing::HasSubstr;

TEST(OutputDir, CreatesProvesAndRefuses) {
  const fs::path root = fs::temp_directory_path() / ("odgs_outdir_" + std::to_string(::getpid()));
  fs::remove_all(root);
  const fs::path nested = root / "a" / "b";
  EXPECT_NO_THROW(odgs::runtime::prepare_output_dir(nested.string()));
  EXPECT_TRUE(fs::is_directory(nested));
  EXPECT_TRUE(fs::is_empty(nested)) << "the probe file must not stay";
  // A file where the folder should be, and a folder under a file.
  std::ofstream(root / "file") << "x";
  EXPECT_THAT(input_error_message([&] { odgs::runtime::prepare_output_dir((root / "file").string()); }),
              HasSubstr("not a folder"));
  EXPECT_THAT(input_error_message([&] { odgs::runtime::prepare_output_dir((root / "file" / "sub").string()); }),
              HasSubstr("cannot create the output folder"));
  // Stale outputs of an earlier run go; others stay.
  std::ofstream(nested / "metrics.json") << "{}";
  std::ofstream(nested / "map.ply") << "ply";
  odgs::runtime::remove_stale_outputs(nested.string(), {"metrics.json", "checkpoint.json"});
  EXPECT_FALSE(fs::exists(nested / "metrics.json"));
  EXPECT_TRUE(fs::exists(nested / "map.ply"));
  fs::remove_all(root);
}
