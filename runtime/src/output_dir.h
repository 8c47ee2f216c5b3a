#pragma once
// Output folders are checked before any long work: a run that would fail to write its map
// after a training budget (read-only disk, a file where the folder should be, no
// permission) fails at once, naming the folder.
#include <string>
#include <vector>

namespace odgs::runtime {

// Creates `dir` (and parents) and proves it writable with a probe file (created, synced,
// removed). Throws InputError naming `dir` and the system's reason.
void prepare_output_dir(const std::string& dir);

// Removes `names` inside `dir` (outputs of an earlier run that this run rewrites only at
// its end, so a stale one never sits beside a newer map); missing files are fine.
void remove_stale_outputs(const std::string& dir, const std::vector<std::string>& names);

}  // namespace odgs::runtime
