#pragma once
// Persistent worker pool for the CPU rasterizer. parallel_for hands out task indices
// dynamically; callers make every task write only its own outputs, so results never
// depend on the number of threads or on scheduling.
#include <atomic>
#include <condition_variable>
#include <cstddef>
#include <functional>
#include <mutex>
#include <thread>
#include <vector>

namespace odgs::splat::raster {

class ThreadPool {
 public:
  ThreadPool() = default;
  ~ThreadPool();
  ThreadPool(const ThreadPool&) = delete;
  ThreadPool& operator=(const ThreadPool&) = delete;

  // Total threads used by parallel_for (the caller counts as one). 0 = hardware concurrency.
  void set_threads(int threads);
  int threads() const { return static_cast<int>(workers_.size()) + 1; }
  // Runs fn(task, thread_index) for task in [0, count). thread_index < threads().
  void parallel_for(std::size_t count, const std::function<void(std::size_t, int)>& fn);

 private:
  void worker_loop(int index);
  void stop_workers();
  std::vector<std::thread> workers_;
  std::mutex mutex_;
  std::condition_variable wake_, done_;
  const std::function<void(std::size_t, int)>* job_ = nullptr;
  std::size_t count_ = 0;
  std::atomic<std::size_t> next_{0};
  int running_ = 0;
  unsigned generation_ = 0;
  bool stop_ = false;
};

}  // namespace odgs::splat::raster
