#include "odgs/splat/growth_stop.h"

#include <cmath>
#include <limits>
#include <stdexcept>

namespace odgs::splat {

namespace {
// A window that grew the count by less than this (log2: 3.5 %) measures noise, not growth.
constexpr double kMinDoublings = 0.05;
}  // namespace

GrowthStop::GrowthStop(double min_gain, int rounds)
    : min_gain_(min_gain), rounds_(rounds), last_gain_(std::numeric_limits<double>::quiet_NaN()) {
  if (rounds < 2) throw std::invalid_argument("GrowthStop: rounds must be >= 2");
}

void GrowthStop::restart() {
  history_.clear();
  observed_ = 0;
}

bool GrowthStop::observe(long long iteration, double mean_loss, std::size_t count) {
  if (!enabled() || stopped()) return false;
  if (!std::isfinite(mean_loss) || mean_loss <= 0 || count == 0) return false;
  ++observed_;
  history_.emplace_back(mean_loss, count);
  if (history_.size() > static_cast<std::size_t>(rounds_) + 1) history_.pop_front();
  if (observed_ <= rounds_) return false;  // the first window starts after the initial fit settled
  const auto [loss_old, count_old] = history_.front();
  const double doublings = std::log2(static_cast<double>(count) / static_cast<double>(count_old));
  if (doublings < kMinDoublings) return false;
  last_gain_ = (loss_old - mean_loss) / doublings;
  if (last_gain_ >= min_gain_) return false;
  stopped_at_ = iteration;
  count_at_stop_ = count;
  return true;
}

}  // namespace odgs::splat
