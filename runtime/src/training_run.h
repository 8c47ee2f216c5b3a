#pragma once
// The training loop of `odgs train`, as library code the mapping node calls too: steps a
// splat::Trainer until an iteration count, a wall-clock budget or a stop request (Ctrl-C),
// lays the trainer's schedules out for the run (re-estimated from the measured speed when
// the run has a budget), appends train_log.csv rows and prints progress lines.
#include <ostream>
#include <string>

#include "odgs/splat/trainer.h"
#include "stop_signal.h"

namespace odgs::runtime {

struct TrainingRunOptions {
  long long iterations = 30000;  // steps of this run (without a budget)
  double budget_seconds = 0.0;   // > 0: step until this much wall-clock time has gone (0 = none)
  // Length the densification / opacity-reset / SH / learning-rate schedules are laid out for;
  // 0 = `iterations`, or the trainer's reference_iterations for a budget run. A budget run
  // then re-estimates it from its speed after 20 iterations and every 200.
  long long schedule_iterations = 0;
  // Budget runs: the expected mean s/it over the whole run divided by the s/it of the first
  // 20 iterations (the model grows, so iterations get slower); shapes the first estimate.
  double budget_slowdown = 1.5;
  int progress_every = 100;  // a progress line on stdout every N iterations ...
  bool quiet = false;        // ... unless quiet
  int csv_every = 10;        // a CSV row (means since the last row) every N iterations
  void check() const;        // throws InputError naming the field
};

struct TrainingRunResult {
  long long iterations = 0;  // steps this run took
  double seconds = 0.0;      // wall-clock time of those steps
  bool interrupted = false;  // the stop token fired before the run was complete
};

// The header of the CSV rows run_training() appends: iteration,seconds,loss,psnr,num_gaussians.
void write_training_csv_header(std::ostream& csv);

// Runs the loop. The stop token is polled before each step; a stop request ends the run with
// `interrupted` set (the model is as the last step left it: save it as a checkpoint).
// Iterations count from the trainer's current iteration, so a caller may run several times
// on one trainer; CSV seconds count from the start of this call. `csv` may be null.
TrainingRunResult run_training(splat::Trainer& trainer, const TrainingRunOptions& options, const StopToken& stop,
                               std::ostream* csv);

// checkpoint.json of an interrupted run: interrupted, iterations (of the trainer),
// train_seconds, num_gaussians. The caller saves the map itself (Trainer::save).
void write_checkpoint_json(const std::string& path, const splat::Trainer& trainer, const TrainingRunResult& run);

// "1h2m3s", "4m0s", "7s"; "?" for a negative or non-finite duration.
std::string format_duration(double seconds);

}  // namespace odgs::runtime
