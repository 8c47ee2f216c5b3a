// End-to-end training on a tiny synthetic log (64x32): the Trainer object, and the
// `odgs train` / `odgs render` command-line contract (files, limits, errors, Ctrl-C).
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <unistd.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <memory>
#include <tuple>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <limits>
#include <sstream>

#include "odgs/capture/error.h"
#include "odgs/splat/dataset.h"
#include "odgs/splat/init.h"
#include "odgs/splat/ply.h"
#include "odgs/splat/rasterizer.h"
#include "odgs/splat/trainer.h"
#include "odgs/synth/synth.h"

using namespace odgs::splat;
using ::testing::HasSubstr;
namespace fs = std::filesystem;

namespace {

fs::path test_root() {
  static const fs::path d = [] {
    const fs::path p = fs::temp_directory_path() / ("odgs_train_e2e_" + std::to_string(::getpid()));
    fs::remove_all(p);
    fs::create_directories(p);
    return p;
  }();
  return d;
}

odgs::synth::SynthOptions tiny_options() {
  odgs::synth::SynthOptions o;
  o.width = 64;
  o.num_frames = 17;  // frames 0, 8, 16 held out
  o.trajectory = "roam";
  o.samples_per_axis = 2;
  o.depth = false;
  o.persp_every = 8;
  o.persp_size = 24;
  o.threads = 2;
  return o;
}

// The tiny log, written once per test binary run.
std::string tiny_log() {
  static const std::string dir = [] {
    const std::string d = (test_root() / "log").string();
    odgs::synth::write_synth_log(d, tiny_options());
    return d;
  }();
  return dir;
}

// Surface points of the synthetic scene (the "SfM" cloud), as a PLY file and in memory.
PointCloud tiny_cloud() {
  const auto scene = odgs::synth::make_scene(tiny_options());
  std::vector<Eigen::Vector3d> pts;
  std::vector<Eigen::Vector3f> rgb;
  scene->sample_surface(1500, 3, &pts, &rgb);
  PointCloud pc;
  for (std::size_t i = 0; i < pts.size(); ++i) {
    pc.xyz.push_back(pts[i].cast<float>());
    pc.rgb.push_back(rgb[i]);
  }
  return pc;
}

std::string tiny_cloud_ply() {
  static const std::string path = [] {
    const PointCloud pc = tiny_cloud();
    const std::string p = (test_root() / "points.ply").string();
    std::ofstream f(p);
    f << "ply\nformat ascii 1.0\nelement vertex " << pc.xyz.size()
      << "\nproperty float x\nproperty float y\nproperty float z\nproperty uchar red\nproperty uchar green\n"
         "property uchar blue\nend_header\n";
    for (std::size_t i = 0; i < pc.xyz.size(); ++i)
      f << pc.xyz[i].x() << " " << pc.xyz[i].y() << " " << pc.xyz[i].z() << " " << int(pc.rgb[i].x() * 255) << " "
        << int(pc.rgb[i].y() * 255) << " " << int(pc.rgb[i].z() * 255) << "\n";
    return p;
  }();
  return path;
}

TrainerOptions fast_options(long long iterations) {
  TrainerOptions o;
  o.render.threads = 2;
  o.reference_iterations = 30000;
  (void)iterations;
  return o;
}

// A trainer on every training view of `ds`, started from the tiny cloud (or `init`), with
// its schedule laid out for `length` iterations.
std::unique_ptr<Trainer> tiny_trainer(const Dataset& ds, const TrainerOptions& o, long long length,
                                      const GaussianModel* init = nullptr) {
  auto t = std::make_unique<Trainer>(o, make_cpu_rasterizer());
  for (const auto& v : ds.train) t->add_view(v);
  t->set_model(init ? *init : init_from_points(tiny_cloud(), InitOptions{}));
  t->set_schedule_length(length);
  return t;
}

// WS-PSNR written out from its definition (weights cos(latitude) of each row), colours
// clamped to [0, 1] as the metric does.
double reference_ws_psnr(const std::vector<float>& a, const std::vector<float>& b, int width, int height) {
  double se = 0, wsum = 0;
  for (int y = 0; y < height; ++y) {
    const double lat = (0.5 - (y + 0.5) / height) * M_PI;
    for (int x = 0; x < 3 * width; ++x) {
      const std::size_t k = static_cast<std::size_t>(y) * 3 * width + x;
      const double d = std::clamp(a[k], 0.0f, 1.0f) - std::clamp(b[k], 0.0f, 1.0f);
      se += std::cos(lat) * d * d;
      wsum += std::cos(lat);
    }
  }
  return 10.0 * std::log10(wsum / se);
}

std::string odgs_binary() {
  // Test executables live in <build>/tests/, the odgs executable in <build>/.
  return (fs::canonical("/proc/self/exe").parent_path().parent_path() / "odgs").string();
}

struct RunResult {
  int rc = -1;
  std::string output;
};

RunResult run(const std::string& args) {
  RunResult r;
  const std::string cmd = odgs_binary() + " " + args + " 2>&1";
  FILE* p = popen(cmd.c_str(), "r");
  if (!p) return r;
  std::array<char, 4096> buf;
  std::size_t n;
  while ((n = fread(buf.data(), 1, buf.size(), p)) > 0) r.output.append(buf.data(), n);
  const int status = pclose(p);
  r.rc = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return r;
}

std::string slurp(const fs::path& p) {
  std::ifstream f(p);
  std::stringstream s;
  s << f.rdbuf();
  return s.str();
}

}  // namespace

