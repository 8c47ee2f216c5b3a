// HostExec: raster_device_pipeline.h's program run serially on the CPU (the "cuda-emulated"
// backend), and the CUDA entry points of a build without the toolkit.
#include <algorithm>
#include <cstring>
#include <memory>
#include <numeric>
#include <stdexcept>
#include <vector>

#include "raster/raster_device.h"
#include "raster/raster_device_pipeline.h"

namespace odgs::splat::raster {

namespace {

struct HostExec {
  template <class T>
  struct Buffer {
    std::vector<T> v;
    void resize(std::size_t n) {
      if (v.size() < n) v.resize(n);
    }
    T* data() { return v.data(); }
  };
  template <class Op>
  void for_each(std::size_t n, const Op& op) {
    for (std::size_t i = 0; i < n; ++i) op(i);
  }
  // raster_device_pipeline.h's tile programs, one tile after the other, the block's threads
  // one after the other between its synchronisation points.
  template <class Op>
  void for_each_tile(int ntiles, const Op& op) {
    std::vector<typename Op::Thread> th(kPixelsPerTile);
    const auto sh = std::make_unique<typename Op::Shared>();
    for (int tile = 0; tile < ntiles; ++tile) {
      for (int t = 0; t < kPixelsPerTile; ++t) op.begin(tile, t, th[t]);
      const int nb = op.batches(tile);
      for (int b = 0; b < nb; ++b) {
        for (int t = 0; t < kPixelsPerTile; ++t) op.load(tile, b, t, *sh);
        int active = 0;
        for (int t = 0; t < kPixelsPerTile; ++t) active += op.run(tile, b, t, th[t], *sh) ? 1 : 0;
        if constexpr (Op::kReduceRows > 0) {
          for (int s = kPixelsPerTile / 2; s > 0; s /= 2)
            for (int t = 0; t < kPixelsPerTile; ++t) reduce_rows_step(sh->rows, Op::kReduceRows, s, t);
          for (int t = 0; t < kPixelsPerTile; ++t) op.commit(tile, b, t, *sh);
        }
        if (active == 0) break;
      }
      for (int t = 0; t < kPixelsPerTile; ++t) op.end(tile, t, th[t]);
    }
  }
  void exclusive_scan(const std::uint64_t* in, std::uint64_t* out, std::size_t n) {
    std::uint64_t sum = 0;
    for (std::size_t i = 0; i < n; ++i) {
      const std::uint64_t c = in[i];
      out[i] = sum;
      sum += c;
    }
  }
  // Stable by the key's low end_bit bits, as the device's radix sort.
  void sort_pairs(std::uint64_t* keys, std::uint32_t* vals, std::uint64_t n, int end_bit) {
    const std::uint64_t mask = end_bit >= 64 ? ~0ull : ((1ull << end_bit) - 1);
    std::vector<std::uint64_t> order(n);
    std::iota(order.begin(), order.end(), 0ull);
    std::stable_sort(order.begin(), order.end(),
                     [&](std::uint64_t a, std::uint64_t b) { return (keys[a] & mask) < (keys[b] & mask); });
    std::vector<std::uint64_t> k(n);
    std::vector<std::uint32_t> v(n);
    for (std::uint64_t i = 0; i < n; ++i) k[i] = keys[order[i]], v[i] = vals[order[i]];
    std::copy(k.begin(), k.end(), keys);
    std::copy(v.begin(), v.end(), vals);
  }
  void upload(void* dst, const void* src, std::size_t bytes) { std::memcpy(dst, src, bytes); }
  void download(void* dst, const void* src, std::size_t bytes) { std::memcpy(dst, src, bytes); }
  void zero(void* dst, std::size_t bytes) { std::memset(dst, 0, bytes); }
};

}  // namespace

std::unique_ptr<DeviceEngine> make_emulated_device_engine() {
  return std::make_unique<PipelineEngine<HostExec>>("cuda-emulated");
}

#if !defined(ODGS_WITH_CUDA)
bool cuda_backend_built() { return false; }
std::string cuda_unavailable_reason(std::string*) {
  return "the CUDA backend is not built into this binary (configure with -DODGS_CUDA=ON or AUTO and a CUDA toolkit)";
}
std::unique_ptr<DeviceEngine> make_cuda_device_engine() { throw std::runtime_error(cuda_unavailable_reason()); }
#endif

}  // namespace odgs::splat::raster
