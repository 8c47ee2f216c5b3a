#include "default_data.h"

#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <iostream>

#include "odgs/capture/error.h"
#include "odgs/capture/log_io.h"

namespace odgs::runtime {
namespace fs = std::filesystem;

synth::SynthOptions default_synth_options() {
  synth::SynthOptions o;
  o.width = 512;
  o.num_frames = 60;
  o.fps = 10.0;
  o.scene = "room";
  o.trajectory = "roam";
  o.seed = 0;
  o.persp_every = 10;
  o.persp_size = 128;
  return o;
}

std::string cache_dir() {
  if (const char* d = std::getenv("ODGS_CACHE_DIR")) return d;
  if (const char* x = std::getenv("XDG_CACHE_HOME")) return (fs::path(x) / "odgs").string();
  if (const char* h = std::getenv("HOME")) return (fs::path(h) / ".cache" / "odgs").string();
  return (fs::temp_directory_path() / "odgs-cache").string();
}

static bool log_complete(const std::string& dir, int frames) {
  try {
    const Log360 log = read_log(dir);
    return static_cast<int>(log.frames.size()) == frames && log.all_frames_have_poses();
  } catch (const InputError&) {
    return false;
  }
}

std::string ensure_default_log(bool verbose) {
  const synth::SynthOptions o = default_synth_options();
  const std::string name = "default-" + o.scene + "-" + o.trajectory + "-" + std::to_string(o.width) + "-" +
                           std::to_string(o.num_frames) + "-seed" + std::to_string(o.seed);
  const fs::path dir = fs::path(cache_dir()) / name;
  if (fs::exists(dir / "synth.json") && fs::exists(dir / "points3d.ply") && log_complete(dir.string(), o.num_frames))
    return dir.string();
  fs::create_directories(dir.parent_path());
  const fs::path tmp = dir.parent_path() / (name + ".tmp." + std::to_string(::getpid()));
  fs::remove_all(tmp);
  if (verbose) std::cerr << "odgs: rendering the bundled default log into " << dir.string() << " (first use only)\n";
  synth::write_synth_log(tmp.string(), o, {}, [&](int done, int total) {
    if (verbose && (done % 10 == 0 || done == total)) std::cerr << "synth: frame " << done << "/" << total << "\n";
  });
  fs::remove_all(dir);
  fs::rename(tmp, dir);
  return dir.string();
}

}  // namespace odgs::runtime