TEST(TrainTrainer, FewHundredIterationsRaiseHeldOutPsnr) {
  DatasetOptions dopt;
  const Dataset ds = load_dataset(tiny_log(), dopt);
  ASSERT_EQ(ds.test.size(), 3u);
  const long long iterations = 300;
  Trainer trainer(fast_options(iterations), make_cpu_rasterizer());
  for (const auto& v : ds.train) trainer.add_view(v);
  trainer.set_model(init_from_points(tiny_cloud(), InitOptions{}));
  trainer.set_schedule_length(iterations);
  const EvalResult before = trainer.evaluate(ds.test, ds.mode, ds.face_size);
  std::size_t cloned = 0, split = 0, pruned = 0;
  for (long long i = 0; i < iterations; ++i) {
    const StepResult r = trainer.step();
    cloned += r.densify.cloned, split += r.densify.split, pruned += r.densify.pruned;
    ASSERT_TRUE(std::isfinite(r.loss));
  }
  // The reported held-out loss is the training loss formula on uniform pixels, the WS-PSNR
  // the cos(latitude)-weighted PSNR (computed here independently).
  std::vector<double> expected_loss, expected_ws;
  const EvalResult after = trainer.evaluate(ds.test, ds.mode, ds.face_size, [&](const View& v, const std::vector<float>& rgb) {
    LossOptions plain;
    expected_loss.push_back(photometric_loss(rgb.data(), v.rgb.data(), v.width(), v.height(), nullptr, plain, nullptr).loss);
    expected_ws.push_back(reference_ws_psnr(rgb, v.rgb, v.width(), v.height()));
  });
  ASSERT_EQ(after.views.size(), expected_loss.size());
  double ws_sum = 0;
  for (std::size_t k = 0; k < expected_loss.size(); ++k) {
    EXPECT_DOUBLE_EQ(after.views[k].loss, expected_loss[k]);
    EXPECT_NEAR(after.views[k].ws_psnr, expected_ws[k], 1e-6);
    ws_sum += expected_ws[k];
  }
  EXPECT_NEAR(after.ws_psnr, ws_sum / expected_ws.size(), 1e-6);
  // Measured: loss 0.358 -> 0.132, PSNR 11.1 -> 19.4 dB with 3250 splits. Without the
  // screen-space gradient (no densification) it reaches 0.182 / 17.6 dB: the bars sit
  // between, about 1 dB below what the code achieves.
  EXPECT_LT(after.loss, 0.45 * before.loss) << "before " << before.loss << " after " << after.loss;
  EXPECT_GT(cloned + split, 500u) << "cloned " << cloned << " split " << split;
  EXPECT_GT(pruned, 0u);
  EXPECT_EQ(trainer.iteration(), iterations);
  EXPECT_EQ(trainer.model().active_sh_degree, 3);  // raised every 10 iterations at this schedule length
  EXPECT_TRUE(trainer.model().consistent());
  EXPECT_TRUE(trainer.optimizer().consistent_with(trainer.model()));
  EXPECT_EQ(trainer.stats().size(), trainer.model().size());
  EXPECT_GT(after.psnr, 18.4) << "before " << before.psnr << " after " << after.psnr;
  EXPECT_GT(after.ssim, 0.6) << "before " << before.ssim << " after " << after.ssim;
  EXPECT_GT(after.ws_psnr, after.psnr);  // the errors concentrate near the poles
  // The trained map survives a save / load bit-exactly.
  const std::string path = (test_root() / "trained.ply").string();
  trainer.save(path);
  const GaussianModel loaded = load_gaussian_ply(path);
  EXPECT_EQ(loaded.mean, trainer.model().mean);
  EXPECT_EQ(loaded.sh, trainer.model().sh);
}

// Budget with a growth schedule (densify.max_gaussians + growth_fraction): never above the
// cap at any iteration, the cap rising linearly from the first round's count to the budget
// over the stated share of the densification window, and the budget reached.
TEST(TrainTrainer, BudgetGrowsOnItsScheduleAndIsNeverExceeded) {
  const Dataset ds = load_dataset(tiny_log(), DatasetOptions{});
  TrainerOptions o = fast_options(300);
  const GaussianModel init = init_from_points(tiny_cloud(), InitOptions{});
  o.densify.max_gaussians = init.size() + 600;
  o.densify.growth_fraction = 0.5f;
  o.weight_prune_interval = 0;
  const std::unique_ptr<Trainer> owned = tiny_trainer(ds, o, 300, &init);
  Trainer& trainer = *owned;
  const long long start = trainer.scaled(o.densify.start_iteration), stop = trainer.scaled(o.densify.stop_iteration);
  const double ramp = 0.5 * double(stop - start);
  std::size_t base = 0, peak = 0, at_half_ramp = 0;
  for (int i = 0; i < 300; ++i) {
    const StepResult r = trainer.step();
    ASSERT_LE(r.num_gaussians, o.densify.max_gaussians) << "iteration " << r.iteration;
    if (r.densified) {
      // The count before this first round (an exchange removes one Gaussian per admitted split).
      if (base == 0)
        base = trainer.model().size() - r.densify.cloned - r.densify.split + r.densify.pruned + r.densify.exchanged;
      const double progress = std::clamp(double(r.iteration - start) / ramp, 0.0, 1.0);
      const std::size_t cap = base + std::size_t(std::floor(progress * double(o.densify.max_gaussians - base)));
      EXPECT_EQ(trainer.budget_now(), cap) << "iteration " << r.iteration;
      EXPECT_LE(trainer.model().size() + r.densify.pruned, cap) << "iteration " << r.iteration;
      if (progress <= 0.5) at_half_ramp = std::max(at_half_ramp, trainer.model().size() + r.densify.pruned);
    }
    peak = std::max(peak, r.num_gaussians);
  }
  EXPECT_GT(base, 0u);
  // Half way up the ramp the model holds at most half of the growth; by the end it used the budget.
  EXPECT_LE(at_half_ramp, base + 300 + 1);
  EXPECT_GE(peak, o.densify.max_gaussians - 60);
  // Without the schedule the same budget is spent on the first rounds.
  TrainerOptions all_at_once = o;
  all_at_once.densify.growth_fraction = 0.0f;
  EXPECT_EQ(tiny_trainer(ds, all_at_once, 300, &init)->budget_now(), o.densify.max_gaussians);
  o.densify.growth_fraction = 1.5f;
  EXPECT_THROW(o.densify.check(), odgs::InputError);
}

