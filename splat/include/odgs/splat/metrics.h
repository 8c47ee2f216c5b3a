#pragma once
// Image quality metrics on float RGB images (H*W*3, values in [0, 1]; both images are
// clamped to [0, 1] first, as a PNG would be). SSIM uses the 11x11 Gaussian window of
// the training loss; WS-PSNR weights each ERP row by cos((row + 0.5 - H/2) * pi / H).
#include <vector>

namespace odgs::splat {

double mse(const float* a, const float* b, int width, int height);
double psnr(const float* a, const float* b, int width, int height);  // 10 log10(1 / MSE), capped at 100 dB
double ssim_metric(const float* a, const float* b, int width, int height);
double ws_psnr(const float* a, const float* b, int width, int height);

}  // namespace odgs::splat
