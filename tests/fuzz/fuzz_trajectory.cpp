// Fuzz target: trajectory tables (TUM and 360VO gt.txt, told apart by column count).
// Loaded poses are finite with unit quaternions and strictly increasing timestamps.
#include <cmath>

#include "fuzz_util.h"
#include "odgs/capture/trajectory_io.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace odgs;
  for (const char* ext : {".tum", "_gt.txt"}) {
    const std::string path = fuzz::write_input(data, size, ext);
    std::vector<StampedPose> poses;
    if (!fuzz::loads([&] { poses = read_trajectory(path); })) continue;
    for (std::size_t i = 0; i < poses.size(); ++i) {
      if (!std::isfinite(poses[i].timestamp) || !poses[i].T_wc.is_finite())
        fuzz::finding("trajectory", "non-finite pose loaded");
      if (std::abs(poses[i].T_wc.q.norm() - 1.0) > 1e-6) fuzz::finding("trajectory", "non-unit quaternion loaded");
      if (i > 0 && !(poses[i].timestamp > poses[i - 1].timestamp))
        fuzz::finding("trajectory", "timestamps do not increase");
    }
  }
  return 0;
}