// Screen-size rule under a budget with the budget's footprint (densify.screen_radius_from_budget):
// the radius is max_screen_radius * sqrt(P / N) for a budget N below the P pixels of a training
// view (64x32 here), max_screen_radius at and above it and without a budget or the option; and
// with the larger radius fewer Gaussians are split for their screen size in the same run.
TEST(TrainTrainer, ScreenRadiusGrowsWithWhatTheBudgetAffords) {
  const Dataset ds = load_dataset(tiny_log(), DatasetOptions{});
  PointCloud sparse;  // every 4th point of the cloud: room under a budget of a quarter of the pixels
  const PointCloud cloud = tiny_cloud();
  for (std::size_t i = 0; i < cloud.xyz.size(); i += 4) sparse.xyz.push_back(cloud.xyz[i]), sparse.rgb.push_back(cloud.rgb[i]);
  const GaussianModel init = init_from_points(sparse, InitOptions{});
  TrainerOptions o = fast_options(300);
  o.densify.max_screen_radius = 4.0f;
  o.densify.screen_rule_with_budget = true;
  o.densify.screen_radius_from_budget = true;
  o.weight_prune_interval = 0;
  const double pixels = 64.0 * 32.0;
  for (const std::size_t budget : {std::size_t(128), std::size_t(512), std::size_t(2048), std::size_t(8000)}) {
    o.densify.max_gaussians = budget;
    const float expected = 4.0f * static_cast<float>(std::max(1.0, std::sqrt(pixels / double(budget))));
    EXPECT_FLOAT_EQ(tiny_trainer(ds, o, 300, &init)->screen_radius_for_budget(), expected) << "budget " << budget;
  }
  o.densify.max_gaussians = 0;
  EXPECT_FLOAT_EQ(tiny_trainer(ds, o, 300, &init)->screen_radius_for_budget(), 4.0f);
  // The same 300 iterations at a budget of a quarter of the pixels (8 px), with and without.
  o.densify.max_gaussians = 512;  // a quarter of P: the radius doubles
  ASSERT_LT(init.size() + 100, o.densify.max_gaussians);
  std::size_t screen_large[2] = {0, 0};
  for (const bool from_budget : {false, true}) {
    o.densify.screen_radius_from_budget = from_budget;
    const std::unique_ptr<Trainer> t = tiny_trainer(ds, o, 300, &init);
    for (int i = 0; i < 300; ++i) {
      const StepResult r = t->step();
      ASSERT_LE(r.num_gaussians, o.densify.max_gaussians);
      if (r.densified) screen_large[from_budget] += r.densify.screen_large;
    }
  }
  EXPECT_GT(screen_large[0], 0u) << "the plain 4 px rule splits Gaussians for their size";
  EXPECT_LT(screen_large[1], screen_large[0]) << "the budget's radius splits fewer";
}

// Opacity sparsity (loss.opacity_weight): the same 300 iterations end with far fewer Gaussians
// (the ones that explain little drift transparent and are pruned) at a bounded loss cost.
TEST(TrainTrainer, OpacitySparsityPrunesGaussiansThatExplainLittle) {
  const Dataset ds = load_dataset(tiny_log(), DatasetOptions{});
  auto train = [&](float weight) {
    TrainerOptions o = fast_options(300);
    o.loss.opacity_weight = weight;
    const std::unique_ptr<Trainer> owned = tiny_trainer(ds, o, 300);
    Trainer& trainer = *owned;
    double opacity_loss = 0;
    for (int i = 0; i < 300; ++i) opacity_loss += trainer.step().opacity_loss;
    const EvalResult e = trainer.evaluate(ds.test, ds.mode, ds.face_size);
    std::printf("  opacity_weight %.2f: %zu Gaussians, held-out loss %.4f PSNR %.2f dB, mean opacity term %.2e\n",
                weight, trainer.model().size(), e.loss, e.psnr, opacity_loss / 300);
    return std::make_tuple(trainer.model().size(), e.loss, opacity_loss);
  };
  const auto [n0, loss0, term0] = train(0.0f);
  const auto [n1, loss1, term1] = train(1.0f);
  EXPECT_EQ(term0, 0.0);
  EXPECT_GT(term1, 0.0);
  // Measured: 2645 -> 1466 Gaussians, held-out loss 0.132 -> 0.166 (19.4 -> 18.3 dB): fewer
  // Gaussians for some quality, the trade the README's node runs measure at full size.
  EXPECT_LT(double(n1), 0.7 * double(n0));
  EXPECT_LT(loss1, 1.5 * loss0);
}

