#pragma once
// The Gaussian map in structure-of-arrays form (one contiguous float array per
// parameter family), so hot loops vectorise and the optimiser can treat every family
// as one flat buffer. Raw (pre-activation) parameters are stored, as in 3DGS:
//   mean        world position (metres)
//   log_scale   scale = exp(log_scale) per axis
//   quat        unnormalised rotation quaternion, order w x y z (as INRIA rot_0..3)
//   opacity     logit; alpha = sigmoid(opacity)
//   sh          spherical-harmonic coefficients, [gaussian][coefficient k][channel rgb];
//               colour = max(0, SH(dir) + 0.5); 16 coefficients for degree 3.
#include <cstddef>
#include <cstdint>
#include <vector>

namespace odgs::splat {

constexpr int kMaxShDegree = 3;
constexpr int kShCoeffs = (kMaxShDegree + 1) * (kMaxShDegree + 1);  // 16
constexpr int kShFloats = kShCoeffs * 3;                             // 48
constexpr float kShC0 = 0.28209479177387814f;                        // Y_0^0

// Parameter families, used to address buffers generically (optimiser, densification).
enum class Param : int { kMean = 0, kLogScale, kQuat, kOpacity, kSh, kCount };
constexpr int kNumParams = static_cast<int>(Param::kCount);
constexpr int kParamWidth[kNumParams] = {3, 3, 4, 1, kShFloats};

struct GaussianModel {
  std::vector<float> mean;       // 3N
  std::vector<float> log_scale;  // 3N
  std::vector<float> quat;       // 4N (w x y z)
  std::vector<float> opacity;    // N  (logit)
  std::vector<float> sh;         // 48N
  int active_sh_degree = 0;      // degree used when rendering (<= max_sh_degree)
  int max_sh_degree = kMaxShDegree;
  // Pixels per radian of the frames the map was fitted to (ERP: width / 2 pi; pinhole: its
  // focal length), 0 = unknown. Its Gaussians were fitted under a 0.3 px^2 low-pass filter of
  // those pixels; renders at finer pixels widen the filter to match (matched_dilation), or
  // thin Gaussians break up (-2.2 dB on perspective views of a 512-pixel ERP map, README).
  // The PLY keeps it as a header comment; the Trainer sets it from its views.
  double fitted_pixels_per_radian = 0.0;

  std::size_t size() const { return opacity.size(); }
  bool empty() const { return opacity.empty(); }
  void resize(std::size_t n);
  void clear() { resize(0); }
  std::vector<float>& buffer(Param p);
  const std::vector<float>& buffer(Param p) const;
  // True when every buffer has exactly size() * width floats.
  bool consistent() const;
  // Appends Gaussian i of `other`.
  void append_from(const GaussianModel& other, std::size_t i);
  // Keeps the Gaussians whose keep[i] is non-zero, preserving order.
  void keep_only(const std::vector<std::uint8_t>& keep);
  // Sets Gaussian i's colour from an RGB value in [0, 1] (DC term only, rest zero).
  void set_rgb(std::size_t i, float r, float g, float b);
};

// Keeps the spherical-harmonics bands up to `degree` (the coefficients above become 0,
// max_sh_degree and active_sh_degree at most `degree`): a smaller map file (the PLY writer
// stores max_sh_degree's bands) that loses the view-dependent colour of the bands dropped.
// Throws std::invalid_argument for a degree outside [0, kMaxShDegree].
void reduce_sh_degree(GaussianModel& model, int degree);

// Activation helpers shared by rasterizers and the trainer.
float sigmoid(float x);
float inverse_sigmoid(float y);
// Converts colour channel value to/from the SH DC coefficient.
inline float rgb_to_sh_dc(float c) { return (c - 0.5f) / kShC0; }
inline float sh_dc_to_rgb(float dc) { return dc * kShC0 + 0.5f; }

}  // namespace odgs::splat
