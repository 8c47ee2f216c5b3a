// Rasterizer backend factory: make_rasterizer("cpu" | "auto"), rasterizer_backends(), and
// the error for an unknown name.
#include <gtest/gtest.h>

#include <algorithm>
#include <string>

#include "odgs/capture/error.h"
#include "odgs/splat/rasterizer.h"

namespace odgs::splat {
namespace {

TEST(RasterFactory, BuildsTheListedBackends) {
  const std::vector<std::string> names = rasterizer_backends();
  ASSERT_FALSE(names.empty());
  EXPECT_NE(std::find(names.begin(), names.end(), "cpu"), names.end());
  for (const std::string& n : names) {
    auto r = make_rasterizer(n);
    ASSERT_TRUE(r) << n;
    EXPECT_EQ(r->name().rfind(n, 0), 0u) << r->name() << " does not start with " << n;
  }
  // "auto" is the best built backend: the first listed.
  EXPECT_EQ(make_rasterizer("auto")->name().rfind(names.front(), 0), 0u);
}

TEST(RasterFactory, UnknownNameListsTheValidOnes) {
  for (const char* bad : {"gpu", "", "CPU", "cuda-nope"}) {
    try {
      make_rasterizer(bad);
      FAIL() << "no error for '" << bad << "'";
    } catch (const InputError& e) {
      const std::string msg = e.what();
      EXPECT_NE(msg.find(std::string("'") + bad + "'"), std::string::npos) << msg;
      EXPECT_NE(msg.find("auto"), std::string::npos) << msg;
      for (const std::string& n : rasterizer_backends()) EXPECT_NE(msg.find(n), std::string::npos) << msg;
    }
  }
}

}  // namespace
}  // namespace odgs::splat