// Perspective renders of an ERP-trained model: the three eval_dilation modes give three
// different (finite) images; ERP renders at the training size are the same in all of them.
TEST(TrainTrainer, EvalDilationModes) {
  DatasetOptions dopt;
  const Dataset ds = load_dataset(tiny_log(), dopt);
  ASSERT_FALSE(ds.persp.empty());
  std::vector<std::vector<float>> persp, erp;
  for (EvalDilation mode : {EvalDilation::kPlain, EvalDilation::kCentre, EvalDilation::kPerGaussian}) {
    TrainerOptions o = fast_options(1);
    o.eval_dilation = mode;
    Trainer t(o, make_cpu_rasterizer());
    for (const auto& v : ds.train) t.add_view(v);
    t.set_model(init_from_points(tiny_cloud(), InitOptions{}));
    // The model knows the pixels it is fitted at (its PLY carries them for odgs render).
    EXPECT_DOUBLE_EQ(t.model().fitted_pixels_per_radian, pixels_per_radian(*ds.train[0].camera));
    persp.push_back(t.render_rgb(*ds.persp[0].camera, ds.persp[0].T_wc));
    erp.push_back(t.render_rgb(*ds.test[0].camera, ds.test[0].T_wc));
    for (float x : persp.back()) ASSERT_TRUE(std::isfinite(x));
  }
  EXPECT_NE(persp[0], persp[1]);
  EXPECT_NE(persp[1], persp[2]);
  EXPECT_EQ(erp[0], erp[1]);
  EXPECT_EQ(erp[1], erp[2]);
  // Views added after the model stamp it too.
  Trainer late(fast_options(1), make_cpu_rasterizer());
  late.set_model(init_from_points(tiny_cloud(), InitOptions{}));
  EXPECT_EQ(late.model().fitted_pixels_per_radian, 0.0);
  late.add_view(ds.train[0]);
  EXPECT_DOUBLE_EQ(late.model().fitted_pixels_per_radian, ds.train[0].width() / (2 * M_PI));
  EXPECT_EQ(parse_eval_dilation("per_gaussian"), EvalDilation::kPerGaussian);
  try {
    parse_eval_dilation("mip");
    ADD_FAILURE() << "no error for an unknown eval_dilation";
  } catch (const odgs::InputError& e) {
    EXPECT_THAT(e.what(), HasSubstr("not one of: plain, centre, per_gaussian"));
  }
}

TEST(TrainTrainer, CubemapBaselineTrainsOnFacesAndEvaluatesOnErp) {
  DatasetOptions dopt;
  dopt.camera_mode = CameraMode::kCubemap;
  const Dataset ds = load_dataset(tiny_log(), dopt);
  EXPECT_EQ(ds.train.size(), 14u * 6);
  Trainer trainer(fast_options(120), make_cpu_rasterizer());
  for (const auto& v : ds.train) trainer.add_view(v);
  trainer.set_model(init_from_points(tiny_cloud(), InitOptions{}));
  trainer.set_schedule_length(120);
  const EvalResult before = trainer.evaluate(ds.test, ds.mode, ds.face_size);
  for (int i = 0; i < 120; ++i) trainer.step();
  std::vector<double> expected_ws;
  const EvalResult after = trainer.evaluate(ds.test, ds.mode, ds.face_size, [&](const View& v, const std::vector<float>& rgb) {
    ASSERT_EQ(rgb.size(), v.rgb.size());  // stitched back to the ERP size
    expected_ws.push_back(reference_ws_psnr(rgb, v.rgb, v.width(), v.height()));
  });
  EXPECT_GT(after.psnr, before.psnr + 1.0) << "before " << before.psnr << " after " << after.psnr;
  ASSERT_EQ(after.views.size(), 3u);
  for (std::size_t k = 0; k < 3; ++k) EXPECT_NEAR(after.views[k].ws_psnr, expected_ws[k], 1e-6);
}

TEST(TrainTrainer, GrowsAndPrunesConsistently) {
  const Dataset ds = load_dataset(tiny_log(), DatasetOptions{});
  TrainerOptions o = fast_options(50);
  o.weight_prune_interval = 0;
  Trainer trainer(o, make_cpu_rasterizer());
  trainer.add_view(ds.train[0]);
  const GaussianModel init = init_from_points(tiny_cloud(), InitOptions{});
  trainer.set_model(init);
  trainer.step();
  trainer.add_gaussians(init);  // incremental growth
  EXPECT_EQ(trainer.model().size(), 2 * init.size());
  EXPECT_TRUE(trainer.optimizer().consistent_with(trainer.model()));
  EXPECT_EQ(trainer.stats().size(), trainer.model().size());
  trainer.add_view(ds.train[1]);
  trainer.step();
  // 25 faint specks (5 mm, opacity 0.02) blend next to nothing and must go; 25 opaque
  // 10 cm blobs in the open under the ceiling (cameras at about 1 m) blend a lot and stay.
  GaussianModel extra;
  extra.resize(50);
  for (std::size_t i = 0; i < extra.size(); ++i) {
    const bool faint = i < 25;
    extra.mean[3 * i] = 3.0f + 0.08f * (i % 25), extra.mean[3 * i + 1] = faint ? 2.5f : 3.5f, extra.mean[3 * i + 2] = 2.5f;
    for (int k = 0; k < 3; ++k) extra.log_scale[3 * i + k] = std::log(faint ? 0.005f : 0.1f);
    extra.quat[4 * i] = 1.0f;
    extra.opacity[i] = inverse_sigmoid(faint ? 0.02f : 0.95f);
    extra.set_rgb(i, 0.8f, 0.2f, 0.2f);
  }
  const std::size_t first_extra = trainer.model().size();
  trainer.add_gaussians(extra);
  const std::size_t before_prune = trainer.model().size();
  const std::vector<float> means_before = trainer.model().mean;
  const std::size_t pruned = trainer.prune_by_blend_weight();
  auto kept = [&](std::size_t i) {  // is Gaussian i of before the prune still there?
    for (std::size_t j = 0; j < trainer.model().size(); ++j)
      if (std::equal(&means_before[3 * i], &means_before[3 * i + 3], &trainer.model().mean[3 * j])) return true;
    return false;
  };
  int faint_kept = 0, opaque_kept = 0;
  for (std::size_t i = 0; i < 50; ++i) (i < 25 ? faint_kept : opaque_kept) += kept(first_extra + i);
  EXPECT_EQ(faint_kept, 0);
  EXPECT_EQ(opaque_kept, 25);
  EXPECT_GE(pruned, 25u);
  EXPECT_EQ(trainer.model().size(), before_prune - pruned);
  EXPECT_TRUE(trainer.optimizer().consistent_with(trainer.model()));
  EXPECT_EQ(trainer.stats().size(), trainer.model().size());
}

