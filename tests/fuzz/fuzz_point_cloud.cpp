// Fuzz target: read_point_cloud (ASCII / binary PLY point clouds for initialisation).
// Loaded coordinates are finite, colours in [0, 1], one colour per point when present.
#include <cmath>

#include "fuzz_util.h"
#include "odgs/splat/ply.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace odgs;
  const std::string path = fuzz::write_input(data, size, ".ply");
  splat::PointCloud pc;
  if (!fuzz::loads([&] { pc = splat::read_point_cloud(path); })) return 0;
  if (pc.has_color() && pc.rgb.size() != pc.xyz.size()) fuzz::finding("point_cloud", "colour count != point count");
  for (const auto& p : pc.xyz)
    if (!p.allFinite()) fuzz::finding("point_cloud", "non-finite coordinate loaded");
  for (const auto& c : pc.rgb)
    if (!(c.minCoeff() >= 0.0f && c.maxCoeff() <= 1.0f)) fuzz::finding("point_cloud", "colour outside [0, 1]");
  return 0;
}
