// Fuzz target: the YAML configuration (load_config) and every binder of its sections.
// Bad YAML, unknown keys, wrong types and out-of-range values are InputErrors.
#include <optional>

#include "config.h"
#include "config_bind.h"
#include "config_bind_node.h"
#include "fuzz_util.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace odgs;
  const std::string path = fuzz::write_input(data, size, ".yaml");
  std::optional<runtime::ConfigSection> loaded;
  if (!fuzz::loads([&] { loaded.emplace(runtime::load_config(path)); })) return 0;
  const runtime::ConfigSection& root = *loaded;
  fuzz::loads([&] { runtime::bind_log(root); });
  fuzz::loads([&] { runtime::bind_train(root); });
  fuzz::loads([&] { runtime::bind_tracker(root); });
  fuzz::loads([&] { runtime::bind_capture(root); });
  fuzz::loads([&] { runtime::bind_mapper(root); });
  fuzz::loads([&] { runtime::bind_node(root); });
  return 0;
}
