#pragma once
// Deterministic hashing and random numbers for the synthetic scene. Own implementation
// (not <random> distributions, whose output is library-specific) so a seed gives the
// same scene everywhere.
#include <cstdint>

namespace odgs::synth {

inline std::uint64_t mix64(std::uint64_t x) {
  // SplitMix64 finaliser.
  x += 0x9e3779b97f4a7c15ULL;
  x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ULL;
  x = (x ^ (x >> 27)) * 0x94d049bb133111ebULL;
  return x ^ (x >> 31);
}

inline std::uint64_t hash_combine(std::uint64_t a, std::uint64_t b) { return mix64(a ^ mix64(b)); }

// Hash of a key and a 2D integer cell -> [0, 1).
inline double hash_unit(std::uint64_t key, std::int64_t ix, std::int64_t iy, std::uint64_t salt = 0) {
  const std::uint64_t h = mix64(key ^ mix64(static_cast<std::uint64_t>(ix) * 0x632be59bd9b4e019ULL ^
                                            mix64(static_cast<std::uint64_t>(iy) + 0x85ebca6bULL * (salt + 1))));
  return static_cast<double>(h >> 11) * (1.0 / 9007199254740992.0);
}

class Rng {
 public:
  explicit Rng(std::uint64_t seed) : state_(mix64(seed ^ 0x5851f42d4c957f2dULL)) {}
  std::uint64_t next() {
    state_ += 0x9e3779b97f4a7c15ULL;
    std::uint64_t z = state_;
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
    return z ^ (z >> 31);
  }
  double uniform() { return static_cast<double>(next() >> 11) * (1.0 / 9007199254740992.0); }  // [0, 1)
  double uniform(double lo, double hi) { return lo + (hi - lo) * uniform(); }
  int below(int n) { return static_cast<int>(uniform() * n); }  // [0, n)

 private:
  std::uint64_t state_;
};

}  // namespace odgs::synth
