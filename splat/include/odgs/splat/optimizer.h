#pragma once
// Adam over the GaussianModel's SoA buffers (3DGS: one parameter group per family,
// eps = 1e-15). Moments live in buffers shaped like the model's, so densification keeps
// them aligned with the same append / keep_only operations it applies to the model.
#include <cstddef>
#include <cstdint>
#include <vector>

#include "odgs/splat/gaussian_model.h"
#include "odgs/splat/rasterizer.h"

namespace odgs::splat {

// Learning rate of each parameter family for one step. SH is split into the DC term
// (first 3 floats of each Gaussian) and the rest (3DGS uses rest = dc / 20).
struct LearningRates {
  float mean = 1.6e-4f;
  float log_scale = 5e-3f;
  float quat = 1e-3f;
  float opacity = 0.05f;
  float sh_dc = 2.5e-3f;
  float sh_rest = 1.25e-4f;  // sh_dc / 20 (3DGS), written as config/default.yaml has it (2.5e-3f / 20.0f is 1 ulp lower)
  void check() const;  // throws InputError on negative / non-finite values
};

struct AdamOptions {
  float beta1 = 0.9f;
  float beta2 = 0.999f;
  float eps = 1e-15f;
  // Threads of a step (0 = hardware concurrency; the Trainer passes train.render.threads):
  // every Gaussian's update reads only its own entries, so the model is split into
  // contiguous ranges, and the result is the same bits for any count. Models below
  // kAdamGaussiansPerThread Gaussians per thread use fewer threads.
  int threads = 1;
  void check() const;
};
constexpr std::size_t kAdamGaussiansPerThread = 16384;

class AdamOptimizer {
 public:
  explicit AdamOptimizer(const AdamOptions& options = {});

  // Zero moments for n Gaussians; step count back to 0.
  void reset(std::size_t n);
  std::size_t size() const { return exp_avg_[static_cast<int>(Param::kOpacity)].size(); }
  long long steps() const { return steps_; }
  // The step count of a restored state (checkpoint resume; the moments via exp_avg()).
  void set_steps(long long steps) { steps_ = steps; }

  // One Adam update of every parameter of `model` with `grads` (same layout).
  // Throws std::invalid_argument when sizes disagree.
  // mean_lr_scale (optional, [model.size()]): a per-Gaussian factor on lr.mean.
  void step(GaussianModel* model, const GaussianGradients& grads, const LearningRates& lr,
            const std::vector<float>* mean_lr_scale = nullptr);

  // New Gaussians start with zero moments (as 3DGS's cat_tensors_to_optimizer).
  void append_zero(std::size_t count);
  // Keeps entries whose keep[i] != 0, preserving order (mirrors GaussianModel::keep_only).
  void keep_only(const std::vector<std::uint8_t>& keep);
  // Zeroes both moments of one family (3DGS does this for opacity on reset).
  void reset_moments(Param p);

  std::vector<float>& exp_avg(Param p) { return exp_avg_[static_cast<int>(p)]; }
  std::vector<float>& exp_avg_sq(Param p) { return exp_avg_sq_[static_cast<int>(p)]; }
  const std::vector<float>& exp_avg(Param p) const { return exp_avg_[static_cast<int>(p)]; }
  const std::vector<float>& exp_avg_sq(Param p) const { return exp_avg_sq_[static_cast<int>(p)]; }

  // True when every moment buffer matches model.size() * width.
  bool consistent_with(const GaussianModel& model) const;

 private:
  AdamOptions options_;
  long long steps_ = 0;
  std::vector<float> exp_avg_[kNumParams];
  std::vector<float> exp_avg_sq_[kNumParams];
};

// 3DGS's get_expon_lr_func: log-linear from lr_init to lr_final over max_steps, with an
// optional warm-up delay (delay_mult < 1 ramps up over delay_steps).
float exponential_lr(long long step, float lr_init, float lr_final, long long max_steps, float delay_mult = 1.0f,
                     long long delay_steps = 0);

}  // namespace odgs::splat
