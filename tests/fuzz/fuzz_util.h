#pragma once
// Shared by the fuzz targets (tests/fuzz/fuzz_*.cpp). Each target is a libFuzzer entry
// point (LLVMFuzzerTestOneInput). Built with -DODGS_FUZZ=ON (clang) it is a fuzzer; in the
// default build replay_main.cpp runs it over its seed corpus as a ctest (fuzz_seeds_*).
//
// The contract a target checks: bad input may raise odgs::InputError (a clear message,
// exit code 1 in the CLI); anything else leaving the loader (std::bad_alloc, out_of_range,
// a segfault, a sanitizer report) or a loaded result that breaks the loader's promises
// (non-finite values in a map, inconsistent buffers) is a finding: the target aborts.
#include <unistd.h>

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <set>
#include <string>
#include <system_error>

#include "odgs/capture/error.h"

namespace odgs::fuzz {

// Removes `path` (recursively) when the process exits normally: a fuzzing campaign or a
// seed replay leaves nothing behind in $TMPDIR (a crash keeps its scratch files).
inline void remove_at_exit(const std::string& path) {
  static struct Registry {
    std::set<std::string> paths;
    ~Registry() {
      for (const std::string& p : paths) {
        std::error_code ec;
        std::filesystem::remove_all(p, ec);
      }
    }
  } registry;
  registry.paths.insert(path);
}

// A per-process scratch path ending in `ext`, under $TMPDIR (or /tmp), removed at exit.
inline std::string scratch_path(const char* ext) {
  static const std::string dir = [] {
    const char* t = std::getenv("TMPDIR");
    return std::string(t && *t ? t : "/tmp");
  }();
  std::string path = dir + "/odgs_fuzz_" + std::to_string(::getpid()) + ext;
  remove_at_exit(path);
  return path;
}

// Writes the input to a per-process scratch file with extension `ext` and returns its path
// (the loaders under test read files).
inline std::string write_input(const std::uint8_t* data, std::size_t size, const char* ext) {
  const std::string path = scratch_path(ext);
  std::ofstream f(path, std::ios::binary | std::ios::trunc);
  f.write(reinterpret_cast<const char*>(data), static_cast<std::streamsize>(size));
  return path;
}

// Runs `load`; InputError is the expected answer to bad input, returns false then.
template <class F>
bool loads(F&& load) {
  try {
    load();
    return true;
  } catch (const odgs::InputError&) {
    return false;
  }
}

[[noreturn]] inline void finding(const char* target, const std::string& what) {
  std::fprintf(stderr, "fuzz %s: %s\n", target, what.c_str());
  std::abort();
}

}  // namespace odgs::fuzz
