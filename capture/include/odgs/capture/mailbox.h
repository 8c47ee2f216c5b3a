#pragma once
// Keep-latest mailbox between a capture thread and its consumer (capture.md §5):
//  * put() never waits for the consumer: it replaces an unread item and counts the
//    overwrite (the consumer would only see stale frames otherwise);
//  * take() waits (up to a timeout) for an item and measures its age at consumption,
//    now - capture time, on CLOCK_MONOTONIC;
//  * close() wakes the consumer; take() then drains the last item and returns nullopt.
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <mutex>
#include <optional>
#include <utility>

#include "odgs/capture/clock.h"

namespace odgs {

struct MailboxStats {
  std::int64_t puts = 0;
  std::int64_t takes = 0;
  std::int64_t overwrites = 0;  // items replaced before the consumer took them
  double last_age_s = 0.0;
  double max_age_s = 0.0;
  double sum_age_s = 0.0;
  double mean_age_s() const { return takes > 0 ? sum_age_s / static_cast<double>(takes) : 0.0; }
};

template <typename T>
class KeepLatestMailbox {
 public:
  // capture_time: CLOCK_MONOTONIC seconds of the item's capture (monotonic_now() scale).
  // Returns true when an unread item was overwritten.
  bool put(T item, double capture_time) {
    bool overwrote = false;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      overwrote = slot_.has_value();
      slot_.emplace(std::move(item));
      slot_time_ = capture_time;
      overwrote_since_take_ |= overwrote;
      ++stats_.puts;
      if (overwrote) ++stats_.overwrites;
    }
    ready_.notify_one();
    return overwrote;
  }

  // Waits up to `timeout_s` (< 0: forever). `overwritten` (optional) tells whether items
  // were lost since the previous take.
  std::optional<T> take(double timeout_s = -1.0, bool* overwritten = nullptr) {
    std::unique_lock<std::mutex> lock(mutex_);
    auto ready = [this] { return slot_.has_value() || closed_; };
    if (timeout_s < 0) {
      ready_.wait(lock, ready);
    } else if (!ready_.wait_for(lock, std::chrono::duration<double>(timeout_s), ready)) {
      return std::nullopt;
    }
    if (!slot_) return std::nullopt;  // closed and drained
    std::optional<T> out(std::move(*slot_));
    slot_.reset();
    const double age = monotonic_now() - slot_time_;
    ++stats_.takes;
    stats_.last_age_s = age;
    stats_.sum_age_s += age;
    if (age > stats_.max_age_s) stats_.max_age_s = age;
    if (overwritten) *overwritten = overwrote_since_take_;
    overwrote_since_take_ = false;
    return out;
  }

  void close() {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      closed_ = true;
    }
    ready_.notify_all();
  }
  bool closed() const {
    std::lock_guard<std::mutex> lock(mutex_);
    return closed_;
  }
  MailboxStats stats() const {
    std::lock_guard<std::mutex> lock(mutex_);
    return stats_;
  }

 private:
  mutable std::mutex mutex_;
  std::condition_variable ready_;
  std::optional<T> slot_;
  double slot_time_ = 0.0;
  bool overwrote_since_take_ = false;
  bool closed_ = false;
  MailboxStats stats_;
};

}  // namespace odgs
