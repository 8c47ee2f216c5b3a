#pragma once
// Per-view exposure: the gain a real 360 camera's auto exposure and white balance put between
// the scene's radiance and each frame,
//   observed_c = exp(log_gain_c) * render_c      (c = R, G, B),
// so that the map holds one radiometry and every view its own gain per channel. Exposure
// time, sensor gain and white balance are multiplicative, and stay so through a power-law
// tone curve ((k x)^g = k^g x^g); an affine offset per view (NeRF-W, Photo-SLAM) is left out
// on purpose: with a map still being fitted, gain and offset trade against each other to
// fake the contrast the map lacks (measured with a first version that had one, on the room of
// tests/splat/exposure_test.cpp filmed at one exposure: every view drifted to gain 1.07,
// offset -0.03). The gain is held as its logarithm: positive, and a mapper's gauge is a mean
// of logs (the geometric mean gain). Identity = the map's own colours.
#include <array>
#include <cstddef>
#include <optional>

namespace odgs::splat {

struct Exposure {
  std::array<float, 3> log_gain{};  // ln of the per-channel gain
  bool identity() const;
  bool is_finite() const;
  std::array<float, 3> gain() const;
  // This exposure relative to `reference` (gains divided by its gains).
  Exposure relative_to(const Exposure& reference) const;
};

// out = exposure(rgb) for `pixels` RGB pixels (in == out allowed).
void apply_exposure(const Exposure& e, const float* rgb, std::size_t pixels, float* out);
// The image brought to the map's radiometry: target / gain (in == out allowed).
void remove_exposure(const Exposure& e, const float* target, std::size_t pixels, float* out);

// Chain rule through apply_exposure: dL_drgb holds dL/d(out) on entry and dL/d(rgb) on return.
void exposure_backward(const Exposure& e, std::size_t pixels, float* dL_drgb);

// The gain that maps `render` onto `target`, per channel, as the ratio of their means over
// the pixels where the map is opaque (alpha >= min_alpha: elsewhere the render shows the
// background, not the scene) and the target is not clipped (no channel at 254 / 255 or
// more). A ratio of means is not biased by zero-mean error of a map still being fitted; a
// least-squares slope would be attenuated toward 0 by it (regression dilution).
// std::nullopt when fewer than min_pixels qualify or a channel of the render is black there:
// the caller keeps its prior.
std::optional<Exposure> fit_exposure(const float* render, const float* alpha, const float* target, std::size_t pixels,
                                     float min_alpha, std::size_t min_pixels);
// The opaque pixels a view's fit needs: 5 % of its pixels.
inline std::size_t exposure_min_pixels(std::size_t pixels) { return pixels / 20; }

}  // namespace odgs::splat