// Finiteness guard (issue 11): NaN / Inf that appear mid-training are removed at the next
// densification round (and before any save), counted, and never reach the written map.
TEST(TrainTrainer, NonFiniteGaussiansNeverReachTheMap) {
  const Dataset ds = load_dataset(tiny_log(), DatasetOptions{});
  TrainerOptions o = fast_options(120);
  o.weight_prune_interval = 0;
  Trainer t(o, make_cpu_rasterizer());
  for (const auto& v : ds.train) t.add_view(v);
  t.set_model(init_from_points(tiny_cloud(), InitOptions{}));
  t.set_schedule_length(120);
  for (int i = 0; i < 20; ++i) t.step();
  GaussianModel& m = t.mutable_model();
  m.mean[3 * 3 + 1] = std::numeric_limits<float>::quiet_NaN();
  m.log_scale[3 * 5] = std::numeric_limits<float>::infinity();
  m.sh[kShFloats * 5 + 4] = std::numeric_limits<float>::quiet_NaN();  // same Gaussian twice: counted once
  m.opacity[8] = -std::numeric_limits<float>::infinity();
  for (int i = 20; i < 120; ++i) t.step();  // a densification round at 100
  EXPECT_EQ(t.nonfinite_removed(), 3u);
  EXPECT_EQ(first_nonfinite(t.model()), "");
  EXPECT_TRUE(t.optimizer().consistent_with(t.model()));
  EXPECT_EQ(t.stats().size(), t.model().size());
  // A NaN after the last round is removed by save().
  t.mutable_model().quat[0] = std::numeric_limits<float>::quiet_NaN();
  const fs::path out = test_root() / "guarded.ply";
  t.save(out.string());
  EXPECT_EQ(t.nonfinite_removed(), 4u);
  EXPECT_EQ(load_gaussian_ply(out.string()).size(), t.model().size());
}

// DensifyOptions::size_bound holds for the whole run: a Gaussian grown past size_bound x extent
// after the densification window is removed at the next interval; one below it stays; with the
// bound off it stays too.
TEST(TrainTrainer, SizeBoundRemovesGiantsAlsoAfterTheDensificationWindow) {
  const Dataset ds = load_dataset(tiny_log(), DatasetOptions{});
  for (const float bound : {10.0f, 0.0f}) {
    TrainerOptions o = fast_options(120);
    o.weight_prune_interval = 0;
    o.densify.size_bound = bound;
    auto t = tiny_trainer(ds, o, 120);  // window ends at 60; intervals of 50: rounds at 50, 100
    for (int i = 0; i < 80; ++i) t->step();
    GaussianModel& m = t->mutable_model();
    const float ext = t->extent();
    m.log_scale[3 * 7 + 1] = std::log(20.0f * ext);  // a giant
    m.log_scale[3 * 9 + 2] = std::log(5.0f * ext);   // large, within the bound
    const std::size_t before = m.size();
    std::size_t pruned = 0;
    for (int i = 80; i < 100; ++i) pruned += t->step().size_pruned;
    auto max_scale = [&](std::size_t i) {
      const float* ls = &t->model().log_scale[3 * i];
      return std::exp(std::max({ls[0], ls[1], ls[2]}));
    };
    std::size_t giants = 0, large = 0;
    for (std::size_t i = 0; i < t->model().size(); ++i) {
      giants += max_scale(i) > 15.0f * ext;
      large += max_scale(i) > 4.0f * ext && max_scale(i) <= 10.0f * ext;
    }
    EXPECT_EQ(large, 1u) << "bound " << bound;
    EXPECT_EQ(giants, bound > 0 ? 0u : 1u) << "bound " << bound;
    EXPECT_EQ(pruned, bound > 0 ? 1u : 0u);
    EXPECT_EQ(t->size_bound_removed(), pruned);
    EXPECT_EQ(t->model().size(), before - pruned);
    EXPECT_TRUE(t->optimizer().consistent_with(t->model()));
    EXPECT_EQ(t->stats().size(), t->model().size());
  }
}

// The schedule's recurring events: with a constant period exactly the old iteration % period
// rule (fixed-length runs are unchanged); under the period changes of a budget run (re-estimated
// every 200 iterations) every gap stays within the periods used, where the modulo rule fires
// twice within a few hundred iterations.
TEST(TrainTrainer, PeriodicEventsKeepTheirSpacingWhenThePeriodChanges) {
  for (const long long p : {1LL, 7LL, 100LL, 2490LL}) {
    PeriodicEvent e;
    for (long long it = 1; it <= 10000; ++it) ASSERT_EQ(e.due(it, p), it % p == 0) << "period " << p << " it " << it;
  }
  std::mt19937 rng(3);
  std::uniform_int_distribution<long long> pick(900, 1100);
  PeriodicEvent e;
  long long period = 1000, last = 0, last_modulo = 0, fires = 0, min_gap_modulo = 1 << 30;
  for (long long it = 1; it <= 30000; ++it) {
    if (it % 200 == 0) period = pick(rng);
    if (e.due(it, period)) {
      if (last > 0) {
        EXPECT_GE(it - last, 900) << "at " << it;
        EXPECT_LE(it - last, 1100) << "at " << it;
      }
      last = it;
      ++fires;
    }
    if (it % period == 0) {
      if (last_modulo > 0) min_gap_modulo = std::min(min_gap_modulo, it - last_modulo);
      last_modulo = it;
    }
  }
  EXPECT_GE(fires, 27);
  EXPECT_LE(fires, 34);
  EXPECT_LT(min_gap_modulo, 900) << "the sequence should show the modulo rule's double events";
  PeriodicEvent late;  // first asked mid-run: continues as the modulo would
  EXPECT_FALSE(late.due(2999, 1000));
  EXPECT_TRUE(late.due(3000, 1000));
}

