#include "odgs/splat/exposure.h"

#include <algorithm>
#include <cmath>

namespace odgs::splat {

namespace {
// A pixel with a channel at 254 / 255 or above is taken as clipped by the sensor: it says only
// that the radiance was at least that, and left in the ratio it pulls a bright frame's gain low.
constexpr float kSaturated = 253.5f / 255.0f;
}  // namespace

bool Exposure::identity() const { return log_gain[0] == 0.0f && log_gain[1] == 0.0f && log_gain[2] == 0.0f; }

bool Exposure::is_finite() const {
  return std::isfinite(log_gain[0]) && std::isfinite(log_gain[1]) && std::isfinite(log_gain[2]);
}

std::array<float, 3> Exposure::gain() const {
  return {std::exp(log_gain[0]), std::exp(log_gain[1]), std::exp(log_gain[2])};
}

Exposure Exposure::relative_to(const Exposure& reference) const {
  Exposure e;
  for (int c = 0; c < 3; ++c) e.log_gain[c] = log_gain[c] - reference.log_gain[c];
  return e;
}

void apply_exposure(const Exposure& e, const float* rgb, std::size_t pixels, float* out) {
  const std::array<float, 3> g = e.gain();
  for (std::size_t i = 0; i < pixels; ++i)
    for (int c = 0; c < 3; ++c) out[3 * i + c] = g[c] * rgb[3 * i + c];
}

void remove_exposure(const Exposure& e, const float* target, std::size_t pixels, float* out) {
  const std::array<float, 3> g = e.gain();
  for (std::size_t i = 0; i < pixels; ++i)
    for (int c = 0; c < 3; ++c) out[3 * i + c] = target[3 * i + c] / g[c];
}

void exposure_backward(const Exposure& e, std::size_t pixels, float* dL_drgb) {
  const std::array<float, 3> g = e.gain();
  for (std::size_t i = 0; i < pixels; ++i)
    for (int c = 0; c < 3; ++c) dL_drgb[3 * i + c] *= g[c];
}

std::optional<Exposure> fit_exposure(const float* render, const float* alpha, const float* target, std::size_t pixels,
                                     float min_alpha, std::size_t min_pixels) {
  std::size_t n = 0;
  double sx[3] = {}, sy[3] = {};
  for (std::size_t i = 0; i < pixels; ++i) {
    if (!(alpha[i] >= min_alpha)) continue;
    const float* y = target + 3 * i;
    if (std::max({y[0], y[1], y[2]}) >= kSaturated) continue;  // clipped: the radiance was at least this
    ++n;
    for (int c = 0; c < 3; ++c) sx[c] += render[3 * i + c], sy[c] += target[3 * i + c];
  }
  if (n < min_pixels || n == 0) return std::nullopt;
  Exposure e;
  for (int c = 0; c < 3; ++c) {
    if (!(sx[c] / n > 0.5 / 255.0)) return std::nullopt;  // black to 8-bit quantisation: no gain to tell
    const double g = sy[c] / sx[c];
    if (!(g > 0) || !std::isfinite(g)) return std::nullopt;
    e.log_gain[c] = static_cast<float>(std::log(g));
  }
  return e;
}

}  // namespace odgs::splat
