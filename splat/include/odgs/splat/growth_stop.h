#pragma once
// Automatic end of growth: "only what the scene needs" without a Gaussian count given.
//
// At every densification round the trainer reports the mean photometric training loss of the
// iterations since the previous round and the Gaussian count. Growth stops for the rest of the
// run once the last `rounds` rounds grew the model and the loss fell by less than `min_gain`
// per doubling of the count:
//   gain = (L_old - L_now) / log2(N_now / N_old)  <  min_gain   (loss units: ~ mean |error|).
// Absolute, not relative: a model that is already near-exact (a flat-coloured room at 39 dB)
// still halves its small loss with every doubling, so only an absolute gain says that the
// added Gaussians fix nothing a viewer sees. The loss falls also from fitting what is there,
// most in the first rounds: no decision in the first `rounds` rounds (the first window
// starts after them), and `gain` over-states what
// the new Gaussians bought, so the rule errs toward growing. An opacity reset makes the loss
// jump for reasons of its own: restart() drops the history and the settling starts again.
#include <cstddef>
#include <deque>
#include <utility>

namespace odgs::splat {

class GrowthStop {
 public:
  // min_gain <= 0: never stops. rounds >= 2.
  GrowthStop(double min_gain, int rounds);

  // One densification round at `iteration`: returns true at the round growth stops (once).
  bool observe(long long iteration, double mean_loss, std::size_t count);
  // After an opacity reset: history dropped, no decision for the next `rounds` rounds.
  void restart();

  bool enabled() const { return min_gain_ > 0; }
  bool stopped() const { return stopped_at_ >= 0; }
  long long stopped_at() const { return stopped_at_; }          // iteration, -1 = growing
  std::size_t count_at_stop() const { return count_at_stop_; }  // Gaussians when it stopped
  // The last gain measured over a window that grew the model (NaN before the first).
  double last_gain() const { return last_gain_; }

 private:
  double min_gain_;
  int rounds_;
  int observed_ = 0;  // rounds since the start or the last restart()
  std::deque<std::pair<double, std::size_t>> history_;  // (mean loss, count) per round, oldest first
  long long stopped_at_ = -1;
  std::size_t count_at_stop_ = 0;
  double last_gain_;
};

}  // namespace odgs::splat