TEST(TrainTrainer, SameSeedSameModel) {
  const Dataset ds = load_dataset(tiny_log(), DatasetOptions{});
  auto train = [&](int threads) {
    TrainerOptions o = fast_options(120);
    o.render.threads = threads;
    Trainer t(o, make_cpu_rasterizer());
    for (const auto& v : ds.train) t.add_view(v);
    t.set_model(init_from_points(tiny_cloud(), InitOptions{}));
    t.set_schedule_length(120);
    for (int i = 0; i < 120; ++i) t.step();  // includes a densification round at 100
    return t.model();
  };
  const GaussianModel a = train(2), b = train(1);
  ASSERT_EQ(a.size(), b.size());
  EXPECT_EQ(a.mean, b.mean);
  EXPECT_EQ(a.sh, b.sh);
  EXPECT_EQ(a.opacity, b.opacity);
}

TEST(TrainCommand, WritesTheContractedOutputs) {
  const fs::path out = test_root() / "cli_out";
  const RunResult r = run("train --log " + tiny_log() + " --out " + out.string() + " --init " + tiny_cloud_ply() +
                          " --iterations 40 --threads 2");
  ASSERT_EQ(r.rc, 0) << r.output;
  EXPECT_THAT(r.output, HasSubstr("held-out ERP"));
  for (const char* f : {"map.ply", "metrics.json", "train_log.csv", "summary.txt", "test/000000.png", "test/000008.png",
                        "test/000016.png"})
    EXPECT_TRUE(fs::exists(out / f)) << f;
  std::size_t persp = 0;
  for (const auto& e : fs::directory_iterator(out / "test_persp")) persp += e.path().extension() == ".png";
  EXPECT_EQ(persp, 12u);  // 4 views at frames 0, 8, 16
  const std::string m = slurp(out / "metrics.json");
  for (const char* key : {"\"psnr\": ", "\"ssim\": ", "\"ws_psnr\": ", "\"persp_psnr\": ", "\"num_gaussians\": ",
                          "\"iterations\": 40,", "\"train_seconds\": ", "\"test_views\": ", "\"persp_views\": "})
    EXPECT_THAT(m, HasSubstr(key));
  EXPECT_THAT(m, HasSubstr("\"depth\": null"));  // the tiny log has no depth/
  EXPECT_THAT(slurp(out / "summary.txt"), HasSubstr("depth           n/a (the log has no depth/)"));
  EXPECT_EQ(load_gaussian_ply((out / "map.ply").string()).size() > 0, true);
  // The CSV has the Gaussian count over time.
  EXPECT_THAT(slurp(out / "train_log.csv"), HasSubstr("iteration,seconds,loss,psnr,num_gaussians\n10,"));

  // odgs render of the map through an ERP and a pinhole camera.
  const RunResult e = run("render --map " + (out / "map.ply").string() + " --pose 0 0 0 0 0 0 1 --erp 32 --out " +
                          (out / "erp.png").string());
  EXPECT_EQ(e.rc, 0) << e.output;
  EXPECT_TRUE(fs::exists(out / "erp.png"));
  const RunResult p = run("render --map " + (out / "map.ply").string() + " --pose 0 0 0 0 0 0 1 --pinhole 10 10 8 6 16 12 --out " +
                          (out / "pin.png").string());
  EXPECT_EQ(p.rc, 0) << p.output;
  const RunResult both = run("render --map " + (out / "map.ply").string() + " --pose 0 0 0 0 0 0 1 --erp 32 --pinhole 10 10 8 6 16 12 --out x.png");
  EXPECT_EQ(both.rc, 1);
  EXPECT_THAT(both.output, HasSubstr("exactly one of --erp"));
}

// A log with ray-cast depth: metrics.json carries the held-out depth figures (both
// statistics, median the navigation one) and the summary prints them.
TEST(TrainCommand, MetricsCarryTheHeldOutDepthWhenTheLogHasDepth) {
  const fs::path log = test_root() / "log_depth";
  odgs::synth::SynthOptions so = tiny_options();
  so.depth = true;
  so.persp_every = 0;
  odgs::synth::write_synth_log(log.string(), so);
  const fs::path out = test_root() / "cli_depth";
  const RunResult r = run("train --log " + log.string() + " --out " + out.string() + " --init " + tiny_cloud_ply() +
                          " --iterations 40 --threads 2 --no-images");
  ASSERT_EQ(r.rc, 0) << r.output;
  const std::string m = slurp(out / "metrics.json");
  EXPECT_THAT(m, HasSubstr("\"statistic\": \"median\""));
  EXPECT_THAT(m, HasSubstr("\"by_statistic\": "));
  EXPECT_THAT(m, ::testing::ContainsRegex("\"median_rel_error\": [0-9]"));  // a number, not null
  EXPECT_THAT(m, HasSubstr("\"frames\": 3,"));  // frames 0, 8, 16
  EXPECT_THAT(r.output, HasSubstr("(median depth; expected depth "));
}

// Gaussian counts of train_log.csv (its last column).
std::vector<long long> csv_counts(const fs::path& csv) {
  std::vector<long long> n;
  std::istringstream in(slurp(csv));
  std::string line;
  std::getline(in, line);
  while (std::getline(in, line)) n.push_back(std::stoll(line.substr(line.rfind(',') + 1)));
  return n;
}

