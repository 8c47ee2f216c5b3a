// Fuzz target: the EuRoC camera tables of `odgs record` folders (data.csv, and frames.csv
// after a "\n--frames--\n" separator in the input). Loaded entries have increasing
// timestamps and lie in cam_dir/data/.
#include <unistd.h>

#include <filesystem>
#include <fstream>

#include "fuzz_util.h"
#include "odgs/capture/euroc.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  namespace fs = std::filesystem;
  using namespace odgs;
  static const fs::path dir = odgs::fuzz::scratch_path("_euroc");
  static const bool made = [] {
    fs::create_directories(dir / "data");
    std::ofstream(dir / "data" / "1000.jpg") << "x";  // some rows may name existing images
    std::ofstream(dir / "data" / "2000.png") << "x";
    return true;
  }();
  (void)made;
  const std::string text(reinterpret_cast<const char*>(data), size), sep = "\n--frames--\n";
  const std::size_t at = text.find(sep);
  std::ofstream(dir / "data.csv", std::ios::trunc) << text.substr(0, at);
  if (at != std::string::npos)
    std::ofstream(dir / "frames.csv", std::ios::trunc) << text.substr(at + sep.size());
  else
    fs::remove(dir / "frames.csv");
  std::vector<EurocEntry> entries;
  if (!fuzz::loads([&] { entries = read_euroc_csv(dir.string()); })) return 0;
  for (std::size_t i = 0; i < entries.size(); ++i) {
    if (i > 0 && !(entries[i].timestamp_ns > entries[i - 1].timestamp_ns))
      fuzz::finding("euroc_csv", "timestamps do not increase");
    if (fs::path(entries[i].path).parent_path() != dir / "data") fuzz::finding("euroc_csv", "image outside data/: " + entries[i].path);
  }
  return 0;
}
