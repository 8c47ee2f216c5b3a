// CudaExec: raster_device_pipeline.h's program on the GPU. Every step is one kernel over the
// pipeline's functors (one thread per Gaussian, entry or pixel; pixels in tile-major order so
// a 256-thread block is one 16x16 tile), CUB's device scan and stable radix sort, and
// synchronous copies on the default stream. Built with -DODGS_CUDA=ON or AUTO.
#include <cuda_runtime.h>

#include <climits>
#include <cstdio>
#include <cub/device/device_radix_sort.cuh>
#include <cub/device/device_scan.cuh>
#include <stdexcept>
#include <string>

#include "raster/raster_device.h"
#include "raster/raster_device_pipeline.h"

namespace odgs::splat::raster {

namespace {

void check(cudaError_t e, const char* what) {
  if (e != cudaSuccess) throw std::runtime_error(std::string("cuda: ") + what + ": " + cudaGetErrorString(e));
}

template <class Op>
__global__ void for_each_kernel(std::size_t n, Op op) {
  const std::size_t i = static_cast<std::size_t>(blockIdx.x) * blockDim.x + threadIdx.x;
  if (i < n) op(i);
}

// A tile program (raster_device_pipeline.h): one block of kPixelsPerTile threads per tile.
template <class Op>
__global__ void __launch_bounds__(kPixelsPerTile) tile_kernel(Op op) {
  __shared__ typename Op::Shared sh;
  typename Op::Thread th;
  const int tile = static_cast<int>(blockIdx.x), t = static_cast<int>(threadIdx.x);
  op.begin(tile, t, th);
  const int nb = op.batches(tile);
  for (int b = 0; b < nb; ++b) {
    // The previous batch was read by every thread before its __syncthreads_count below.
    op.load(tile, b, t, sh);
    __syncthreads();
    const int active = op.run(tile, b, t, th, sh) ? 1 : 0;
    if constexpr (Op::kReduceRows > 0) {
      for (int s = kPixelsPerTile / 2; s > 0; s /= 2) {
        __syncthreads();
        reduce_rows_step(sh.rows, Op::kReduceRows, s, t);
      }
      __syncthreads();
      op.commit(tile, b, t, sh);
    }
    if (__syncthreads_count(active) == 0) break;
  }
  op.end(tile, t, th);
}

struct CudaExec {
  template <class T>
  struct Buffer {
    T* p = nullptr;
    std::size_t cap = 0;
    Buffer() = default;
    Buffer(const Buffer&) = delete;
    Buffer& operator=(const Buffer&) = delete;
    ~Buffer() {
      if (p) cudaFree(p);
    }
    void resize(std::size_t n) {
      if (n <= cap) return;
      if (p) cudaFree(p);
      p = nullptr, cap = 0;
      check(cudaMalloc(reinterpret_cast<void**>(&p), n * sizeof(T)), "cudaMalloc");
      cap = n;
    }
    T* data() { return p; }
  };

  template <class Op>
  void for_each(std::size_t n, const Op& op) {
    if (n == 0) return;
    constexpr unsigned kBlock = kPixelsPerTile;  // 256: a tile per block in the pixel steps
    const std::size_t blocks = (n + kBlock - 1) / kBlock;
    if (blocks > static_cast<std::size_t>(INT_MAX)) throw std::runtime_error("cuda: launch larger than the grid limit");
    for_each_kernel<<<static_cast<unsigned>(blocks), kBlock>>>(n, op);
    check(cudaGetLastError(), "kernel launch");
  }

  template <class Op>
  void for_each_tile(int ntiles, const Op& op) {
    if (ntiles <= 0) return;
    tile_kernel<<<static_cast<unsigned>(ntiles), kPixelsPerTile>>>(op);
    check(cudaGetLastError(), "tile kernel launch");
  }