// --downscale trains and evaluates at the reduced size; --schedule-iterations keeps the
// standard 3DGS schedule (densification from iteration 500) for a short run, where the
// default compresses the schedule into the run.
TEST(TrainCommand, DownscaleAndScheduleIterations) {
  const fs::path a = test_root() / "cli_sched_std", b = test_root() / "cli_sched_compressed";
  const std::string common = "train --log " + tiny_log() + " --init " + tiny_cloud_ply() +
                             " --iterations 150 --threads 2 --no-images --quiet --downscale 2";
  const RunResult ra = run(common + " --out " + a.string() + " --schedule-iterations 30000");
  ASSERT_EQ(ra.rc, 0) << ra.output;
  const RunResult rb = run(common + " --out " + b.string());
  ASSERT_EQ(rb.rc, 0) << rb.output;
  const std::string m = slurp(a / "metrics.json");
  EXPECT_THAT(m, HasSubstr("\"resolution\": [32, 16]"));
  EXPECT_THAT(m, HasSubstr("\"downscale\": 2,"));
  EXPECT_THAT(m, HasSubstr("\"loss\": 0."));
  const auto na = csv_counts(a / "train_log.csv"), nb = csv_counts(b / "train_log.csv");
  ASSERT_FALSE(na.empty());
  ASSERT_FALSE(nb.empty());
  for (long long n : na) EXPECT_EQ(n, na.front()) << "densified before iteration 500 of a 30000-iteration schedule";
  EXPECT_NE(nb.back(), nb.front()) << "the compressed schedule should have densified or pruned";
  const RunResult bad = run("train --log " + tiny_log() + " --out " + (test_root() / "cli_ds_bad").string() +
                            " --iterations 5 --downscale 3");
  EXPECT_EQ(bad.rc, 1);
  EXPECT_THAT(bad.output, HasSubstr("not divisible by --downscale 3"));
}

TEST(TrainCommand, BudgetSecondsIsRespected) {
  const fs::path out = test_root() / "cli_budget";
  const auto t0 = std::chrono::steady_clock::now();
  const RunResult r = run("train --log " + tiny_log() + " --out " + out.string() + " --init " + tiny_cloud_ply() +
                          " --budget-seconds 2 --threads 2 --no-images --quiet");
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  ASSERT_EQ(r.rc, 0) << r.output;
  const std::string m = slurp(out / "metrics.json");
  const auto pos = m.find("\"train_seconds\": ");
  ASSERT_NE(pos, std::string::npos);
  const double secs = std::stod(m.substr(pos + 17));
  EXPECT_GE(secs, 2.0);
  EXPECT_LT(secs, 3.0);  // stops within one iteration of the budget
  EXPECT_LT(wall, 20.0);
  EXPECT_FALSE(fs::exists(out / "test"));  // --no-images
}

TEST(TrainCommand, BadInputsGiveClearErrors) {
  const fs::path dir = test_root();
  const std::string log = tiny_log();
  auto expect_error = [](const RunResult& r, const std::string& text) {
    EXPECT_EQ(r.rc, 1) << r.output;  // input errors exit 1 (internal errors 3)
    EXPECT_THAT(r.output, HasSubstr(text));
  };
  expect_error(run("train --log " + log + " --out " + (dir / "e1").string() + " --iterations 5 --budget-seconds 3"),
               "not both");
  expect_error(run("train --log " + log + " --out " + (dir / "e2").string() + " --init " + (dir / "nope.ply").string()),
               "cannot open PLY file");
  std::ofstream(dir / "empty.ply") << "ply\nformat ascii 1.0\nelement vertex 0\nproperty float x\nproperty float y\n"
                                      "property float z\nend_header\n";
  expect_error(run("train --log " + log + " --out " + (dir / "e3").string() + " --init " + (dir / "empty.ply").string()),
               "empty point cloud");
  std::ofstream(dir / "garbage.ply") << "not a ply\n";
  expect_error(run("train --log " + log + " --out " + (dir / "e4").string() + " --init " + (dir / "garbage.ply").string()),
               "not a PLY file");
  expect_error(run("train --log " + log + " --out " + (dir / "e5").string() + " --camera-model fisheye"),
               "not one of: erp, cubemap");
  // A log where some frames lack poses.
  const fs::path partial = dir / "partial_log";
  fs::create_directories(partial);
  fs::copy(fs::path(log) / "images", partial / "images");
  {
    std::ifstream in(fs::path(log) / "gt.txt");
    std::ofstream o(partial / "gt.txt");
    std::string line;
    int k = 0;
    while (std::getline(in, line))
      if (k++ != 3) o << line << "\n";  // drop one row
  }
  expect_error(run("train --log " + partial.string() + " --out " + (dir / "e6").string()), "have no pose");
  // Unknown config keys name the file and key.
  std::ofstream(dir / "bad.yaml") << "train:\n  typo_key: 1\n";
  expect_error(run("train --log " + log + " --out " + (dir / "e7").string() + " --config " + (dir / "bad.yaml").string()),
               "typo_key");
  expect_error(run("train --log " + log + " --out " + (dir / "e8").string() + " --backend gpu"), "not available (valid: auto");
  // The CUDA backend where it cannot run (not built, or no device): its reason, before any work.
  const std::string why = cuda_unavailable_reason();
  if (!why.empty()) {
    expect_error(run("train --log " + log + " --out " + (dir / "e9").string() + " --backend cuda"), why);
    EXPECT_FALSE(fs::exists(dir / "e9" / "metrics.json"));
  }
}

