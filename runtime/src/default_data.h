#pragma once
// The bundled default data set: a synthetic 360VO-style log rendered by odgs_synth on
// first use into a cache directory (nothing binary is committed).
#include <string>

#include "odgs/synth/synth.h"

namespace odgs::runtime {

// Options of the bundled default (512x256, 60 frames, textured room, roaming path).
synth::SynthOptions default_synth_options();
// ${ODGS_CACHE_DIR:-${XDG_CACHE_HOME:-$HOME/.cache}/odgs}
std::string cache_dir();
// Returns the default log directory, rendering it first when it is missing or incomplete.
// Rendering goes to a temporary directory that is renamed when complete, so an
// interrupted run never leaves a half-written log behind.
std::string ensure_default_log(bool verbose);

}  // namespace odgs::runtime