  void exclusive_scan(const std::uint64_t* in, std::uint64_t* out, std::size_t n) {
    if (n > static_cast<std::size_t>(INT_MAX)) throw std::runtime_error("cuda: more than 2^31 Gaussians to scan");
    std::size_t bytes = 0;
    check(cub::DeviceScan::ExclusiveSum(nullptr, bytes, in, out, static_cast<int>(n)), "scan (size)");
    temp.resize(std::max<std::size_t>(bytes, 1));
    check(cub::DeviceScan::ExclusiveSum(temp.data(), bytes, in, out, static_cast<int>(n)), "scan");
  }

  void sort_pairs(std::uint64_t* keys, std::uint32_t* vals, std::uint64_t n, int end_bit) {
    if (n < 2) return;
    if (n > static_cast<std::uint64_t>(INT_MAX)) throw std::runtime_error("cuda: more than 2^31 tile entries to sort");
    keys_alt.resize(n), vals_alt.resize(n);
    cub::DoubleBuffer<std::uint64_t> k(keys, keys_alt.data());
    cub::DoubleBuffer<std::uint32_t> v(vals, vals_alt.data());
    std::size_t bytes = 0;
    const int m = static_cast<int>(n);
    check(cub::DeviceRadixSort::SortPairs(nullptr, bytes, k, v, m, 0, end_bit), "radix sort (size)");
    temp.resize(std::max<std::size_t>(bytes, 1));
    check(cub::DeviceRadixSort::SortPairs(temp.data(), bytes, k, v, m, 0, end_bit), "radix sort");
    if (k.Current() != keys) {
      check(cudaMemcpy(keys, k.Current(), n * sizeof(std::uint64_t), cudaMemcpyDeviceToDevice), "copy sorted keys");
      check(cudaMemcpy(vals, v.Current(), n * sizeof(std::uint32_t), cudaMemcpyDeviceToDevice), "copy sorted values");
    }
  }

  void upload(void* dst, const void* src, std::size_t bytes) {
    check(cudaMemcpy(dst, src, bytes, cudaMemcpyHostToDevice), "upload");
  }
  void download(void* dst, const void* src, std::size_t bytes) {
    check(cudaMemcpy(dst, src, bytes, cudaMemcpyDeviceToHost), "download");
  }
  void zero(void* dst, std::size_t bytes) { check(cudaMemset(dst, 0, bytes), "memset"); }

  Buffer<unsigned char> temp;
  Buffer<std::uint64_t> keys_alt;
  Buffer<std::uint32_t> vals_alt;
};

}  // namespace

bool cuda_backend_built() { return true; }

std::string cuda_unavailable_reason(std::string* device) {
  int count = 0;
  const cudaError_t e = cudaGetDeviceCount(&count);
  if (e == cudaErrorNoDevice) return "no CUDA device";
  if (e == cudaErrorInsufficientDriver)  // also what a machine without any NVIDIA driver answers
    return std::string("no CUDA device or no driver for CUDA ") + std::to_string(CUDART_VERSION / 1000) +
           " (cudaGetDeviceCount: " + cudaGetErrorString(e) + ")";
  if (e != cudaSuccess) return std::string("no usable CUDA device (cudaGetDeviceCount: ") + cudaGetErrorString(e) + ")";
  if (count == 0) return "no CUDA device";
  cudaDeviceProp p{};
  const cudaError_t e2 = cudaGetDeviceProperties(&p, 0);
  if (e2 != cudaSuccess) return std::string("CUDA device 0 unreadable (") + cudaGetErrorString(e2) + ")";
  if (device) {
    char mem[64];
    std::snprintf(mem, sizeof(mem), "%.0f GiB", double(p.totalGlobalMem) / (1024.0 * 1024.0 * 1024.0));
    *device = std::string(p.name) + ", sm_" + std::to_string(p.major) + std::to_string(p.minor) + ", " + mem;
  }
  return "";
}

std::unique_ptr<DeviceEngine> make_cuda_device_engine() {
  std::string device;
  const std::string why = cuda_unavailable_reason(&device);
  if (!why.empty()) throw std::runtime_error(why);
  return std::make_unique<PipelineEngine<CudaExec>>("cuda (" + device + ")");
}

}  // namespace odgs::splat::raster
