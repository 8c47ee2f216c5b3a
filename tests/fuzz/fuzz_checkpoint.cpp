// Fuzz target: the mapping node's checkpoint reader (load_checkpoint). A loaded checkpoint
// has a consistent, finite model and finite view poses, and saves back.
#include "fuzz_util.h"
#include "odgs/splat/map_checkpoint.h"
#include "odgs/splat/ply.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace odgs;
  const std::string path = fuzz::write_input(data, size, ".odgs");
  splat::MapCheckpoint c;
  if (!fuzz::loads([&] { c = splat::load_checkpoint(path); })) return 0;
  if (!c.model.consistent()) fuzz::finding("checkpoint", "inconsistent model");
  if (!splat::first_nonfinite(c.model).empty()) fuzz::finding("checkpoint", "non-finite model value loaded");
  for (const auto& v : c.views)
    if (!v.T_wc_frontend.is_finite() || !v.T_correction.is_finite()) fuzz::finding("checkpoint", "non-finite view pose");
  try {
    static const bool registered = (fuzz::remove_at_exit(path + ".again"), true);
    (void)registered;
    splat::save_checkpoint(path + ".again", c);
  } catch (const std::exception& e) {
    fuzz::finding("checkpoint", std::string("a loaded checkpoint does not save: ") + e.what());
  }
  return 0;
}
