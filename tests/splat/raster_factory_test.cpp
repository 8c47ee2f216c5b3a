// Rasterizer backend factory: make_rasterizer("cpu" | "cuda" | "cuda-emulated" | "auto"), rasterizer_backends(), and
// the error for an unknown name.
#include <gtest/gtest.h>

#include <algorithm>
#include <string>

#include "odgs/capture/error.h"
#include "odgs/splat/raster_engine.h"
#include "odgs/splat/rasterizer.h"

namespace odgs::splat {
namespace {

TEST(RasterFactory, BuildsTheListedBackends) {
  const std::vector<std::string> names = rasterizer_backends();
  ASSERT_FALSE(names.empty());
  EXPECT_NE(std::find(names.begin(), names.end(), "cpu"), names.end());
  const bool cuda_usable = cuda_unavailable_reason().empty();
  for (const std::string& n : names) {
    if (n == "cuda" && !cuda_usable) {  // built, but this machine has no device: a clear error
      EXPECT_THROW(make_rasterizer(n), InputError);
      continue;
    }
    auto r = make_rasterizer(n);
    ASSERT_TRUE(r) << n;
    EXPECT_EQ(r->name().rfind(n, 0), 0u) << r->name() << " does not start with " << n;
  }
  // "auto" is the best usable backend: the first listed, or the CPU where CUDA has no device.
  const std::string best = names.front() == "cuda" && !cuda_usable ? "cpu" : names.front();
  EXPECT_EQ(make_rasterizer("auto")->name().rfind(best, 0), 0u);
}

// The name logs and reports print before any render is the one a default render uses (it
// said "cpu-scalar" on an AVX-512 machine until the first forward).
TEST(RasterFactory, NameBeforeTheFirstRenderIsTheKernelItWillUse) {
  auto r = make_cpu_rasterizer();
  const std::string before = r->name();
  EXPECT_EQ(before, std::string("cpu-") + to_string(best_blend_kernel()));
  GaussianModel m;
  m.resize(1);
  m.mean[2] = 2.0f;
  m.quat[0] = 1.0f;
  RenderOutput out;
  r->forward(m, Equirectangular(32, 16), Pose(), RenderOptions{}, &out);
  EXPECT_EQ(r->name(), before);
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
