#pragma once
// Procedural surface textures: a base pattern (checker, brick, tile or planks with
// per-cell colour jitter), multiplicative value noise, blobs and high-contrast marks on
// jittered grids. Rich in corners at 512 x 256 ERP and never purely periodic, so feature
// matching has unambiguous structure. Colours are sRGB in [0, 1], BGR order.
#include <Eigen/Core>
#include <cstdint>

namespace odgs::synth {

enum class Pattern { kChecker = 0, kBrick, kTiles, kPlanks };

struct Material {
  Pattern pattern = Pattern::kChecker;
  Eigen::Vector3f base = Eigen::Vector3f::Constant(0.5f);  // BGR
  Eigen::Vector3f alt = Eigen::Vector3f::Constant(0.3f);
  Eigen::Vector3f line = Eigen::Vector3f::Constant(0.9f);  // mortar / grout / seams
  double cell_w = 0.4, cell_h = 0.2;                        // pattern cell size, metres
  double line_w = 0.02;
  double jitter = 0.15;                                     // per-cell brightness variation
  double noise_amp = 0.15, noise_scale = 0.6;               // value-noise fbm
  double blob_cell = 0.8, blob_prob = 0.55;                 // blob grid
  double mark_cell = 0.55, mark_prob = 0.5;                 // mark grid
  std::uint64_t key = 0;                                    // per-surface hashing key
};

// A material for surface `surface_id` of a scene with `seed`; `pattern` is chosen by the
// caller (so walls can get distinct patterns).
Material make_material(std::uint64_t seed, int surface_id, Pattern pattern);

// Colour at surface coordinates (s, t) in metres.
Eigen::Vector3f shade_texture(const Material& m, double s, double t);

}  // namespace odgs::synth
