// Per-view exposure (splat/exposure.h): the gain's gradient, its fit against the map, and the incremental mapper recovering the gains of a room
// filmed with a changing exposure (and keeping them across a checkpoint).
#include <gtest/gtest.h>

#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <random>

#include "odgs/splat/dataset.h"
#include "odgs/splat/exposure.h"
#include "odgs/splat/loss.h"
#include "odgs/splat/map_checkpoint.h"
#include "odgs/splat/mapper.h"
#include "odgs/splat/init.h"
#include "odgs/splat/metrics.h"
#include "odgs/splat/ply.h"
#include "odgs/synth/synth.h"
#include "mapper_room.h"
#include "shell_scene.h"

namespace odgs::splat {
namespace {

std::vector<float> random_image(std::size_t pixels, std::uint64_t seed, float lo = 0.05f, float hi = 0.9f) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<float> u(lo, hi);
  std::vector<float> v(pixels * 3);
  for (float& x : v) x = u(rng);
  return v;
}

Exposure exposure_of(float g0, float g1, float g2) {
  Exposure e;
  e.log_gain = {std::log(g0), std::log(g1), std::log(g2)};
  return e;
}

// L1 + SSIM loss of exposure(render) against target: the trainer's loss through the exposure.
double loss_through(const Exposure& e, const std::vector<float>& render, const std::vector<float>& target, int W, int H) {
  std::vector<float> out(render.size());
  apply_exposure(e, render.data(), render.size() / 3, out.data());
  LossOptions lo;
  return photometric_loss(out.data(), target.data(), W, H, nullptr, lo, nullptr).loss;
}

TEST(Exposure, BackwardMatchesFiniteDifferencesOfTheTrainingLoss) {
  constexpr int W = 24, H = 12;
  const std::size_t n = W * H;
  std::vector<float> render = random_image(n, 1);
  const Exposure e = exposure_of(1.2f, 0.8f, 1.05f);
  std::vector<float> out(render.size()), grad(render.size());
  apply_exposure(e, render.data(), n, out.data());
  // The target 0.1..0.3 below the exposed render everywhere: no kink of the L1 within the steps.
  std::vector<float> target = random_image(n, 2, 0.1f, 0.3f);
  for (std::size_t i = 0; i < target.size(); ++i) target[i] = out[i] - target[i];
  LossOptions lo;
  photometric_loss(out.data(), target.data(), W, H, nullptr, lo, grad.data());
  exposure_backward(e, n, grad.data());
  for (std::size_t i = 5; i < render.size(); i += 97) {
    const float h = 1e-3f, x = render[i];
    render[i] = x + h;
    const double lp = loss_through(e, render, target, W, H);
    render[i] = x - h;
    const double lm = loss_through(e, render, target, W, H);
    render[i] = x;
    const double fd = (lp - lm) / (2 * h);
    EXPECT_NEAR(grad[i], fd, 2e-3 * std::abs(fd) + 1e-6) << "element " << i;
  }
}

TEST(Exposure, FitRecoversTheGainsWhereTheMapIsOpaqueAndIgnoresRenderNoise) {
  const std::size_t n = 20000;
  const std::vector<float> render = random_image(n, 3);
  std::vector<float> alpha(n, 1.0f);
  const Exposure truth = exposure_of(0.7f, 1.3f, 0.95f);
  std::vector<float> target(render.size());
  apply_exposure(truth, render.data(), n, target.data());
  // Transparent pixels show the background, not the scene: their target is unrelated.
  for (std::size_t i = 0; i < n; i += 4) {
    alpha[i] = 0.3f;
    for (int c = 0; c < 3; ++c) target[3 * i + c] = 0.02f;
  }
  const auto fit = fit_exposure(render.data(), alpha.data(), target.data(), n, 0.95f, n / 20);
  ASSERT_TRUE(fit.has_value());
  for (int c = 0; c < 3; ++c) EXPECT_NEAR(fit->gain()[c], truth.gain()[c], 1e-4) << c;
  // With the transparent pixels included the fit is wrong: the alpha gate is what makes it right.
  const auto all = fit_exposure(render.data(), alpha.data(), target.data(), n, 0.0f, n / 20);
  ASSERT_TRUE(all.has_value());
  EXPECT_GT(std::abs(all->gain()[0] - truth.gain()[0]), 0.05);
  // A map still being fitted renders with an error of its own (here +-0.15 around the scene):
  // the gain stays within 1 % (a least-squares slope would fall to ~0.7 of it).
  std::vector<float> noisy = render;
  std::mt19937_64 rng(4);
  std::uniform_real_distribution<float> u(-0.15f, 0.15f);
  for (float& x : noisy) x += u(rng);
  const auto robust = fit_exposure(noisy.data(), alpha.data(), target.data(), n, 0.95f, n / 20);
  ASSERT_TRUE(robust.has_value());
  for (int c = 0; c < 3; ++c) EXPECT_NEAR(robust->gain()[c] / truth.gain()[c], 1.0, 0.01) << c;
  // Pixels the sensor clipped (a channel at 255) say only that the radiance was at least
  // that: they are left out, so clipping a bright frame does not pull its gain low.
  std::vector<float> clipped = target;
  for (float& y : clipped) y = std::min(y, 1.0f);
  const auto fit_clipped = fit_exposure(render.data(), alpha.data(), clipped.data(), n, 0.95f, n / 20);
  ASSERT_TRUE(fit_clipped.has_value());
  double sx = 0, sy = 0;  // the green channel's plain ratio of means over the opaque pixels
  for (std::size_t i = 0; i < n; ++i)
    if (alpha[i] >= 0.95f) sx += render[3 * i + 1], sy += clipped[3 * i + 1];
  EXPECT_LT(sy / sx, truth.gain()[1] - 0.02);  // what clipping does to a plain ratio (gain 1.3, renders up to 0.9)
  for (int c = 0; c < 3; ++c) EXPECT_NEAR(fit_clipped->gain()[c], truth.gain()[c], 1e-4) << c;
  // Too few opaque pixels, or a black render: no fit.
  EXPECT_FALSE(fit_exposure(render.data(), alpha.data(), target.data(), n, 0.95f, n).has_value());
  const std::vector<float> black(render.size(), 0.0f);
  EXPECT_FALSE(fit_exposure(black.data(), alpha.data(), target.data(), n, 0.95f, 10).has_value());
  // remove_exposure undoes apply_exposure.
  std::vector<float> exposed(render.size()), back(render.size());
  apply_exposure(truth, render.data(), n, exposed.data());
  remove_exposure(truth, exposed.data(), n, back.data());
  for (std::size_t i = 0; i < render.size(); i += 11) EXPECT_NEAR(back[i], render[i], 1e-6);
}

// The trainer fits a view through its exposure: a frame that is the map's render at gains
// (0.5, 0.8, 1.3) is explained exactly with them and not without; fit_exposure finds them
// before the loss, relative to the gauge (the views' mean fit).
TEST(Exposure, TheTrainerFitsAViewThroughItsExposure) {
  TrainerOptions to;
  to.render.threads = 2;
  auto tr = testing::shell_trainer(to, 400, 0.9f, [](const Eigen::Vector3f& d) {
    return Eigen::Vector3f(0.3f + 0.3f * d.x() * d.x(), 0.5f, 0.2f + 0.4f * d.y() * d.y());
  });
  View v = testing::shell_view(*tr, "v.png");
  const Exposure camera = exposure_of(0.5f, 0.8f, 1.3f);
  apply_exposure(camera, v.rgb.data(), v.rgb.size() / 3, v.rgb.data());
  tr->add_view(v);
  FitPlan frozen{0.0f, false};  // (rates are Adam's: one step moves the model, so compare first steps)
  const StepResult plain = tr->fit_view(0, frozen);
  EXPECT_LT(plain.psnr, 25.0);
  auto exact = testing::shell_trainer(to, 400, 0.9f, [](const Eigen::Vector3f& d) {
    return Eigen::Vector3f(0.3f + 0.3f * d.x() * d.x(), 0.5f, 0.2f + 0.4f * d.y() * d.y());
  });
  exact->add_view(v);
  exact->set_view_exposure(0, camera);
  EXPECT_GT(exact->fit_view(0, frozen).psnr, 60.0);
  // Fitted before the loss, relative to a reference of gain 2 in red.
  auto fitted = testing::shell_trainer(to, 400, 0.9f, [](const Eigen::Vector3f& d) {
    return Eigen::Vector3f(0.3f + 0.3f * d.x() * d.x(), 0.5f, 0.2f + 0.4f * d.y() * d.y());
  });
  fitted->add_view(v);
  View other = v;
  other.name = "other.png";
  fitted->add_view(other);
  fitted->set_view_exposure_fit(1, exposure_of(2.0f, 1.0f, 1.0f));  // the gauge before view 0's fit
  EXPECT_TRUE(fitted->views()[1].exposure.identity());               // alone in the gauge
  FitPlan plan = frozen;
  plan.fit_exposure = true;
  plan.exposure_min_alpha = 0.5f;
  const StepResult r = fitted->fit_view(0, plan);
  ASSERT_TRUE(r.exposure_fitted);
  for (int c = 0; c < 3; ++c) EXPECT_NEAR(r.exposure_fit.gain()[c], camera.gain()[c], 2e-3 * camera.gain()[c]) << c;
  // The step's loss went through the fit relative to the gauge before it: (0.25, 0.8, 1.3).
  auto quarter = testing::shell_trainer(to, 400, 0.9f, [](const Eigen::Vector3f& d) {
    return Eigen::Vector3f(0.3f + 0.3f * d.x() * d.x(), 0.5f, 0.2f + 0.4f * d.y() * d.y());
  });
  quarter->add_view(v);
  quarter->set_view_exposure(0, exposure_of(0.25f, 0.8f, 1.3f));
  EXPECT_NEAR(r.loss, quarter->fit_view(0, frozen).loss, 1e-3 * r.loss);
  // After the step both views are regauged: each its fit over the two fits' geometric mean.
  ASSERT_TRUE(fitted->views()[0].exposure_fit.has_value());
  EXPECT_NEAR(fitted->views()[0].exposure.gain()[0], std::sqrt(0.5f / 2.0f), 1e-3f);
  EXPECT_NEAR(fitted->views()[0].exposure.gain()[2], std::sqrt(1.3f), 3e-3f);
  EXPECT_NEAR(fitted->views()[1].exposure.gain()[0], std::sqrt(2.0f / 0.5f), 4e-3f);
  EXPECT_NEAR(fitted->mean_exposure_fit().gain()[0], 1.0f, 1e-6f);
  // A proximal step (ExposureOptions::fit_step 0.5): halfway in log gain from the view's
  // previous fit (here the identity) to the new one.
  auto half = testing::shell_trainer(to, 400, 0.9f, [](const Eigen::Vector3f& d) {
    return Eigen::Vector3f(0.3f + 0.3f * d.x() * d.x(), 0.5f, 0.2f + 0.4f * d.y() * d.y());
  });
  half->add_view(v);
  half->set_view_exposure_fit(0, Exposure{});
  FitPlan half_plan = plan;
  half_plan.exposure_fit_step = 0.5f;
  const StepResult h = half->fit_view(0, half_plan);
  for (int c = 0; c < 3; ++c) EXPECT_NEAR(h.exposure_fit.log_gain[c], 0.5f * camera.log_gain[c], 2e-3f) << c;
  // Removing a fitted view regauges the others: view 0 alone is its own mean.
  fitted->remove_view(1);
  EXPECT_TRUE(fitted->views()[0].exposure.identity());
  // The evaluation renders through the view's exposure too.
  std::vector<View> eval_views{exact->views()[0]};
  EXPECT_GT(exact->evaluate(eval_views, CameraMode::kErp, 0).psnr, 50.0);
}

// step() fits no gains before ExposureOptions::start_iteration (scaled to the schedule).
TEST(Exposure, StepFitsNoGainsBeforeTheStartIteration) {
  TrainerOptions to;
  to.render.threads = 2;
  to.exposure.optimise = true;
  to.exposure.min_alpha = 0.5f;
  to.exposure.start_iteration = 300;
  to.reference_iterations = 1000;
  auto tr = testing::shell_trainer(to, 400, 0.9f);
  View v = testing::shell_view(*tr, "v.png");
  apply_exposure(exposure_of(0.5f, 0.8f, 1.3f), v.rgb.data(), v.rgb.size() / 3, v.rgb.data());
  tr->add_view(v);
  tr->set_schedule_length(10);  // start at iteration 3
  EXPECT_FALSE(tr->step().exposure_fitted);
  EXPECT_FALSE(tr->step().exposure_fitted);
  EXPECT_FALSE(tr->views()[0].exposure_fit.has_value());
  EXPECT_TRUE(tr->step().exposure_fitted);
  EXPECT_TRUE(tr->views()[0].exposure_fit.has_value());
}

// --- The incremental mapper on the procedural room filmed with a changing exposure ----------

constexpr int kW = 128;
constexpr int kFrames = 8;

const testing::MapperRoom& room() { return testing::mapper_room(kW, kFrames); }

// The camera's response of frame k: frame 0 at the identity, the others between
// 0.7 and 1.25 with a colour cast, as auto exposure and white balance make them.
Exposure camera_response(int k) {
  if (k == 0) return {};
  const float g = 0.7f + 0.55f * static_cast<float>((k * 5) % kFrames) / (kFrames - 1);
  return exposure_of(g, g * 1.05f, g * 0.93f);
}

// Frame k as the camera saw it (fixed_exposure: all at frame 0's exposure).
MapperFrame exposed_frame(int k, bool keyframe, bool fixed_exposure = false) {
  MapperFrame f = testing::mapper_room_frame(room(), kW, k, keyframe);
  const Exposure response = fixed_exposure ? Exposure{} : camera_response(k);
  apply_exposure(response, f.rgb.data(), f.rgb.size() / 3, f.rgb.data());
  for (float& x : f.rgb) x = std::clamp(x, 0.0f, 1.0f);  // the sensor clips
  // The points' colours come from the keyframe's image, in its exposure.
  for (Eigen::Vector3f& c : f.points_rgb) apply_exposure(response, c.data(), 1, c.data());
  return f;
}

TrainerOptions trainer_options() {
  TrainerOptions o;
  o.render.threads = 2;
  return o;
}

MapperOptions mapper_options(bool exposure) {
  MapperOptions mo;
  mo.optimise_exposure = exposure;
  mo.optimise_poses = false;  // exact poses: the test is about colours
  return mo;
}

// Maps frames 0-6 of the room (keyframes 0, 2, 4, 6; the odd frames as plain views), 500 steps.
std::unique_ptr<IncrementalMapper> map_room(bool exposure, bool fixed_exposure = false) {
  auto m = std::make_unique<IncrementalMapper>(mapper_options(exposure), trainer_options(), make_rasterizer("cpu"));
  for (int k = 0; k < kFrames - 1; ++k) {
    m->add_frame(exposed_frame(k, k % 2 == 0, fixed_exposure));
    m->optimise(40);
  }
  m->optimise(220);
  return m;
}

// A view's expected gain: its camera response over the responses' geometric mean over the
// map's views (the gauge: the map's colours are the views' mean exposure).
Exposure expected_gain(const IncrementalMapper& m, int frame) {
  Exposure mean;
  for (std::size_t i = 0; i < m.num_views(); ++i)
    for (int c = 0; c < 3; ++c)
      mean.log_gain[c] += camera_response(static_cast<int>(m.view_state(i).frame_index)).log_gain[c] / m.num_views();
  return camera_response(frame).relative_to(mean);
}

// --- `odgs train`'s Trainer: step() with TrainerOptions::exposure --------------------------

// Frame k of the room as a training / held-out view.
View room_view(int k) {
  MapperFrame f = exposed_frame(k, false);
  View v;
  v.name = f.name;
  v.camera = f.camera;
  v.T_wc = f.T_wc;
  v.rgb = std::move(f.rgb);
  v.frame = k;
  return v;
}

// Frames 0-6 of the room trained 400 steps by step() from points on its surfaces; frame 7 held out.
std::unique_ptr<Trainer> train_room(bool exposure) {
  TrainerOptions o = trainer_options();
  o.exposure.optimise = exposure;
  auto tr = std::make_unique<Trainer>(o, make_rasterizer("cpu"));
  for (int k = 0; k < kFrames - 1; ++k) tr->add_view(room_view(k));
  std::vector<Eigen::Vector3d> points;
  PointCloud cloud;
  room().scene->sample_surface(12000, 5, &points, &cloud.rgb);  // a dense cloud: the test is about colours
  for (const Eigen::Vector3d& p : points) cloud.xyz.push_back(p.cast<float>());
  InitOptions io;
  io.initial_opacity = 0.5f;
  tr->set_model(init_from_points(cloud, io));
  tr->set_schedule_length(400);
  for (int i = 0; i < 400; ++i) tr->step();
  return tr;
}

TEST(Exposure, TrainerStepRecoversEveryViewsGainAndFitsHeldOutFrames) {
  const auto with = train_room(true);
  Exposure mean;  // the responses' geometric mean over the training views: the gauge's truth
  for (int k = 0; k < kFrames - 1; ++k)
    for (int c = 0; c < 3; ++c) mean.log_gain[c] += camera_response(k).log_gain[c] / (kFrames - 1);
  double worst = 0;
  for (const View& v : with->views()) {
    ASSERT_TRUE(v.exposure_fit.has_value()) << v.name;
    const std::array<float, 3> g = v.exposure.gain(), t = camera_response(v.frame).relative_to(mean).gain();
    for (int c = 0; c < 3; ++c) worst = std::max(worst, std::abs(g[c] / t[c] - 1.0));
  }
  EXPECT_LT(worst, 0.03) << "a view's gain against its camera response over their mean";
  for (const float g : with->mean_exposure_fit().gain()) EXPECT_NEAR(g, 1.0, 0.03);
  // The held-out frame, filmed 1.3x brighter than its response, gets its exposure fitted at
  // its pose; a perspective view takes its frame's: the held-out one's, or a training view's.
  View bright = room_view(kFrames - 1);
  apply_exposure(exposure_of(1.3f, 1.3f, 1.3f), bright.rgb.data(), bright.rgb.size() / 3, bright.rgb.data());
  for (float& x : bright.rgb) x = std::min(x, 1.0f);
  std::vector<View> test{bright};
  std::vector<View> persp(3);
  for (View& p : persp) p.camera = std::make_shared<Pinhole>(40, 40, 32, 24, 64, 48);
  persp[0].frame = kFrames - 1, persp[1].frame = 2, persp[2].frame = -1;
  with->fit_evaluation_exposures(&test, &persp);
  const std::array<float, 3> t = camera_response(kFrames - 1).relative_to(mean).gain();
  // (measured 0.964-0.966: a view the 17-dB map of seven views has not seen)
  for (int c = 0; c < 3; ++c) EXPECT_NEAR(test[0].exposure.gain()[c] / (1.3f * t[c]), 1.0, 0.05) << c;
  EXPECT_EQ(persp[0].exposure.log_gain, test[0].exposure.log_gain);
  EXPECT_EQ(persp[1].exposure.log_gain, with->views()[2].exposure.log_gain);
  EXPECT_TRUE(persp[2].exposure.identity());
  // One map cannot show the room at seven exposures; through the views' gains it can, and
  // the held-out frame scores through its fitted gain.
  const auto without = train_room(false);
  const double p_with = with->evaluate(with->views(), CameraMode::kErp, 0).psnr;
  const double p_without = without->evaluate(without->views(), CameraMode::kErp, 0).psnr;
  EXPECT_GT(p_with, p_without + 0.8) << "with " << p_with << " dB, without " << p_without;
  const double held_fitted = with->evaluate(test, CameraMode::kErp, 0).psnr;
  const double held_identity = with->evaluate({bright}, CameraMode::kErp, 0).psnr;
  EXPECT_GT(held_fitted, held_identity + 0.5) << "held out: fitted " << held_fitted << " dB, identity " << held_identity;
}

TEST(IncrementalMapperExposure, RecoversEachViewsGainAndFitsTheMapInOneRadiometry) {
  const auto with = map_room(true);
  const auto without = map_room(false);
  double worst = 0;
  for (std::size_t i = 0; i < with->num_views(); ++i) {
    const View& v = with->trainer().views()[i];
    EXPECT_TRUE(v.exposure_fit.has_value()) << i;
    const std::array<float, 3> g = v.exposure.gain(), t = expected_gain(*with, static_cast<int>(with->view_state(i).frame_index)).gain();
    for (int c = 0; c < 3; ++c) worst = std::max(worst, std::abs(g[c] / t[c] - 1.0));
  }
  EXPECT_LT(worst, 0.03) << "a view's gain against its camera response over their mean";
  // Every view's gain is its latest fit over the current mean (not over the mean at its fit).
  const Exposure mean = with->trainer().mean_exposure_fit();
  for (const View& v : with->trainer().views())
    for (int c = 0; c < 3; ++c) EXPECT_FLOAT_EQ(v.exposure.log_gain[c], v.exposure_fit->relative_to(mean).log_gain[c]);
  // The map's colours are the frames' mean exposure: the views' fits against the map average
  // to 1 (a gauge of one view let the map drift 20 % brighter than every frame on oa-roam-A).
  for (const float g : with->trainer().mean_exposure_fit().gain()) EXPECT_NEAR(g, 1.0, 0.03);
  // Without per-view exposures one map cannot show the room at seven exposures; with them it
  // is as good as the map of the room filmed at one exposure.
  const auto fixed = map_room(true, true);
  const auto psnr_of = [](IncrementalMapper& m) { return m.trainer().evaluate(m.trainer().views(), CameraMode::kErp, 0).psnr; };
  const double p_with = psnr_of(*with), p_without = psnr_of(*without), p_fixed = psnr_of(*fixed);
  EXPECT_GT(p_with, p_without + 0.8) << "with " << p_with << " dB, without " << p_without;
  EXPECT_GT(p_with, p_fixed - 0.3) << "with " << p_with << " dB, one exposure " << p_fixed;
  for (const View& v : fixed->trainer().views())  // ... whose gains stay at 1
    for (const float g : v.exposure.gain()) EXPECT_NEAR(g, 1.0, 0.02) << v.name;
  for (const float g : fixed->trainer().mean_exposure_fit().gain()) EXPECT_NEAR(g, 1.0, 0.03);
  // The gauge: brightened by 1.25 (a common scale of the map that the views' gains could
  // absorb), the map is pulled back to the frames' mean exposure, because a view's gain is its
  // fit over the views' mean fit.
  GaussianModel& model = fixed->trainer().mutable_model();
  for (std::size_t i = 0; i < model.size(); ++i) {
    float* sh = &model.sh[i * kShFloats];
    for (int c = 0; c < 3; ++c) sh[c] = rgb_to_sh_dc(1.25f * sh_dc_to_rgb(sh[c]));
    for (int k = 3; k < kShFloats; ++k) sh[k] *= 1.25f;
  }
  fixed->optimise(150);
  for (const float g : fixed->trainer().mean_exposure_fit().gain()) EXPECT_GT(g, 0.95);
  // A frame it has not seen (the last, at gain ~1.25): its exposure is fitted with its pose.
  const MapperFrame held_out = exposed_frame(kFrames - 1, false);
  Exposure fitted;
  PoseRefineOptions pro;
  pro.iterations = 5;
  with->refine_pose(*held_out.camera, held_out.rgb, held_out.T_wc, pro, nullptr, &fitted);
  const std::array<float, 3> t = expected_gain(*with, kFrames - 1).gain();
  for (int c = 0; c < 3; ++c) EXPECT_NEAR(fitted.gain()[c] / t[c], 1.0, 0.02) << c;
  // Off, refine_pose leaves the exposure alone.
  Exposure untouched;
  without->refine_pose(*held_out.camera, held_out.rgb, held_out.T_wc, pro, nullptr, &untouched);
  EXPECT_TRUE(untouched.identity());
}

// Mean colour of the Gaussians from index `from` on (their SH DC).
Eigen::Vector3d mean_colour(const GaussianModel& m, std::size_t from) {
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  for (std::size_t i = from; i < m.size(); ++i)
    for (int c = 0; c < 3; ++c) sum[c] += sh_dc_to_rgb(m.sh[i * kShFloats + c]);
  return sum / static_cast<double>(std::max<std::size_t>(1, m.size() - from));
}

TEST(IncrementalMapperExposure, InsertionComparesAndColoursInTheMapsRadiometry) {
  // The same keyframe inserted into the same map, filmed at gain 1 and at gain 0.6: its
  // exposure is fitted against the map first, so the same samples are unexplained and the new
  // Gaussians get the same colours (not 0.6 of them).
  InsertStats ins[2];
  Eigen::Vector3d colour[2];
  for (int run = 0; run < 2; ++run) {
    IncrementalMapper m(mapper_options(true), trainer_options(), make_rasterizer("cpu"));
    m.add_frame(exposed_frame(0, true, true));
    m.optimise(100);
    const std::size_t before = m.model().size();
    MapperFrame k = exposed_frame(4, true, true);
    if (run == 1) {
      const Exposure dark = exposure_of(0.6f, 0.6f, 0.6f);
      apply_exposure(dark, k.rgb.data(), k.rgb.size() / 3, k.rgb.data());
      for (Eigen::Vector3f& c : k.points_rgb) apply_exposure(dark, c.data(), 1, c.data());
    }
    ins[run] = m.add_frame(k);
    colour[run] = mean_colour(m.model(), before);
    if (run == 1) {  // measured 0.57: a map fitted to frame 0 only, seen from frame 4
      EXPECT_NEAR(m.trainer().views()[1].exposure_fit->gain()[0] / m.trainer().views()[0].exposure_fit->gain()[0], 0.6, 0.06);
    }
  }
  ASSERT_GT(ins[0].added(), 20u);
  EXPECT_NEAR(static_cast<double>(ins[1].unexplained), static_cast<double>(ins[0].unexplained), 0.1 * ins[0].unexplained);
  for (int c = 0; c < 3; ++c) EXPECT_NEAR(colour[1][c] / colour[0][c], 1.0, 0.05) << c;
}

TEST(IncrementalMapperExposure, ExposuresSurviveTheCheckpointFile) {
  auto m = std::make_unique<IncrementalMapper>(mapper_options(true), trainer_options(), make_rasterizer("cpu"));
  for (int k = 0; k < 4; ++k) {
    m->add_frame(exposed_frame(k, k % 2 == 0));
    m->optimise(20);
  }
  const auto dir = std::filesystem::temp_directory_path() / ("odgs_exposure_ckpt_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  const std::string path = (dir / "c.odgs").string();
  save_checkpoint(path, m->checkpoint());
  const MapCheckpoint loaded = load_checkpoint(path);
  IncrementalMapper resumed(mapper_options(true), trainer_options(), make_rasterizer("cpu"));
  resumed.restore(loaded);
  ASSERT_EQ(resumed.num_views(), m->num_views());
  for (std::size_t i = 0; i < m->num_views(); ++i) {
    const View &a = m->trainer().views()[i], &b = resumed.trainer().views()[i];
    EXPECT_EQ(a.exposure.log_gain, b.exposure.log_gain) << i;
    ASSERT_EQ(a.exposure_fit.has_value(), b.exposure_fit.has_value()) << i;
    if (a.exposure_fit) {
      EXPECT_EQ(a.exposure_fit->log_gain, b.exposure_fit->log_gain);
    }
  }
  // ... so a resumed run continues exactly as the uninterrupted one, exposures included.
  m->add_frame(exposed_frame(4, true));
  m->optimise(20);
  resumed.add_frame(exposed_frame(4, true));
  resumed.optimise(20);
  ASSERT_EQ(resumed.model().size(), m->model().size());
  EXPECT_EQ(resumed.model().mean, m->model().mean);
  EXPECT_EQ(resumed.model().sh, m->model().sh);
  for (std::size_t i = 0; i < m->num_views(); ++i)
    EXPECT_EQ(resumed.trainer().views()[i].exposure.log_gain, m->trainer().views()[i].exposure.log_gain) << i;
  // A checkpoint of a mapper without exposures has no EXPO section; a non-finite one is refused.
  MapCheckpoint c = m->checkpoint();
  c.views[1].exposure->exposure.log_gain[0] = std::nanf("");
  EXPECT_THROW(save_checkpoint(path, c), std::invalid_argument);
  c.views[1].exposure.reset();
  EXPECT_THROW(save_checkpoint(path, c), std::invalid_argument);  // some views with, some without
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace odgs::splat
