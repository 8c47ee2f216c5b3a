#pragma once
// Bounded FIFO between the node's threads. The producer either waits for room (replays in
// deterministic mode: nothing may be lost) or never waits (live and real-time: when the
// queue is full the oldest droppable item goes, counted), so memory stays bounded whatever
// the producer's rate.
#include <chrono>
#include <condition_variable>
#include <cstddef>
#include <deque>
#include <mutex>
#include <optional>

namespace odgs::runtime {

template <typename T>
class BoundedQueue {
 public:
  explicit BoundedQueue(std::size_t capacity) : capacity_(capacity < 1 ? 1 : capacity) {}

  // Waits while the queue is full (returns false when closed meanwhile).
  bool push_wait(T item) {
    std::unique_lock<std::mutex> lock(mutex_);
    room_.wait(lock, [this] { return items_.size() < capacity_ || closed_; });
    if (closed_) return false;
    items_.push_back(std::move(item));
    max_depth_ = std::max(max_depth_, items_.size());
    ready_.notify_one();
    return true;
  }

  // Never waits: when full, drops the oldest item for which droppable(item) is true. When
  // none is droppable (keyframes, scale and pose updates must arrive) the queue holds one
  // more; the producer's rate of such items bounds it. Returns the number dropped (0 or 1).
  // `supersedes(queued)`: the new item replaces such a queued one (a newer full pose set).
  // `last_resort(queued)`: at twice the capacity the oldest such item goes even so.
  template <typename Pred, typename Super, typename Last>
  std::size_t push_drop_oldest(T item, Pred droppable, Super supersedes, Last last_resort) {
    std::lock_guard<std::mutex> lock(mutex_);
    std::size_t dropped = 0;
    for (auto it = items_.begin(); it != items_.end(); ++it)
      if (supersedes(*it)) {
        items_.erase(it);
        break;
      }
    auto drop_first = [&](auto pred) {
      for (auto it = items_.begin(); it != items_.end(); ++it)
        if (pred(*it)) {
          items_.erase(it);
          ++dropped;
          ++drops_;
          return true;
        }
      return false;
    };
    if (items_.size() >= capacity_ && !drop_first(droppable) && items_.size() >= 2 * capacity_) drop_first(last_resort);
    items_.push_back(std::move(item));
    max_depth_ = std::max(max_depth_, items_.size());
    ready_.notify_one();
    return dropped;
  }

  // Waits up to timeout_s (< 0: forever) for an item; nullopt on timeout or when closed and empty.
  std::optional<T> pop(double timeout_s = -1.0) {
    std::unique_lock<std::mutex> lock(mutex_);
    auto ready = [this] { return !items_.empty() || closed_; };
    if (timeout_s < 0) {
      ready_.wait(lock, ready);
    } else if (!ready_.wait_for(lock, std::chrono::duration<double>(timeout_s), ready)) {
      return std::nullopt;
    }
    if (items_.empty()) return std::nullopt;
    std::optional<T> out(std::move(items_.front()));
    items_.pop_front();
    room_.notify_one();
    return out;
  }

  void close() {
    std::lock_guard<std::mutex> lock(mutex_);
    closed_ = true;
    ready_.notify_all();
    room_.notify_all();
  }
  // Closed and drained: the consumer can stop.
  bool finished() const {
    std::lock_guard<std::mutex> lock(mutex_);
    return closed_ && items_.empty();
  }
  std::size_t depth() const {
    std::lock_guard<std::mutex> lock(mutex_);
    return items_.size();
  }
  std::size_t max_depth() const {
    std::lock_guard<std::mutex> lock(mutex_);
    return max_depth_;
  }
  std::size_t drops() const {
    std::lock_guard<std::mutex> lock(mutex_);
    return drops_;
  }
  std::size_t capacity() const { return capacity_; }

 private:
  mutable std::mutex mutex_;
  std::condition_variable ready_, room_;
  std::deque<T> items_;
  std::size_t capacity_;
  std::size_t max_depth_ = 0, drops_ = 0;
  bool closed_ = false;
};

}  // namespace odgs::runtime