TEST(TrainCommand, SigintSavesACheckpoint) {
  const fs::path out = test_root() / "cli_sigint";
  const std::string cmd = odgs_binary() + " train --log " + tiny_log() + " --out " + out.string() + " --init " +
                          tiny_cloud_ply() + " --iterations 100000 --threads 2 --quiet > " +
                          (test_root() / "sigint.txt").string() + " 2>&1 & pid=$!; sleep 2; kill -INT $pid; "
                          // A run that ignores the signal is killed after 10 s (exit 137), not waited for.
                          "for i in $(seq 100); do kill -0 $pid 2>/dev/null || break; sleep 0.1; done; "
                          "kill -KILL $pid 2>/dev/null; wait $pid; echo $?";
  FILE* p = popen(cmd.c_str(), "r");
  ASSERT_NE(p, nullptr);
  char buf[64] = {0};
  const std::size_t n = fread(buf, 1, sizeof(buf) - 1, p);
  pclose(p);
  // 130 alone is what an unhandled SIGINT gives too: the checkpoint must hold the run.
  EXPECT_EQ(std::string(buf, n), "130\n") << slurp(test_root() / "sigint.txt");
  const std::string said = slurp(test_root() / "sigint.txt");
  EXPECT_THAT(said, HasSubstr("checkpoint saved"));
  ASSERT_TRUE(fs::exists(out / "checkpoint.json")) << said;
  EXPECT_FALSE(fs::exists(out / "metrics.json"));
  const std::string cp = slurp(out / "checkpoint.json");
  EXPECT_THAT(cp, HasSubstr("\"interrupted\": true"));
  auto number = [&](const std::string& key) {
    const auto at = cp.find("\"" + key + "\": ");
    return at == std::string::npos ? -1.0 : std::stod(cp.substr(at + key.size() + 4));
  };
  const GaussianModel saved = load_gaussian_ply((out / "map.ply").string());
  EXPECT_EQ(number("num_gaussians"), static_cast<double>(saved.size()));
  const double iterations = number("iterations");
  EXPECT_GE(iterations, 10) << "2 s of training on a 64-px log (hundreds here; 49 under ThreadSanitizer)";
  EXPECT_THAT(said, HasSubstr("interrupted at iteration " + std::to_string(static_cast<long long>(iterations))));
  // The checkpoint is the trained map, not the initial cloud: resumed with --init it
  // evaluates far above the cloud it started from, and training continues from it.
  const fs::path from_cloud = test_root() / "cli_sigint_cloud", from_checkpoint = test_root() / "cli_sigint_resumed";
  const RunResult a = run("train --log " + tiny_log() + " --init " + tiny_cloud_ply() + " --eval-only --no-images --quiet --out " +
                          from_cloud.string());
  ASSERT_EQ(a.rc, 0) << a.output;
  const RunResult b = run("train --log " + tiny_log() + " --init " + (out / "map.ply").string() +
                          " --iterations 20 --threads 2 --no-images --quiet --out " + from_checkpoint.string());
  ASSERT_EQ(b.rc, 0) << b.output;
  auto psnr_of = [](const fs::path& metrics) {
    const std::string m = slurp(metrics);
    const auto at = m.find("\"psnr\": ");
    return at == std::string::npos ? -1.0 : std::stod(m.substr(at + 8));
  };
  EXPECT_GT(psnr_of(from_checkpoint / "metrics.json"), psnr_of(from_cloud / "metrics.json") + 3.0);
  EXPECT_EQ(csv_counts(from_checkpoint / "train_log.csv").front(), static_cast<long long>(saved.size()))
      << "the resumed run does not start from the checkpoint's Gaussians";
}

// Depth distortion (loss.distortion_weight): the term is reported, and the same 200
// iterations end with rays that blend a narrower spread of depths.
TEST(TrainTrainer, DepthDistortionNarrowsTheDepthsEachRayBlends) {
  const Dataset ds = load_dataset(tiny_log(), DatasetOptions{});
  auto train = [&](float weight) {
    TrainerOptions o = fast_options(200);
    o.loss.distortion_weight = weight;
    const std::unique_ptr<Trainer> owned = tiny_trainer(ds, o, 200);
    Trainer& trainer = *owned;
    double term = 0, rel_var_last = 0;
    for (int i = 0; i < 200; ++i) {
      const StepResult r = trainer.step();
      term += r.distortion_loss;
      if (i >= 180) rel_var_last += r.distortion_rel_var / 20;
    }
    const EvalResult e = trainer.evaluate(ds.test, ds.mode, ds.face_size);
    std::printf("  distortion_weight %.1f: mean relative depth variance (last 20 steps) %.2e, held-out PSNR %.2f dB\n",
                weight, rel_var_last, e.psnr);
    return std::make_tuple(term, rel_var_last, e.psnr);
  };
  const auto [term0, var0, psnr0] = train(0.0f);
  const auto [term1, var1, psnr1] = train(2.0f);
  EXPECT_EQ(term0, 0.0);
  EXPECT_EQ(var0, 0.0);  // not computed without the term
  EXPECT_GT(term1, 0.0);
  EXPECT_GT(var1, 0.0);
  EXPECT_GT(psnr1, psnr0 - 1.0);
  // Against the variance the weight-0 model ends with (measured on its own renders).
  TrainerOptions o = fast_options(200);
  o.loss.distortion_weight = 1e-9f;  // computes the statistic, changes nothing measurable
  const std::unique_ptr<Trainer> ref = tiny_trainer(ds, o, 200);
  double var_ref = 0;
  for (int i = 0; i < 200; ++i) {
    const StepResult r = ref->step();
    if (i >= 180) var_ref += r.distortion_rel_var / 20;
  }
  std::printf("  weight 0 (statistic only): %.2e\n", var_ref);
  EXPECT_LT(var1, 0.7 * var_ref);
}
