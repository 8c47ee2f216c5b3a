// The training loop as library code (training_run.h), the stop signal guard
// (stop_signal.h) and the metrics report (training_report.h), on a tiny generated log.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <csignal>
#include <filesystem>
#include <fstream>
#include <regex>
#include <sstream>
#include <thread>

#include "child_role.h"
#include "json.h"
#include "odgs/capture/error.h"
#include "odgs/splat/dataset.h"
#include "odgs/splat/init.h"
#include "odgs/splat/rasterizer.h"
#include "odgs/splat/trainer.h"
#include "odgs/synth/synth.h"
#include "stop_signal.h"
#include "training_report.h"
#include "odgs/splat/ply.h"
#include "training_run.h"

using namespace odgs::runtime;
using namespace odgs::splat;
using ::testing::HasSubstr;
namespace fs = std::filesystem;

namespace {

fs::path test_root() {
  static const fs::path d = [] {
    const fs::path p = fs::temp_directory_path() / ("odgs_training_run_" + std::to_string(::getpid()));
    fs::remove_all(p);
    fs::create_directories(p);
    return p;
  }();
  return d;
}

// 9 frames of 32x16 (0 and 8 held out), written once per test binary run.
const Dataset& tiny_dataset() {
  static const Dataset ds = [] {
    odgs::synth::SynthOptions o;
    o.width = 32;
    o.num_frames = 9;
    o.samples_per_axis = 1;
    o.depth = false;
    o.persp_every = 8;
    o.persp_size = 8;
    o.sparse_points = 0;
    o.threads = 2;
    const std::string dir = (test_root() / "log").string();
    odgs::synth::write_synth_log(dir, o);
    return load_dataset(dir, DatasetOptions{});
  }();
  return ds;
}

std::unique_ptr<Trainer> tiny_trainer(float growth_stop_gain = 0.0f) {
  TrainerOptions o;
  o.render.threads = 2;
  o.densify.growth_stop_gain = growth_stop_gain;
  auto t = std::make_unique<Trainer>(o, make_cpu_rasterizer());
  for (const auto& v : tiny_dataset().train) t->add_view(v);
  Eigen::AlignedBox3f box = camera_bounds(t->views());
  box.min().array() -= 2.0f;
  box.max().array() += 2.0f;
  t->set_model(init_from_points(random_points(box, 300, 0), InitOptions{}));
  return t;
}

std::vector<std::string> lines_of(const std::string& s) {
  std::vector<std::string> out;
  std::istringstream in(s);
  for (std::string l; std::getline(in, l);) out.push_back(l);
  return out;
}

std::string slurp(const fs::path& p) {
  std::ifstream f(p);
  std::stringstream s;
  s << f.rdbuf();
  return s.str();
}

}  // namespace

TEST(TrainingRun, StopsAfterTheIterations) {
  auto trainer = tiny_trainer();
  TrainingRunOptions o;
  o.iterations = 7;
  o.csv_every = 2;
  o.quiet = true;
  std::ostringstream csv;
  write_training_csv_header(csv);
  const TrainingRunResult r = run_training(*trainer, o, StopToken(), &csv);
  EXPECT_EQ(r.iterations, 7);
  EXPECT_FALSE(r.interrupted);
  EXPECT_GT(r.seconds, 0.0);
  EXPECT_EQ(trainer->iteration(), 7);
  EXPECT_EQ(trainer->schedule_length(), 7);
  const auto rows = lines_of(csv.str());
  ASSERT_EQ(rows.size(), 4u);  // header + iterations 2, 4, 6
  EXPECT_EQ(rows[0], "iteration,seconds,loss,psnr,num_gaussians");
  EXPECT_EQ(rows[1].substr(0, 2), "2,");
  EXPECT_EQ(rows[3].substr(0, 2), "6,");

  // A second run continues from the trainer's iteration (the mapping node runs in chunks).
  o.iterations = 3;
  const TrainingRunResult r2 = run_training(*trainer, o, StopToken(), nullptr);
  EXPECT_EQ(r2.iterations, 3);
  EXPECT_EQ(trainer->iteration(), 10);
  EXPECT_EQ(trainer->schedule_length(), 10);
}

TEST(TrainingRun, StopsAtTheBudget) {
  auto trainer = tiny_trainer();
  TrainingRunOptions o;
  o.iterations = 1;  // ignored with a budget
  o.budget_seconds = 0.5;
  o.quiet = true;
  const TrainingRunResult r = run_training(*trainer, o, StopToken(), nullptr);
  EXPECT_FALSE(r.interrupted);
  EXPECT_GE(r.seconds, 0.5);
  EXPECT_LT(r.seconds, 5.0);
  EXPECT_GT(r.iterations, 1);
  EXPECT_EQ(trainer->iteration(), r.iterations);
  // Past 20 iterations the schedule is the estimate from the measured speed, not the
  // 30000-iteration reference it started from.
  if (r.iterations > 20) {
    EXPECT_LT(trainer->schedule_length(), 30000);
  }
}

