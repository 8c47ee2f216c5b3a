// AVX2+FMA build of the SSIM kernels (see loss_ssim.inl); called after a CPU check.
namespace odgs::splat::ssim_avx2 {

#include "loss_ssim.inl"

double ssim_channel(const float* k, const float* x, const float* y, int c, int W, int H, const float* weights,
                    float norm, float* grad, float* scratch) {
  return ssim_channel_kernel(k, x, y, c, W, H, weights, norm, grad, scratch);
}

}  // namespace odgs::splat::ssim_avx2
