#include "training_run.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <sstream>

#include "json.h"
#include "odgs/capture/error.h"

namespace odgs::runtime {

using splat::StepResult;
using splat::Trainer;

void TrainingRunOptions::check() const {
  if (!(budget_seconds >= 0) || !std::isfinite(budget_seconds))
    throw InputError("training run: budget_seconds must be a finite number >= 0 (0 = no budget)");
  if (budget_seconds == 0 && iterations < 1) throw InputError("training run: iterations must be >= 1");
  if (schedule_iterations < 0) throw InputError("training run: schedule_iterations must be >= 0 (0 = the default)");
  if (!(budget_slowdown >= 1.0)) throw InputError("training run: budget_slowdown must be >= 1");
  if (progress_every < 1 || csv_every < 1) throw InputError("training run: progress_every and csv_every must be >= 1");
}

namespace {

// Means of the training loss and PSNR since the last output that used them.
struct RunningMean {
  double loss = 0, psnr = 0;
  int n = 0;
  void add(const StepResult& r) { loss += r.loss, psnr += r.psnr, ++n; }
};

// Budget runs: the schedule is laid out for the iterations done plus those the remaining
// time allows at the recent speed, re-estimated after 20 iterations and then every 200
// (the first estimate is scaled by the slowdown the growing model will bring).
class BudgetSchedule {
 public:
  BudgetSchedule(long long start, double budget, double slowdown)
      : start_(start), budget_(budget), slowdown_(slowdown), last_done_(0) {}
  void update(Trainer& trainer, long long iteration, double seconds) {
    const long long done = iteration - start_;
    if (done != 20 && done - last_done_ < 200) return;
    const double rate = (seconds - last_seconds_) / std::max<long long>(1, done - last_done_);
    const double slow = done == 20 ? slowdown_ : 1.0;
    trainer.set_schedule_length(iteration + static_cast<long long>(std::max(0.0, budget_ - seconds) / (rate * slow)));
    last_seconds_ = seconds;
    last_done_ = done;
  }

 private:
  long long start_;
  double budget_, slowdown_;
  long long last_done_;
  double last_seconds_ = 0;
};

void print_progress(const Trainer& trainer, const TrainingRunOptions& o, const StepResult& r, long long done,
                    double seconds, const RunningMean& m) {
  const bool budget = o.budget_seconds > 0;
  const double per_it = seconds / static_cast<double>(done);
  const double eta = budget ? o.budget_seconds - seconds : static_cast<double>(o.iterations - done) * per_it;
  const long long total = budget ? trainer.schedule_length() : r.iteration - done + o.iterations;
  const double fraction = budget ? seconds / o.budget_seconds : static_cast<double>(done) / o.iterations;
  std::printf("[%6lld/%s%lld %3.0f%%] loss %.4f  psnr %.2f dB  gaussians %zu  %.3f s/it  ETA %s\n", r.iteration,
              budget ? "~" : "", total, 100.0 * fraction, m.loss / m.n, m.psnr / m.n, r.num_gaussians, per_it,
              format_duration(eta).c_str());
  std::fflush(stdout);
}

}  // namespace

void write_training_csv_header(std::ostream& csv) { csv << "iteration,seconds,loss,psnr,num_gaussians\n"; }

TrainingRunResult run_training(Trainer& trainer, const TrainingRunOptions& o, const StopToken& stop, std::ostream* csv) {
  o.check();
  const bool budget = o.budget_seconds > 0;
  const long long start = trainer.iteration();
  trainer.set_schedule_length(o.schedule_iterations > 0 ? o.schedule_iterations
                                                        : (budget ? trainer.options().reference_iterations
                                                                  : start + o.iterations));
  BudgetSchedule schedule(start, o.budget_seconds, o.budget_slowdown);
  RunningMean csv_mean, progress_mean;
  TrainingRunResult result;
  const auto t0 = std::chrono::steady_clock::now();
  while (true) {
    // The stop request is honoured first, so a run stopped at any point reports it.
    if (stop.stop_requested()) {
      result.interrupted = true;
      break;
    }
    if (!budget && result.iterations >= o.iterations) break;
    if (budget && result.seconds >= o.budget_seconds) break;
    const StepResult r = trainer.step();
    result.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    result.iterations = r.iteration - start;
    csv_mean.add(r);
    progress_mean.add(r);
    if (budget) schedule.update(trainer, r.iteration, result.seconds);
    if (r.iteration % o.csv_every == 0) {
      if (csv)
        *csv << r.iteration << "," << result.seconds << "," << csv_mean.loss / csv_mean.n << ","
             << csv_mean.psnr / csv_mean.n << "," << r.num_gaussians << "\n";
      csv_mean = {};
    }
    if (r.iteration % o.progress_every == 0) {
      if (!o.quiet) print_progress(trainer, o, r, result.iterations, result.seconds, progress_mean);
      progress_mean = {};
    }
  }
  return result;
}

void write_checkpoint_json(const std::string& path, const Trainer& trainer, const TrainingRunResult& run) {
  Json j;
  j["interrupted"] = true;
  j["iterations"] = trainer.iteration();
  j["train_seconds"] = number_or_null(run.seconds);
  j["num_gaussians"] = trainer.model().size();
  write_json_atomic(path, j);
}

std::string format_duration(double s) {
  if (!std::isfinite(s) || s < 0) return "?";
  const long long t = std::llround(s);
  std::ostringstream o;
  if (t >= 3600) o << t / 3600 << "h";
  if (t >= 60) o << (t / 60) % 60 << "m";
  o << t % 60 << "s";
  return o.str();
}

}  // namespace odgs::runtime
