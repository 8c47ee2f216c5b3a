// Fuzz target: load_gaussian_ply (Gaussian maps, INRIA layout). A loaded map must be
// consistent and finite (the loader refuses NaN / Inf), and encode back to a file that
// loads to the same parameters.
#include "fuzz_util.h"
#include "odgs/splat/ply.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace odgs;
  const std::string path = fuzz::write_input(data, size, ".ply");
  splat::GaussianModel m;
  if (!fuzz::loads([&] { m = splat::load_gaussian_ply(path); })) return 0;
  if (!m.consistent()) fuzz::finding("gaussian_ply", "inconsistent model buffers");
  const std::string bad = splat::first_nonfinite(m);
  if (!bad.empty()) fuzz::finding("gaussian_ply", "loaded a non-finite value: " + bad);
  const std::string bytes = splat::encode_gaussian_ply(m);
  const std::string copy = fuzz::write_input(reinterpret_cast<const std::uint8_t*>(bytes.data()), bytes.size(), ".ply");
  const splat::GaussianModel back = splat::load_gaussian_ply(copy);  // must not throw
  if (back.mean != m.mean || back.sh != m.sh || back.opacity != m.opacity || back.log_scale != m.log_scale ||
      back.quat != m.quat)
    fuzz::finding("gaussian_ply", "encode -> load is not the identity");
  return 0;
}
