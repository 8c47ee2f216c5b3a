// Real-time replay: frames released on their timestamps through a keep-latest mailbox.
#include <atomic>
#include <mutex>
#include <thread>

#include "odgs/capture/error.h"
#include "odgs/capture/mailbox.h"
#include "odgs/capture/replay_source.h"

namespace odgs {

namespace {

class RealTimeSource final : public FrameSource {
 public:
  RealTimeSource(std::unique_ptr<FrameSource> inner, double speed) : inner_(std::move(inner)), speed_(speed) {
    if (!(speed_ > 0)) throw InputError("replay options", 0, "speed must be > 0");
    description_ = inner_->describe();
    thread_ = std::thread([this] { produce(); });
  }
  ~RealTimeSource() override {
    stop();
    if (thread_.joinable()) thread_.join();
  }

  std::optional<Frame> next() override {
    bool overwritten = false;
    std::optional<Frame> f = mailbox_.take(-1.0, &overwritten);
    std::lock_guard<std::mutex> lock(mutex_);
    if (!f) {
      if (stats_.end_reason.empty()) stats_.end_reason = producer_error_.empty() ? "end of recording" : producer_error_;
      if (!producer_error_.empty()) {
        const std::string e = producer_error_;
        producer_error_.clear();
        throw InputError(description_, 0, e);
      }
      return std::nullopt;
    }
    f->gap_before |= overwritten;
    ++stats_.frames;
    if (f->gap_before) ++stats_.gaps;
    return f;
  }

  SourceStats stats() const override {
    std::lock_guard<std::mutex> lock(mutex_);
    SourceStats s = inner_stats_;
    const MailboxStats m = mailbox_.stats();
    s.frames = stats_.frames;
    s.gaps = stats_.gaps;
    s.mailbox_overwrites = m.overwrites;
    s.last_age_s = m.last_age_s;
    s.max_age_s = m.max_age_s;
    s.mean_age_s = m.mean_age_s();
    s.end_reason = stats_.end_reason;
    return s;
  }
  std::string describe() const override { return description_ + ", real time"; }
  void stop() override {
    stop_ = true;
    mailbox_.close();
  }

 private:
  void produce() {
    try {
      bool first = true;
      double t0 = 0.0, ts0 = 0.0;
      while (!stop_) {
        std::optional<Frame> f = inner_->next();
        {
          std::lock_guard<std::mutex> lock(mutex_);
          inner_stats_ = inner_->stats();
        }
        if (!f) break;
        if (first) {
          t0 = monotonic_now();
          ts0 = f->timestamp;
          first = false;
        }
        const double due = t0 + (f->timestamp - ts0) / speed_;
        // Sleep in short slices so stop() is honoured.
        for (double now = monotonic_now(); now < due && !stop_; now = monotonic_now())
          std::this_thread::sleep_for(std::chrono::duration<double>(std::min(due - now, 0.02)));
        if (stop_) break;
        mailbox_.put(std::move(*f), monotonic_now());
      }
    } catch (const std::exception& e) {
      std::lock_guard<std::mutex> lock(mutex_);
      producer_error_ = e.what();
    }
    mailbox_.close();
  }

  std::unique_ptr<FrameSource> inner_;
  double speed_;
  std::string description_;
  KeepLatestMailbox<Frame> mailbox_;
  std::thread thread_;
  std::atomic<bool> stop_{false};
  mutable std::mutex mutex_;
  SourceStats inner_stats_, stats_;
  std::string producer_error_;
};

}  // namespace

std::unique_ptr<FrameSource> make_real_time(std::unique_ptr<FrameSource> inner, double speed) {
  return std::make_unique<RealTimeSource>(std::move(inner), speed);
}

}  // namespace odgs
