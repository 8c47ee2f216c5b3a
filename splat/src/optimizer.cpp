#include "odgs/splat/optimizer.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>
#include <system_error>
#include <thread>

#include "odgs/capture/error.h"

namespace odgs::splat {

namespace adam_avx2 {
void adam_range(float* param, const float* grad, float* m, float* v, long n, float lr, float b1, float b2, float bc1,
                float bc2_sqrt, float eps);
}  // namespace adam_avx2

namespace {

void check_lr(float v, const char* name) {
  if (!std::isfinite(v) || v < 0.0f)
    throw InputError(std::string("train.lr.") + name + " must be finite and >= 0 (got " + std::to_string(v) + ")");
}

// Plain Adam on a contiguous range; bias corrections are folded into step size / eps.
void adam_range(float* param, const float* grad, float* m, float* v, std::size_t n, float lr, float b1, float b2,
                float bc1, float bc2_sqrt, float eps) {
  static const bool avx2 = __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma");
  if (avx2 && n >= 8) {
    adam_avx2::adam_range(param, grad, m, v, static_cast<long>(n), lr, b1, b2, bc1, bc2_sqrt, eps);
    return;
  }
  const float step_size = lr / bc1;
  for (std::size_t i = 0; i < n; ++i) {
    const float g = grad[i];
    m[i] = b1 * m[i] + (1.0f - b1) * g;
    v[i] = b2 * v[i] + (1.0f - b2) * g * g;
    param[i] -= step_size * m[i] / (std::sqrt(v[i]) / bc2_sqrt + eps);
  }
}

}  // namespace

void LearningRates::check() const {
  check_lr(mean, "mean");
  check_lr(log_scale, "log_scale");
  check_lr(quat, "quat");
  check_lr(opacity, "opacity");
  check_lr(sh_dc, "sh_dc");
  check_lr(sh_rest, "sh_rest");
}

void AdamOptions::check() const {
  if (!(beta1 >= 0.0f && beta1 < 1.0f)) throw InputError("train.lr.adam_beta1 must be in [0, 1)");
  if (!(beta2 >= 0.0f && beta2 < 1.0f)) throw InputError("train.lr.adam_beta2 must be in [0, 1)");
  if (!(eps > 0.0f) || !std::isfinite(eps)) throw InputError("train.lr.adam_eps must be finite and > 0");
  if (threads < 0) throw InputError("Adam threads must be >= 0 (0 = all cores)");
}

AdamOptimizer::AdamOptimizer(const AdamOptions& options) : options_(options) { options_.check(); }

void AdamOptimizer::reset(std::size_t n) {
  steps_ = 0;
  for (int p = 0; p < kNumParams; ++p) {
    exp_avg_[p].assign(n * kParamWidth[p], 0.0f);
    exp_avg_sq_[p].assign(n * kParamWidth[p], 0.0f);
  }
}

void AdamOptimizer::step(GaussianModel* model, const GaussianGradients& grads, const LearningRates& lr,
                         const std::vector<float>* mean_lr_scale) {
  const std::size_t n = model->size();
  if (!consistent_with(*model)) throw std::invalid_argument("AdamOptimizer::step: moments do not match the model size");
  for (int p = 0; p < kNumParams; ++p) {
    const std::size_t have = const_cast<GaussianGradients&>(grads).buffer(static_cast<Param>(p)).size();
    const std::size_t want = model->buffer(static_cast<Param>(p)).size();
    if (have != want)
      throw std::invalid_argument("AdamOptimizer::step: gradient buffer " + std::to_string(p) + " has " +
                                  std::to_string(have) + " floats, model " + std::to_string(want));
  }
  if (mean_lr_scale && mean_lr_scale->size() != n)
    throw std::invalid_argument("AdamOptimizer::step: mean_lr_scale size differs from the model");
  ++steps_;
  const float b1 = options_.beta1, b2 = options_.beta2;
  const float bc1 = 1.0f - std::pow(b1, static_cast<float>(steps_));
  const float bc2_sqrt = std::sqrt(1.0f - std::pow(b2, static_cast<float>(steps_)));
  const float lrs[kNumParams] = {lr.mean, lr.log_scale, lr.quat, lr.opacity, lr.sh_dc};
  // Gaussians [i0, i1) of every family.
  auto update = [&](std::size_t i0, std::size_t i1) {
    for (int p = 0; p < kNumParams; ++p) {
      const Param param = static_cast<Param>(p);
      const std::size_t w = kParamWidth[p];
      float* x = model->buffer(param).data();
      const float* g = const_cast<GaussianGradients&>(grads).buffer(param).data();
      float* m = exp_avg_[p].data();
      float* v = exp_avg_sq_[p].data();
      if (param == Param::kMean && mean_lr_scale) {
        for (std::size_t i = i0; i < i1; ++i)
          adam_range(x + 3 * i, g + 3 * i, m + 3 * i, v + 3 * i, 3, lrs[p] * (*mean_lr_scale)[i], b1, b2, bc1, bc2_sqrt,
                     options_.eps);
      } else if (param != Param::kSh) {
        adam_range(x + w * i0, g + w * i0, m + w * i0, v + w * i0, w * (i1 - i0), lrs[p], b1, b2, bc1, bc2_sqrt,
                   options_.eps);
      } else {
        // SH: DC (3 floats) and rest (45 floats) have separate learning rates.
        for (std::size_t i = i0; i < i1; ++i) {
          const std::size_t o = i * kShFloats;
          adam_range(x + o, g + o, m + o, v + o, 3, lr.sh_dc, b1, b2, bc1, bc2_sqrt, options_.eps);
          adam_range(x + o + 3, g + o + 3, m + o + 3, v + o + 3, kShFloats - 3, lr.sh_rest, b1, b2, bc1, bc2_sqrt,
                     options_.eps);
        }
      }
    }
  };
  int threads = options_.threads > 0 ? options_.threads : static_cast<int>(std::thread::hardware_concurrency());
  threads = static_cast<int>(std::min<std::size_t>(std::max(threads, 1), std::max<std::size_t>(1, n / kAdamGaussiansPerThread)));
  if (threads <= 1) {
    update(0, n);
    return;
  }
  // Range starts at multiples of 8 Gaussians: every family's range then starts at a multiple of
  // 8 floats, so adam_range's 8-wide blocks and scalar tail fall where one thread's would.
  auto bound = [&](int t) {
    return t == threads ? n : (n * static_cast<std::size_t>(t) / static_cast<std::size_t>(threads)) & ~std::size_t{7};
  };
  std::vector<std::thread> workers;
  workers.reserve(static_cast<std::size_t>(threads - 1));
  int started = 1;  // ranges [1, started) have a worker
  try {
    for (; started < threads; ++started) workers.emplace_back(update, bound(started), bound(started + 1));
  } catch (const std::system_error&) {  // no thread to be had: this one takes the rest (the same bits)
  }
  update(0, bound(1));
  if (started < threads) update(bound(started), n);
  for (std::thread& w : workers) w.join();
}

void AdamOptimizer::append_zero(std::size_t count) {
  for (int p = 0; p < kNumParams; ++p) {
    exp_avg_[p].resize(exp_avg_[p].size() + count * kParamWidth[p], 0.0f);
    exp_avg_sq_[p].resize(exp_avg_sq_[p].size() + count * kParamWidth[p], 0.0f);
  }
}

void AdamOptimizer::keep_only(const std::vector<std::uint8_t>& keep) {
  if (keep.size() != size()) throw std::invalid_argument("AdamOptimizer::keep_only: mask size differs from moments");
  for (int p = 0; p < kNumParams; ++p) {
    const std::size_t w = kParamWidth[p];
    for (auto* buf : {&exp_avg_[p], &exp_avg_sq_[p]}) {
      std::size_t out = 0;
      for (std::size_t i = 0; i < keep.size(); ++i) {
        if (!keep[i]) continue;
        if (out != i)
          for (std::size_t k = 0; k < w; ++k) (*buf)[out * w + k] = (*buf)[i * w + k];
        ++out;
      }
      buf->resize(out * w);
    }
  }
}

void AdamOptimizer::reset_moments(Param p) {
  auto& m = exp_avg_[static_cast<int>(p)];
  auto& v = exp_avg_sq_[static_cast<int>(p)];
  std::fill(m.begin(), m.end(), 0.0f);
  std::fill(v.begin(), v.end(), 0.0f);
}

bool AdamOptimizer::consistent_with(const GaussianModel& model) const {
  for (int p = 0; p < kNumParams; ++p) {
    const std::size_t want = model.size() * kParamWidth[p];
    if (exp_avg_[p].size() != want || exp_avg_sq_[p].size() != want) return false;
  }
  return true;
}

float exponential_lr(long long step, float lr_init, float lr_final, long long max_steps, float delay_mult,
                     long long delay_steps) {
  if (step < 0 || (lr_init == 0.0f && lr_final == 0.0f)) return 0.0f;
  double delay_rate = 1.0;
  if (delay_steps > 0) {
    const double x = std::min(1.0, static_cast<double>(step) / static_cast<double>(delay_steps));
    delay_rate = delay_mult + (1.0 - delay_mult) * std::sin(0.5 * 3.14159265358979323846 * x);
  }
  const double t = max_steps > 0 ? std::min(1.0, std::max(0.0, static_cast<double>(step) / max_steps)) : 1.0;
  const double log_lerp = std::exp(std::log(lr_init) * (1.0 - t) + std::log(lr_final) * t);
  return static_cast<float>(delay_rate * log_lerp);
}

}  // namespace odgs::splat