TEST(TrainingRun, StopRequestInterrupts) {
  auto trainer = tiny_trainer();
  TrainingRunOptions o;
  o.iterations = 100000000;
  o.quiet = true;
  StopSource already;
  already.request_stop();
  const TrainingRunResult r0 = run_training(*trainer, o, already.token(), nullptr);
  EXPECT_TRUE(r0.interrupted);
  EXPECT_EQ(r0.iterations, 0);

  StopSource later;
  std::thread stopper([&] {
    std::this_thread::sleep_for(std::chrono::milliseconds(300));
    later.request_stop();
  });
  const TrainingRunResult r = run_training(*trainer, o, later.token(), nullptr);
  stopper.join();
  EXPECT_TRUE(r.interrupted);
  EXPECT_LT(r.iterations, o.iterations);
  EXPECT_GE(r.seconds, 0.2);

  // The checkpoint record of the interrupted run.
  const fs::path cp = test_root() / "checkpoint.json";
  write_checkpoint_json(cp.string(), *trainer, r);
  const Json j = Json::parse(slurp(cp));
  EXPECT_EQ(j["interrupted"], true);
  EXPECT_EQ(j["iterations"], trainer->iteration());
  EXPECT_EQ(j["num_gaussians"], trainer->model().size());
  EXPECT_DOUBLE_EQ(j["train_seconds"].get<double>(), r.seconds);
}

TEST(TrainingRun, BadOptionsAreRejected) {
  auto trainer = tiny_trainer();
  TrainingRunOptions o;
  o.iterations = 0;
  EXPECT_THROW(run_training(*trainer, o, StopToken(), nullptr), odgs::InputError);
  o.iterations = 1;
  o.csv_every = 0;
  EXPECT_THROW(run_training(*trainer, o, StopToken(), nullptr), odgs::InputError);
  o.csv_every = 1;
  o.budget_slowdown = 0.5;
  EXPECT_THROW(run_training(*trainer, o, StopToken(), nullptr), odgs::InputError);
  EXPECT_EQ(trainer->iteration(), 0);
}

// The child of ASecondSignalEndsTheProcess: a first SIGINT requests a stop, the second
// signal (args[0]) must end the process at once.
ODGS_CHILD_ROLE(second_signal) {
  const int second = std::stoi(args.at(0));
  const SignalStopGuard guard;
  std::raise(SIGINT);
  if (!guard.token().stop_requested()) return 2;
  std::raise(second);  // must not return
  return 3;
}

// Issue 11: a second SIGINT during a save or an evaluation used to be ignored.
TEST(StopSignal, ASecondSignalEndsTheProcess) {
  for (const int second : {SIGINT, SIGTERM}) {
    const pid_t child = odgs::test::spawn_child_role("second_signal", {std::to_string(second)});
    int status = 0;
    ASSERT_EQ(waitpid(child, &status, 0), child);
    EXPECT_TRUE(WIFSIGNALED(status)) << "exit code " << (WIFEXITED(status) ? WEXITSTATUS(status) : -1);
    if (WIFSIGNALED(status)) {
      EXPECT_EQ(WTERMSIG(status), second);
    }
  }
}

TEST(StopSignal, SigintAndSigtermRequestAStopWhileGuarded) {
  struct sigaction before {};
  sigaction(SIGINT, nullptr, &before);
  {
    const SignalStopGuard guard;
    EXPECT_FALSE(guard.token().stop_requested());
    std::raise(SIGINT);
    EXPECT_TRUE(guard.token().stop_requested());
    {
      const SignalStopGuard nested;  // keeps the pending request
      EXPECT_TRUE(nested.token().stop_requested());
    }
  }
  {
    const SignalStopGuard guard;  // a new outermost guard starts clear
    EXPECT_FALSE(guard.token().stop_requested());
    std::raise(SIGTERM);
    EXPECT_TRUE(guard.token().stop_requested());
  }
  struct sigaction after {};
  sigaction(SIGINT, nullptr, &after);
  EXPECT_EQ(after.sa_handler, before.sa_handler);
  EXPECT_FALSE(StopToken().stop_requested());
}

