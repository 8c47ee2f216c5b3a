#include "odgs/splat/gaussian_model.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

namespace odgs::splat {

void GaussianModel::resize(std::size_t n) {
  for (int p = 0; p < kNumParams; ++p) buffer(static_cast<Param>(p)).resize(n * kParamWidth[p], 0.0f);
}

std::vector<float>& GaussianModel::buffer(Param p) {
  return const_cast<std::vector<float>&>(static_cast<const GaussianModel&>(*this).buffer(p));
}

const std::vector<float>& GaussianModel::buffer(Param p) const {
  switch (p) {
    case Param::kMean: return mean;
    case Param::kLogScale: return log_scale;
    case Param::kQuat: return quat;
    case Param::kOpacity: return opacity;
    case Param::kSh: return sh;
    default: break;
  }
  throw std::out_of_range("GaussianModel::buffer: bad parameter family");
}

bool GaussianModel::consistent() const {
  const std::size_t n = size();
  for (int p = 0; p < kNumParams; ++p)
    if (buffer(static_cast<Param>(p)).size() != n * kParamWidth[p]) return false;
  return active_sh_degree >= 0 && active_sh_degree <= max_sh_degree && max_sh_degree <= kMaxShDegree;
}

void GaussianModel::append_from(const GaussianModel& other, std::size_t i) {
  for (int p = 0; p < kNumParams; ++p) {
    const auto& src = other.buffer(static_cast<Param>(p));
    auto& dst = buffer(static_cast<Param>(p));
    const std::size_t w = kParamWidth[p];
    dst.insert(dst.end(), src.begin() + i * w, src.begin() + (i + 1) * w);
  }
}

void GaussianModel::keep_only(const std::vector<std::uint8_t>& keep) {
  if (keep.size() != size()) throw std::invalid_argument("GaussianModel::keep_only: mask size differs from model size");
  for (int p = 0; p < kNumParams; ++p) {
    auto& buf = buffer(static_cast<Param>(p));
    const std::size_t w = kParamWidth[p];
    std::size_t out = 0;
    for (std::size_t i = 0; i < keep.size(); ++i) {
      if (!keep[i]) continue;
      if (out != i)
        for (std::size_t k = 0; k < w; ++k) buf[out * w + k] = buf[i * w + k];
      ++out;
    }
    buf.resize(out * w);
  }
}

void GaussianModel::set_rgb(std::size_t i, float r, float g, float b) {
  float* s = &sh[i * kShFloats];
  for (int k = 0; k < kShFloats; ++k) s[k] = 0.0f;
  s[0] = rgb_to_sh_dc(r);
  s[1] = rgb_to_sh_dc(g);
  s[2] = rgb_to_sh_dc(b);
}

void reduce_sh_degree(GaussianModel& m, int degree) {
  if (degree < 0 || degree > kMaxShDegree)
    throw std::invalid_argument("reduce_sh_degree: degree must be in [0, " + std::to_string(kMaxShDegree) + "], got " +
                                std::to_string(degree));
  const int kept = (degree + 1) * (degree + 1) * 3;  // floats per Gaussian of the bands kept
  for (std::size_t i = 0; i < m.size(); ++i)
    std::fill(m.sh.begin() + i * kShFloats + kept, m.sh.begin() + (i + 1) * kShFloats, 0.0f);
  m.max_sh_degree = std::min(m.max_sh_degree, degree);
  m.active_sh_degree = std::min(m.active_sh_degree, m.max_sh_degree);
}

float sigmoid(float x) { return 1.0f / (1.0f + std::exp(-x)); }

float inverse_sigmoid(float y) { return std::log(y / (1.0f - y)); }

}  // namespace odgs::splat
