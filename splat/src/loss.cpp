#include "odgs/splat/loss.h"

#include <algorithm>
#include <cmath>
#include <string>
#include <thread>

#include "odgs/capture/conventions.h"
#include "odgs/capture/error.h"

namespace odgs::splat {

namespace ssim_avx2 {
double ssim_channel(const float* k, const float* x, const float* y, int c, int W, int H, const float* weights,
                    float norm, float* grad, float* scratch);
}  // namespace ssim_avx2

namespace {

#include "loss_ssim.inl"

struct GaussianWindow {
  float w[kSsimWindow];
  GaussianWindow() {
    double sum = 0.0, tmp[kSsimWindow];
    for (int i = 0; i < kSsimWindow; ++i) {
      const double d = i - kSsimHalf;
      tmp[i] = std::exp(-d * d / (2.0 * 1.5 * 1.5));
      sum += tmp[i];
    }
    for (int i = 0; i < kSsimWindow; ++i) w[i] = static_cast<float>(tmp[i] / sum);
  }
};

const float* ssim_window() {
  static const GaussianWindow g;
  return g.w;
}

bool cpu_has_avx2() {
  static const bool yes = __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma");
  return yes;
}

double ssim_channel(const float* x, const float* y, int c, int W, int H, const float* weights, float norm,
                    float* grad) {
  std::vector<float> scratch(static_cast<std::size_t>(W) * H * 11 + W + 2 * kSsimHalf);
  if (cpu_has_avx2()) return ssim_avx2::ssim_channel(ssim_window(), x, y, c, W, H, weights, norm, grad, scratch.data());
  return ssim_channel_kernel(ssim_window(), x, y, c, W, H, weights, norm, grad, scratch.data());
}

}  // namespace

void LossOptions::check() const {
  if (!(ssim_lambda >= 0.0f && ssim_lambda <= 1.0f)) throw InputError("train.loss.ssim_lambda must be in [0, 1]");
  if (!(mask_top_fraction >= 0.0f && mask_bottom_fraction >= 0.0f && mask_top_fraction + mask_bottom_fraction < 1.0f))
    throw InputError("train.loss.mask_top_fraction and train.loss.mask_bottom_fraction must be >= 0 and sum to < 1");
  if (!(depth_weight >= 0.0f) || !std::isfinite(depth_weight)) throw InputError("train.loss.depth_weight must be finite and >= 0");
  if (!(depth_min_alpha > 0.0f && depth_min_alpha <= 1.0f)) throw InputError("train.loss.depth_min_alpha must be in (0, 1]");
  if (!(depth_hidden_margin >= 0.0f) || !std::isfinite(depth_hidden_margin))
    throw InputError("train.loss.depth_hidden_margin must be finite and >= 0");
  if (!(distortion_weight >= 0.0f) || !std::isfinite(distortion_weight))
    throw InputError("train.loss.distortion_weight must be finite and >= 0");
  if (!(opacity_weight >= 0.0f) || !std::isfinite(opacity_weight))
    throw InputError("train.loss.opacity_weight must be finite and >= 0");
}

std::vector<DepthSample> depth_samples(const CameraModel& camera, const std::vector<Eigen::Vector3f>& points_c,
                                       float min_range) {
  std::vector<DepthSample> out;
  out.reserve(points_c.size());
  const int W = camera.width(), H = camera.height();
  for (const Eigen::Vector3f& p : points_c) {
    const float r = p.norm();
    if (!p.allFinite() || !(r > min_range)) continue;
    Eigen::Vector2d px;
    if (!camera.project(p.cast<double>(), &px) || !px.allFinite()) continue;
    const int x = static_cast<int>(std::floor(px.x())), y = static_cast<int>(std::floor(px.y()));
    if (x < 0 || y < 0 || x >= W || y >= H) continue;
    out.push_back({static_cast<std::int32_t>(y * W + x), r});
  }
  return out;
}

namespace {

enum class SampleUse { kSkipped, kHidden, kUsed };

// Which samples a depth term uses: on the image, with a finite positive range, at a pixel the
// map covers (alpha >= depth_min_alpha), and not behind the rendered surface by more than
// depth_hidden_margin (LossOptions).
SampleUse classify_sample(const DepthSample& s, const float* depth, const float* alpha, std::size_t num_pixels,
                          const LossOptions& options) {
  if (s.pixel < 0 || static_cast<std::size_t>(s.pixel) >= num_pixels || !(s.range > 0.0f)) return SampleUse::kSkipped;
  const float A = alpha[s.pixel];
  if (!(A >= options.depth_min_alpha)) return SampleUse::kSkipped;
  if (options.depth_hidden_margin > 0.0f && s.range > (1.0f + options.depth_hidden_margin) * (depth[s.pixel] / A))
    return SampleUse::kHidden;
  return SampleUse::kUsed;
}

// The indices of the samples a depth term uses, in order; counts them and the hidden ones in *v.
std::vector<std::size_t> used_samples(const std::vector<DepthSample>& samples, const float* depth, const float* alpha,
                                      std::size_t num_pixels, const LossOptions& options, DepthLossValue* v) {
  std::vector<std::size_t> used;
  used.reserve(samples.size());
  for (std::size_t i = 0; i < samples.size(); ++i) {
    const SampleUse u = classify_sample(samples[i], depth, alpha, num_pixels, options);
    v->hidden += u == SampleUse::kHidden;
    if (u == SampleUse::kUsed) used.push_back(i);
  }
  v->used = used.size();
  return used;
}

}  // namespace

DepthLossValue sparse_depth_loss(const std::vector<DepthSample>& samples, const float* depth, const float* alpha,
                                 std::size_t num_pixels, const LossOptions& options, float* dL_ddepth, float* dL_dalpha) {
  DepthLossValue v;
  if (options.depth_weight <= 0.0f || samples.empty()) return v;
  const std::vector<std::size_t> used = used_samples(samples, depth, alpha, num_pixels, options, &v);
  if (used.empty()) return v;
  double sum = 0.0;
  for (const std::size_t i : used) {
    const DepthSample& s = samples[i];
    sum += std::abs(depth[s.pixel] / alpha[s.pixel] - s.range) / s.range;
  }
  v.mean_rel_error = sum / static_cast<double>(v.used);
  v.loss = options.depth_weight * v.mean_rel_error;
  const float k = options.depth_weight / static_cast<float>(v.used);
  for (const std::size_t i : used) {
    const DepthSample& s = samples[i];
    const float A = alpha[s.pixel];
    const float D = depth[s.pixel], e = D / A - s.range;
    const float sg = e > 0 ? 1.0f : (e < 0 ? -1.0f : 0.0f);
    dL_ddepth[s.pixel] += k * sg / (s.range * A);
    dL_dalpha[s.pixel] -= k * sg * D / (s.range * A * A);
  }
  return v;
}

std::vector<float> loss_pixel_weights(const CameraModel& camera, const Eigen::Matrix3d& R_erp_cam,
                                      const LossOptions& options) {
  if (options.uniform()) return {};
  const int W = camera.width(), H = camera.height();
  std::vector<float> w(static_cast<std::size_t>(W) * H);
  const double top = kPi<double> / 2 - options.mask_top_fraction * kPi<double>;
  const double bottom = -kPi<double> / 2 + options.mask_bottom_fraction * kPi<double>;
  for (int y = 0; y < H; ++y) {
    for (int x = 0; x < W; ++x) {
      const Eigen::Vector3d d = R_erp_cam * camera.unproject({x + 0.5, y + 0.5});
      double lon, lat;
      bearing_to_lonlat(d.x(), d.y(), d.z(), &lon, &lat);
      float v = options.cos_latitude_weighting ? static_cast<float>(std::cos(lat)) : 1.0f;
      if ((options.mask_top_fraction > 0 && lat > top) || (options.mask_bottom_fraction > 0 && lat < bottom)) v = 0.0f;
      w[static_cast<std::size_t>(y) * W + x] = v;
    }
  }
  return w;
}

double ssim(const float* x, const float* y, int W, int H, const float* weights, float* dmean_dx) {
  const std::size_t n = static_cast<std::size_t>(W) * H;
  double wsum = 0.0;
  if (weights) {
    for (std::size_t i = 0; i < n; ++i) wsum += weights[i];
  } else {
    wsum = static_cast<double>(n);
  }
  if (wsum <= 0.0) {
    if (dmean_dx) std::fill(dmean_dx, dmean_dx + n * 3, 0.0f);
    return 1.0;
  }
  const float norm = static_cast<float>(1.0 / (3.0 * wsum));
  // One thread per colour channel for images large enough to pay for the threads.
  double sums[3] = {0, 0, 0};
  if (n >= 16384) {
    std::thread t1([&] { sums[1] = ssim_channel(x, y, 1, W, H, weights, norm, dmean_dx); });
    std::thread t2([&] { sums[2] = ssim_channel(x, y, 2, W, H, weights, norm, dmean_dx); });
    sums[0] = ssim_channel(x, y, 0, W, H, weights, norm, dmean_dx);
    t1.join();
    t2.join();
  } else {
    for (int c = 0; c < 3; ++c) sums[c] = ssim_channel(x, y, c, W, H, weights, norm, dmean_dx);
  }
  const double total = sums[0] + sums[1] + sums[2];
  return total / (3.0 * wsum);
}

LossValue photometric_loss(const float* render, const float* target, int W, int H, const float* weights,
                           const LossOptions& options, float* dL_drender) {
  const std::size_t n = static_cast<std::size_t>(W) * H;
  const float lambda = options.ssim_lambda;
  double wsum = 0.0;
  if (weights) {
    for (std::size_t i = 0; i < n; ++i) wsum += weights[i];
  } else {
    wsum = static_cast<double>(n);
  }
  LossValue out;
  if (wsum <= 0.0) {
    if (dL_drender) std::fill(dL_drender, dL_drender + n * 3, 0.0f);
    return out;
  }
  const float l1_scale = static_cast<float>((1.0 - lambda) / (3.0 * wsum));
  double l1 = 0.0;
  if (lambda > 0.0f) {
    out.ssim = ssim(render, target, W, H, weights, dL_drender);
    if (dL_drender)
      for (std::size_t i = 0; i < n * 3; ++i) dL_drender[i] *= -lambda;
  } else if (dL_drender) {
    std::fill(dL_drender, dL_drender + n * 3, 0.0f);
  }
  for (std::size_t i = 0; i < n; ++i) {
    const float wp = weights ? weights[i] : 1.0f;
    if (wp == 0.0f) continue;
    for (int c = 0; c < 3; ++c) {
      const float d = render[i * 3 + c] - target[i * 3 + c];
      l1 += static_cast<double>(wp) * std::fabs(d);
      if (dL_drender) dL_drender[i * 3 + c] += l1_scale * wp * (d > 0 ? 1.0f : (d < 0 ? -1.0f : 0.0f));
    }
  }
  out.l1 = l1 / (3.0 * wsum);
  out.loss = (1.0 - lambda) * out.l1 + lambda * (1.0 - out.ssim);
  return out;
}

double opacity_sparsity_loss(const std::vector<float>& logits, const std::vector<std::uint8_t>& visible,
                             std::size_t num_pixels, const LossOptions& options, std::vector<float>* dL_dopacity) {
  if (options.opacity_weight <= 0.0f || num_pixels == 0) return 0.0;
  if (visible.size() != logits.size() || dL_dopacity->size() != logits.size())
    throw std::invalid_argument("opacity_sparsity_loss: visible / gradient sizes differ from the model's");
  const double k = static_cast<double>(options.opacity_weight) / static_cast<double>(num_pixels);
  double sum = 0.0;
  for (std::size_t i = 0; i < logits.size(); ++i) {
    if (!visible[i]) continue;
    const double s = 1.0 / (1.0 + std::exp(-static_cast<double>(logits[i])));
    sum += s;
    (*dL_dopacity)[i] += static_cast<float>(k * s * (1.0 - s));
  }
  return k * sum;
}

DepthLossValue sparse_layer_depth_loss(const std::vector<DepthSample>& samples, const float* depth,
                                       const float* depth_sq, const float* alpha, std::size_t num_pixels,
                                       const LossOptions& options, float* dL_ddepth, float* dL_ddepth_sq,
                                       float* dL_dalpha) {
  DepthLossValue v;
  if (options.depth_weight <= 0.0f || samples.empty()) return v;
  // q in double: M2 - 2 r D + r^2 A cancels to a small number for a ray on the sample.
  auto layer_q = [&](const DepthSample& s) {
    const double r = s.range, A = alpha[s.pixel], D = depth[s.pixel], M2 = depth_sq[s.pixel];
    return std::max(0.0, (M2 - 2.0 * r * D + r * r * A) / (r * r));
  };
  const double eps = kLayerDepthEps;
  const std::vector<std::size_t> used = used_samples(samples, depth, alpha, num_pixels, options, &v);
  if (used.empty()) return v;
  double sum = 0.0;
  for (const std::size_t i : used) sum += std::sqrt(layer_q(samples[i]) + eps * eps) - eps;
  v.mean_rel_error = sum / static_cast<double>(v.used);
  v.loss = options.depth_weight * v.mean_rel_error;
  const double k = options.depth_weight / static_cast<double>(v.used);
  for (const std::size_t i : used) {
    const DepthSample& s = samples[i];
    const double r = s.range, dl_dq = k * 0.5 / std::sqrt(layer_q(s) + eps * eps);
    // dq/dM2 = 1 / r^2, dq/dD = -2 / r, dq/dA = 1 (q clamped at 0 only by rounding).
    dL_ddepth_sq[s.pixel] += static_cast<float>(dl_dq / (r * r));
    dL_ddepth[s.pixel] += static_cast<float>(-2.0 * dl_dq / r);
    dL_dalpha[s.pixel] += static_cast<float>(dl_dq);
  }
  return v;
}

}  // namespace odgs::splat