TEST(TrainingReport, WritesMetricsAndSummary) {
  auto trainer = tiny_trainer();
  for (int i = 0; i < 3; ++i) trainer->step();
  const Dataset& ds = tiny_dataset();
  const EvalResult test = trainer->evaluate(ds.test, ds.mode, ds.face_size);
  const EvalResult persp = trainer->evaluate(ds.persp, CameraMode::kErp, ds.face_size);
  MetricsReportInfo info = metrics_report_info(ds, 1);
  info.init = "300 random points";
  info.train_seconds = 1.5;
  info.eval_seconds = 0.25;
  info.map_path = "OUT/map.ply";
  info.images = false;
  const fs::path out = test_root() / "report";
  fs::create_directories(out);
  const std::string summary = write_metrics_report(out.string(), *trainer, info, test, persp);
  EXPECT_EQ(slurp(out / "summary.txt"), summary);
  EXPECT_THAT(summary, HasSubstr("odgs train summary ("));
  EXPECT_THAT(summary, HasSubstr("  held-out ERP    PSNR "));
  EXPECT_THAT(summary, HasSubstr("(2 frames)"));
  EXPECT_THAT(summary, HasSubstr("outputs         OUT/map.ply, metrics.json, train_log.csv\n"));

  const std::string text = slurp(out / "metrics.json");
  EXPECT_THAT(text, HasSubstr("\n  \"resolution\": [32, 16],\n"));
  EXPECT_THAT(text, HasSubstr("\n  \"iterations\": 3,\n"));
  EXPECT_THAT(text, HasSubstr("\n  \"face_size\": null,\n"));
  EXPECT_THAT(text, HasSubstr("\n  \"depth\": null,\n"));  // no depth figures were given
  EXPECT_THAT(text, HasSubstr("\n  \"floor\": null,\n"));  // no floor fit (train.floor.fit off)
  EXPECT_THAT(text, HasSubstr("\n  \"growth_stop\": null,\n"));  // train.densify.growth_stop_gain off
  EXPECT_THAT(text, HasSubstr("\n  \"range_samples\": null,\n"));  // train.loss.depth_weight 0
  EXPECT_THAT(text, HasSubstr("\n  \"exposure\": {\"optimised\": false},\n"));  // train.exposure.optimise off
  EXPECT_THAT(summary, HasSubstr("exposure        fixed (train.exposure.optimise off)\n"));
  EXPECT_THAT(text, HasSubstr("\"time_breakdown_s_per_it\": {\"render\": "));
  // A top-level key on its own line, 2 spaces in (json_text's layout).
  EXPECT_TRUE(std::regex_search(text, std::regex("\n  \"psnr\": [0-9.]+,\n")));
  const Json j = Json::parse(text);
  std::vector<std::string> keys;
  for (auto it = j.begin(); it != j.end(); ++it) keys.push_back(it.key());
  EXPECT_EQ(keys, (std::vector<std::string>{"dataset", "kind", "camera_model", "resolution", "face_size", "init",
                                            "iterations", "train_seconds", "seconds_per_iteration", "eval_seconds",
                                            "num_gaussians", "bytes_per_gaussian", "map_file_bytes", "depth", "floor",
                                            "range_samples", "growth_stop", "densify", "exposure", "nonfinite_gaussians_removed", "size_bound_removed", "num_train_views", "num_test_views", "psnr", "ssim",
                                            "ws_psnr", "persp_psnr", "persp_ssim", "loss", "persp_loss",
                                            "loss_definition", "downscale", "lpips", "time_breakdown_s_per_it",
                                            "test_views", "persp_views"}));
  EXPECT_EQ(j["loss_definition"], "(1 - l) L1 + l (1 - SSIM), l = 0.2, uniform pixel weights");
  EXPECT_EQ(j["densify"]["split"].get<std::size_t>(), trainer->densify_totals().split);
  EXPECT_EQ(j["densify"]["screen_gate_refused"].get<std::size_t>(), 0u);  // the gate is off by default
  {  // With the automatic end of growth on: its settings, and null until it stops.
    auto with_stop = tiny_trainer(0.02f);
    with_stop->step();
    write_metrics_report(out.string(), *with_stop, info, test, persp);
    const Json g = Json::parse(slurp(out / "metrics.json"))["growth_stop"];
    EXPECT_DOUBLE_EQ(g["min_gain_per_doubling"].get<double>(), 0.02f);
    EXPECT_EQ(g["rounds"].get<int>(), 5);
    EXPECT_TRUE(g["stopped_at_iteration"].is_null());
    EXPECT_TRUE(g["gaussians_at_stop"].is_null());
    EXPECT_TRUE(g["last_gain_per_doubling"].is_null());
    write_metrics_report(out.string(), *trainer, info, test, persp);  // the file the checks below read
  }
  EXPECT_EQ(j["test_views"].size(), 2u);
  EXPECT_EQ(j["persp_views"].size(), 8u);
  EXPECT_TRUE(j["lpips"].is_null());
  EXPECT_DOUBLE_EQ(j["seconds_per_iteration"].get<double>(), 0.5);
  EXPECT_EQ(j["bytes_per_gaussian"].get<int>(), static_cast<int>(gaussian_ply_row_bytes(trainer->model().max_sh_degree)));
  EXPECT_TRUE(j["map_file_bytes"].is_null());  // OUT/map.ply was never written
}
