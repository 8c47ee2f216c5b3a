// The mapping node end to end on small generated logs: deterministic output, accuracy
// thresholds, bounded memory under a fast source, metric scale, checkpoints and resume.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <filesystem>
#include <map>
#include <signal.h>
#include <mutex>
#include <sstream>
#include <sys/wait.h>
#include <unistd.h>

#include "child_role.h"
#include "json.h"
#include "map_publisher.h"
#include "node.h"
#include "odgs/capture/error.h"
#include "odgs/capture/log_io.h"
#include "odgs/capture/replay_source.h"
#include "odgs/splat/map_checkpoint.h"
#include "odgs/synth/synth.h"
#include "view_render.h"

namespace odgs::runtime {
namespace {

namespace fs = std::filesystem;

synth::SynthOptions small_log_options(const std::string& trajectory, int frames) {
  synth::SynthOptions o;
  o.width = 256;
  o.num_frames = frames;
  o.trajectory = trajectory;
  o.samples_per_axis = 1;
  o.persp_every = 8;
  o.persp_size = 32;
  o.sparse_points = 0;
  o.threads = 2;
  return o;
}

// Renders a log once per process and name.
std::string log_dir(const std::string& name, const std::string& trajectory, int frames) {
  static std::map<std::string, std::string> cache;
  auto it = cache.find(name);
  if (it != cache.end()) return it->second;
  const fs::path dir = fs::path(::testing::TempDir()) / ("odgs_node_" + name + "_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  synth::write_synth_log(dir.string(), small_log_options(trajectory, frames));
  return cache.emplace(name, dir.string()).first->second;
}

fs::path out_dir(const std::string& name) {
  const fs::path d = fs::path(::testing::TempDir()) / ("odgs_node_out_" + name + "_" + std::to_string(::getpid()));
  fs::remove_all(d);
  return d;
}

slam::TrackerOptions tracker_options() {
  slam::TrackerOptions o;
  o.features.max_features = 800;
  o.ba_iterations = 4;
  return o;
}

splat::TrainerOptions trainer_options() {
  splat::TrainerOptions o;
  o.render.threads = 2;
  return o;
}

NodeOptions node_options(const fs::path& out) {
  NodeOptions o;
  o.out_dir = out.string();
  o.iterations_per_frame = 4;
  o.iterations_per_keyframe = 12;
  o.refine_iterations = 80;
  o.quiet = true;
  o.pose_refine.iterations = 15;
  return o;
}

Json read_json(const fs::path& p) {
  std::ifstream f(p);
  return Json::parse(f);
}

std::string file_bytes(const fs::path& p) {
  std::ifstream f(p, std::ios::binary);
  std::stringstream s;
  s << f.rdbuf();
  return s.str();
}

// Equality of two files, described by size and first differing byte (not dumped) when not.
::testing::AssertionResult same_bytes(const fs::path& a, const fs::path& b) {
  const std::string x = file_bytes(a), y = file_bytes(b);
  if (x == y) return ::testing::AssertionSuccess();
  std::size_t i = 0;
  while (i < x.size() && i < y.size() && x[i] == y[i]) ++i;
  return ::testing::AssertionFailure() << a << " (" << x.size() << " bytes) and " << b << " (" << y.size()
                                       << " bytes) differ from byte " << i;
}

NodeResult run_node(const std::string& log, const NodeOptions& o, const splat::MapperOptions& m = {}) {
  ReplayOptions ro;
  ro.verbose = false;
  ro.with_depth = true;
  auto src = open_replay(log, ro);
  NodeOptions opt = o;
  opt.log_dir = log;
  MappingNode node(opt, tracker_options(), m, trainer_options(), "cpu");
  return node.run(*src, StopToken());
}

TEST(MappingNode, DeterministicEndToEndOnAGeneratedLog) {
  const std::string log = log_dir("roam", "roam", 40);
  const fs::path a = out_dir("det_a"), b = out_dir("det_b");
  ASSERT_EQ(run_node(log, node_options(a)).exit_code, 0);
  ASSERT_EQ(run_node(log, node_options(b)).exit_code, 0);
  // Same input and seed: the same map, byte for byte, and the same trajectory.
  EXPECT_TRUE(same_bytes(a / "map.ply", b / "map.ply"));
  EXPECT_TRUE(same_bytes(a / "trajectory.tum", b / "trajectory.tum"));
  const Json r = read_json(a / "report.json");
  EXPECT_EQ(r["frames"]["read"].get<int>(), 40);
  // Every frame posed (the tracker initialises within the first frames and back-fills them).
  EXPECT_GE(r["trajectory"]["associated"].get<int>(), 38);
  EXPECT_EQ(r["frames"]["posed"].get<int>(), r["trajectory"]["associated"].get<int>());
  EXPECT_LT(r["trajectory"]["ate_rmse_percent_of_path"].get<double>(), 1.0);
  EXPECT_EQ(r["held_out"]["views"].get<int>(), 5);
  // Measured 17.0 dB on this busy 256 x 128 procedural room after ~400 iterations; a map
  // that does not explain the held-out frames (wrong poses, wrong geometry) stays near the
  // ~11 dB of a mean-colour image.
  EXPECT_GT(r["held_out"]["psnr"].get<double>(), 15.0);
  EXPECT_GT(r["held_out"]["psnr"].get<double>(), r["held_out_at_frontend_poses"]["psnr"].get<double>() - 0.2);
  EXPECT_GT(r["perspective"]["views"].get<int>(), 0);
  EXPECT_GT(r["map"]["gaussians"].get<int>(), 1000);
  EXPECT_TRUE(fs::exists(a / "test" / "000000.png"));
  EXPECT_TRUE(fs::exists(a / "keyframes" / "keyframes.tum"));
  EXPECT_TRUE(fs::exists(a / "report.md"));
  EXPECT_FALSE(r["scale"]["metric"].get<bool>());
  // The checkpoint written at the end loads and holds the map.
  const splat::MapCheckpoint c = splat::load_checkpoint((a / "checkpoint.odgs").string());
  EXPECT_EQ(c.model.size(), r["map"]["gaussians"].get<std::size_t>());
}

// A camera with auto exposure (the roam log re-exposed: gains 0.74-1.35, a colour cast
// wandering with them): per-view exposures give one map in one radiometry, and the held-out
// frames and their perspective views are scored at the exposure fitted against the map.
TEST(MappingNode, PerViewExposureMapsACameraWithAutoExposure) {
  const std::string plain = log_dir("roam", "roam", 40);
  const fs::path log = out_dir("reexposed_log");
  synth::reexpose_log(plain, log.string(), 0.3, 16);
  const fs::path on = out_dir("exposure_on"), off = out_dir("exposure_off");
  splat::MapperOptions m;
  m.optimise_exposure = true;
  ASSERT_EQ(run_node(log.string(), node_options(on), m).exit_code, 0);
  ASSERT_EQ(run_node(log.string(), node_options(off)).exit_code, 0);
  const Json a = read_json(on / "report.json"), b = read_json(off / "report.json");
  EXPECT_TRUE(a["exposure"]["optimised"].get<bool>());
  EXPECT_FALSE(b["exposure"]["optimised"].get<bool>());
  // The views' gains relative to their mean span what the camera did (0.74-1.35), and the
  // map's colours are their mean exposure (the fits against it average to 1).
  EXPECT_LT(a["exposure"]["gain_range"][0].get<double>(), 0.85);
  EXPECT_GT(a["exposure"]["gain_range"][1].get<double>(), 1.15);
  for (int c = 0; c < 3; ++c) EXPECT_NEAR(a["exposure"]["mean_fit_gain"][c].get<double>(), 1.0, 0.05) << c;
  const double held_on = a["held_out"]["psnr"].get<double>(), held_off = b["held_out"]["psnr"].get<double>();
  const double persp_on = a["perspective"]["psnr"].get<double>(), persp_off = b["perspective"]["psnr"].get<double>();
  // Measured 17.19 / 15.70 dB held-out, 15.18 / 14.33 dB perspective (on / off).
  EXPECT_GT(held_on, held_off + 1.0);
  EXPECT_GT(persp_on, persp_off + 0.5);
  EXPECT_NE(file_bytes(on / "report.md").find("per-view exposure"), std::string::npos);
  EXPECT_EQ(file_bytes(off / "report.md").find("per-view exposure"), std::string::npos);
  // The checkpoint holds the exposures.
  const splat::MapCheckpoint c = splat::load_checkpoint((on / "checkpoint.odgs").string());
  ASSERT_FALSE(c.views.empty());
  EXPECT_TRUE(c.views.back().exposure.has_value());
  EXPECT_FALSE(splat::load_checkpoint((off / "checkpoint.odgs").string()).views.back().exposure.has_value());
}

// A source faster than mapping: frames of a closed circle, replayed in a loop as fast as
// they can be read, in real-time mode (tracking never waits for mapping).
class LoopingSource final : public FrameSource {
 public:
  LoopingSource(const std::string& log, int total) : log_(read_log(log)), total_(total) {}
  std::optional<Frame> next() override {
    if (n_ >= total_) return std::nullopt;
    Frame f = log_.load_frame(static_cast<std::size_t>(n_) % log_.frames.size());
    f.timestamp = 0.1 * n_;
    f.sequence = n_;
    f.name = std::to_string(n_) + ".png";
    f.ground_truth.reset();
    ++n_;
    return f;
  }
  SourceStats stats() const override {
    SourceStats s;
    s.frames = n_;
    return s;
  }
  std::string describe() const override { return "looping test source"; }

 private:
  Log360 log_;
  int total_;
  int n_ = 0;
};

TEST(MappingNode, RealTimeKeepsMemoryBoundedAndCountsDrops) {
  const std::string log = log_dir("ego", "ego", 42);  // 42 x 0.1496 rad = one full turn
  const fs::path out = out_dir("rt");
  NodeOptions o = node_options(out);
  o.realtime = true;
  o.queue_capacity = 3;
  o.refine_iterations = 0;
  o.write_images = false;
  o.hold_out_every = 0;
  splat::MapperOptions m;
  m.max_views = 12;
  LoopingSource src(log, 400);
  MappingNode node(o, tracker_options(), m, trainer_options(), "cpu");
  ASSERT_EQ(node.run(src, StopToken()).exit_code, 0);
  const Json r = read_json(out / "report.json");
  EXPECT_EQ(r["frames"]["read"].get<int>(), 400);
  // Bounded: frames beyond the capacity are dropped; keyframes and pose / scale updates
  // may stand above it, up to twice the capacity (then the oldest keyframe goes too).
  EXPECT_LE(r["drops"]["queue_max_depth"].get<int>(), 6);
  EXPECT_GT(r["drops"]["mapper_queue_drops"].get<int>(), 0);  // mapping could not keep up: frames dropped, counted
  EXPECT_LE(r["map"]["views"].get<int>(), 12 + r["frames"]["keyframes"].get<int>());
  EXPECT_LT(r["frames"]["mapped"].get<int>(), 400);
}

TEST(MappingNode, MetricScaleFromTheCameraHeight) {
  const std::string log = log_dir("ego_scale", "ego", 42);  // camera exactly 1.0 m above the floor
  const fs::path out = out_dir("scale");
  NodeOptions o = node_options(out);
  o.camera_height = 1.0;
  o.write_images = false;
  o.refine_iterations = 20;
  ASSERT_EQ(run_node(log, o).exit_code, 0);
  const Json r = read_json(out / "report.json");
  ASSERT_TRUE(r["scale"]["metric"].get<bool>()) << r["scale"]["note"];
  // The monocular map alone has an arbitrary scale (2-3 on this log); scaled from the camera
  // height it is metric to the accuracy of the floor fit, which on a 256-px log (floor points
  // a few cm high and noisy) is a few percent: measured 0.967.
  EXPECT_GT(std::abs(r["scale"]["applied_scale"].get<double>() - 1.0), 0.2);
  EXPECT_NEAR(r["trajectory"]["sim3_scale"].get<double>(), 1.0, 0.04);
}

// Median over a checkpoint's views of (range sample / the log's ray-cast range at its pixel),
// per view that carries range samples: the units each view's depth samples are in.
std::vector<double> range_sample_ratios(const splat::MapCheckpoint& c, const std::string& log) {
  const Log360 l = read_log(log);
  std::map<std::string, std::string> depth_of;
  for (const auto& f : l.frames) depth_of[f.name] = f.depth_path;
  std::vector<double> medians;
  for (const auto& v : c.views) {
    if (v.depth_points.empty()) continue;
    const cv::Mat gt = read_depth_png(depth_of.at(v.name));
    const Equirectangular cam(gt.cols, gt.rows);
    std::vector<double> ratios;
    for (const Eigen::Vector3f& p : v.depth_points) {
      Eigen::Vector2d px;
      if (!cam.project(p.cast<double>(), &px) || !cam.in_image(px)) continue;
      const float r = gt.at<float>(static_cast<int>(px.y()), static_cast<int>(px.x()));
      if (r > 0) ratios.push_back(p.norm() / r);
    }
    if (ratios.empty()) continue;
    std::nth_element(ratios.begin(), ratios.begin() + ratios.size() / 2, ratios.end());
    medians.push_back(ratios[ratios.size() / 2]);
  }
  return medians;
}

// Scaling must not bend the map: the same log with and without a camera height (metric and
// arbitrary scale) gives the same floor. The floor plane the tracking thread hands the mapper
// with every frame used to stay in the units before a scale fix until the next keyframe's
// refit: the floor bound then moved the floor's Gaussians to 1/scale of their distance (on
// oa-ego-A a phantom floor 0.59 m under a camera 1.4 m high). Densifying every fifth
// iteration makes the floor bound run inside those frames for sure. Holding out every 4th
// frame puts the first fix on a held-out keyframe, whose points travel with the next frame:
// they are scaled too (checked through every view's range samples in the final checkpoint).
TEST(MappingNode, MetricScalingKeepsTheFloorWhereItIs) {
  const std::string log = log_dir("ego_scale", "ego", 42);
  splat::MapperOptions m;
  m.densify_start = 10;
  m.densify_interval = 5;
  Json reports[2];
  fs::path out_dir_of_metric;
  for (int metric = 0; metric < 2; ++metric) {
    const fs::path out = out_dir(metric ? "floor_metric" : "floor_plain");
    if (metric) out_dir_of_metric = out;
    NodeOptions o = node_options(out);
    o.camera_height = metric ? 1.0 : 0.0;
    o.write_images = false;
    o.refine_iterations = 20;
    o.hold_out_every = 4;
    ASSERT_EQ(run_node(log, o, m).exit_code, 0);
    reports[metric] = read_json(out / "report.json");
    ASSERT_EQ(reports[metric]["scale"]["metric"].get<bool>(), metric == 1);
  }
  // The first fix lands on a held-out keyframe (frame 12 of this log, held out every 4th):
  // its points wait for the next frame and must be scaled with the front end while they wait.
  EXPECT_GT(reports[1]["scale"]["carried_points_rescaled"].get<long long>(), 0)
      << "the scale fix no longer lands on a held-out keyframe: choose another hold-out spacing";
  // Every view's range samples (the front end's points, in the view's camera frame) are in
  // the map's metres: one view's left in the front end's old units sits at 1/scale.
  const std::vector<double> ratios = range_sample_ratios(splat::load_checkpoint((out_dir_of_metric / "checkpoint.odgs").string()), log);
  ASSERT_GT(ratios.size(), 5u);
  std::vector<double> sorted = ratios;
  std::sort(sorted.begin(), sorted.end());
  const double typical = sorted[sorted.size() / 2];
  EXPECT_NEAR(typical, 1.0, 0.1);  // the metric fix itself (measured 1.02)
  for (std::size_t i = 0; i < ratios.size(); ++i) {
    // measured 0.96 .. 1.14 x typical; a view left in the old units: 0.31
    EXPECT_NEAR(ratios[i] / typical, 1.0, 0.3) << "view " << i << " of " << ratios.size() << ": range samples / true range";
  }
  const double below_plain = reports[0]["depth"]["below_30"]["median_rel_error"].get<double>();
  const double below = reports[1]["depth"]["below_30"]["median_rel_error"].get<double>();
  std::cerr << "floor depth error below -30 deg: " << below << " metric, " << below_plain
            << " arbitrary scale; held-out PSNR " << reports[1]["held_out"]["psnr"] << " / " << reports[0]["held_out"]["psnr"]
            << "\n";
  EXPECT_LT(below, 1.5 * below_plain + 0.01);  // measured 0.097 / 0.069 (with the old bug 0.63)
  // Measured -0.52 dB (16.39 / 16.91, split_by_exchange on; two different optimisations of a
  // tiny map), with the old bug -2.44 dB.
  EXPECT_GT(reports[1]["held_out"]["psnr"].get<double>(), reports[0]["held_out"]["psnr"].get<double>() - 1.0);
}

// The options of the killed run and of its resumed and reference runs.
NodeOptions kill_test_options(const fs::path& out) {
  NodeOptions o = node_options(out);
  o.checkpoint_every_keyframes = 1;
  o.write_images = false;
  o.camera_height = 1.0;  // metric scale messages in the stream too (first fix and re-estimates)
  return o;
}

// The child of KillDuringCheckpointing...: maps log args[0] into args[1] until it is killed.
ODGS_CHILD_ROLE(node_until_killed) {
  return run_node(args.at(0), kill_test_options(args.at(1))).exit_code;
}

TEST(MappingNode, KillDuringCheckpointingLeavesALoadableCheckpointAndResumeContinues) {
  const std::string log = log_dir("roam", "roam", 40);
  const fs::path out = out_dir("kill");
  NodeOptions o = kill_test_options(out);
  const pid_t child = odgs::test::spawn_child_role("node_until_killed", {log, out.string()});
  // Kill it once the first checkpoint exists (and has been overwritten a few times).
  const fs::path ckpt = out / "checkpoint.odgs";
  for (int i = 0; i < 600 && !fs::exists(ckpt); ++i) usleep(50 * 1000);
  usleep(1500 * 1000);
  kill(child, SIGKILL);
  int status = 0;
  waitpid(child, &status, 0);
  ASSERT_TRUE(fs::exists(ckpt)) << "no checkpoint was written before the kill";
  const splat::MapCheckpoint c = splat::load_checkpoint(ckpt.string());
  EXPECT_GT(c.views.size(), 0u);
  EXPECT_GT(c.frames_consumed, 0);
  EXPECT_LT(c.frames_consumed, 40);
  // Resume: the remaining frames are mapped, the earlier views are kept.
  ReplayOptions ro;
  ro.verbose = false;
  auto src = open_replay(log, ro);
  o.log_dir = log;
  o.checkpoint_every_keyframes = 0;
  MappingNode node(o, tracker_options(), {}, trainer_options(), "cpu");
  node.resume(c);
  ASSERT_EQ(node.run(*src, StopToken()).exit_code, 0);
  const Json r = read_json(out / "report.json");
  EXPECT_EQ(r["frames"]["read"].get<int>(), 40);
  EXPECT_EQ(r["map"]["views"].get<int>(), 35);  // every frame but the 5 held out
  EXPECT_GT(r["held_out"]["psnr"].get<double>(), 16.0);
  // Wherever the kill fell, the resumed run ends with the uninterrupted run's map and
  // trajectory, byte for byte (the checkpoint holds a whole prefix of the tracking thread's
  // message stream; the replayed front end sends exactly the rest).
  const fs::path ref = out_dir("kill_reference");
  NodeOptions ro2 = o;
  ro2.out_dir = ref.string();
  ASSERT_EQ(run_node(log, ro2).exit_code, 0);
  EXPECT_TRUE(same_bytes(out / "map.ply", ref / "map.ply")) << "resumed from frame " << c.frames_consumed;
  EXPECT_TRUE(same_bytes(out / "trajectory.tum", ref / "trajectory.tum"));
  const Json rr = read_json(ref / "report.json");
  EXPECT_TRUE(rr["scale"]["metric"].get<bool>());
  std::cerr << "resumed from frame " << c.frames_consumed << " of 40, scale updates " << rr["scale"].dump() << "\n";
  EXPECT_EQ(r["map"]["iterations_per_keyframe_median"], rr["map"]["iterations_per_keyframe_median"]);
  EXPECT_EQ(r["map"]["gaussians_over_time"], rr["map"]["gaussians_over_time"]);
}

TEST(MappingNode, ResumeRefusesMalformedNodeStateInTheCheckpoint) {
  NodeOptions o = node_options(out_dir("bad_meta"));
  for (const char* meta : {"[1, 2]", "{\"messages_consumed\": \"seven\"}", "{\"messages_consumed\": -5}",
                           "{\"gaussians_over_time\": [[1]]}", "{\"mapped_keyframes\": -1}", "{not json"}) {
    MappingNode node(o, tracker_options(), {}, trainer_options(), "cpu");
    splat::MapCheckpoint c;
    c.metadata_json = meta;
    try {
      node.resume(c);
      ADD_FAILURE() << "accepted node metadata " << meta;
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find("checkpoint"), std::string::npos) << e.what();
    }
  }
}

}  // namespace
}  // namespace odgs::runtime

// --- The render service while mapping (odgs map --serve) -------------------------------
// Last: <httplib.h> pulls in <resolv.h>, whose `_res` macro breaks Eigen headers after it.
#include <httplib.h>

#include <atomic>
#include <set>
#include <thread>

namespace odgs::runtime {
namespace {

TEST(MappingNode, ServesRendersFromPublishedSnapshotsWhileMapping) {
  const std::string log = log_dir("serve", "roam", 16);
  const fs::path out = out_dir("serve");
  NodeOptions o = node_options(out);
  o.serve_port = 0;
  o.serve_publish_interval_s = 0.05;
  o.serve_render_threads = 1;
  o.serve_via_erp = 2.0f;  // the service's default for pinhole requests
  o.write_images = false;
  ReplayOptions ro;
  ro.verbose = false;
  auto src = open_replay(log, ro);
  MappingNode node(o, tracker_options(), {}, trainer_options(), "cpu");
  // Every snapshot the node publishes, to render directly afterwards.
  std::mutex snapshots_mutex;
  std::map<long long, std::shared_ptr<const MapSnapshot>> snapshots;
  std::atomic<bool> final_published{false};  // after it the service stops: a request may then fail
  node.on_map_published([&](const std::shared_ptr<const MapSnapshot>& s) {
    std::lock_guard<std::mutex> lock(snapshots_mutex);
    snapshots[s->revision] = s;
    if (s->final) final_published = true;
  });
  std::atomic<bool> done{false};
  struct Answer {
    long long revision;
    std::string png;
  };
  // Two clients at once, each polling GET /map and rendering depth16 from the room's middle.
  std::vector<long long> map_revisions[2];
  Json status_seen, path_seen;  // client 0's last GET /status and /path while mapping
  std::string via_erp_seen;     // client 0's last X-Odgs-Via-Erp of a pinhole view
  std::vector<Answer> answers[2];
  std::size_t max_gaussians[2] = {0, 0};
  int failures[2] = {0, 0};
  const std::string body = R"({"T_wc": {"t": [0, 0, 0], "q": [0, 0, 0, 1]}, "camera": {"model": "erp", "width": 64},
                              "output": "depth16"})";
  auto client = [&](int k) {
    while (node.serve_port() < 0 && !done) std::this_thread::sleep_for(std::chrono::milliseconds(5));
    if (done) return;
    httplib::Client c("127.0.0.1", node.serve_port());
    c.set_read_timeout(30, 0);
    while (!done) {
      if (auto m = c.Get("/map")) {
        if (m->status == 200) {
          const Json j = Json::parse(m->body);
          map_revisions[k].push_back(j["revision"].get<long long>());
          max_gaussians[k] = std::max(max_gaussians[k], j["num_gaussians"].get<std::size_t>());
          auto r = c.Post("/render", body, "application/json");
          if (r && r->status == 200) answers[k].push_back({std::stoll(r->get_header_value("X-Odgs-Revision")), r->body});
          else if (!final_published) ++failures[k];
          if (k == 0) {
            auto st = c.Get("/status");
            auto pa = c.Get("/path");
            if (st && st->status == 200) status_seen = Json::parse(st->body);
            if (pa && pa->status == 200) path_seen = Json::parse(pa->body);
            auto pv = c.Post("/render", R"({"pose": [0, 0, 0, 0, 0, 0, 1], "pinhole": [20, 20, 16, 12, 32, 24]})",
                             "application/json");
            if (pv && pv->status == 200) via_erp_seen = pv->get_header_value("X-Odgs-Via-Erp");
          }
        }
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
  };
  std::thread client0(client, 0), client1(client, 1);
  const NodeResult result = node.run(*src, StopToken());
  done = true;
  client0.join();
  client1.join();
  ASSERT_EQ(result.exit_code, 0);
  for (int k = 0; k < 2; ++k) {
    ASSERT_FALSE(map_revisions[k].empty()) << "client " << k << ": the service never answered with a map";
    EXPECT_TRUE(std::is_sorted(map_revisions[k].begin(), map_revisions[k].end()));  // never an older snapshot
    EXPECT_GE(std::set<long long>(map_revisions[k].begin(), map_revisions[k].end()).size(), 2u);  // it follows the mapper
    EXPECT_GT(max_gaussians[k], 100u);
    EXPECT_FALSE(answers[k].empty());
    EXPECT_EQ(failures[k], 0);
  }
  // node.serve_via_erp reaches the service; the maps it serves know the pixels they were
  // fitted at (their renders match the filter to them).
  EXPECT_EQ(via_erp_seen, std::to_string(2.0f));
  ASSERT_FALSE(snapshots.empty());
  EXPECT_GT(snapshots.rbegin()->second->model.fitted_pixels_per_radian, 0.0);
  // The viewer page's sources: the node's progress and the cameras behind the map.
  ASSERT_TRUE(status_seen.is_object());
  EXPECT_EQ(status_seen["mode"], "mapping");
  EXPECT_GT(status_seen["frames"].get<long long>(), 0);
  EXPECT_GT(status_seen["keyframes"].get<int>(), 0);
  EXPECT_TRUE(status_seen.contains("fps") && status_seen.contains("drops") && status_seen.contains("tracking_state"));
  EXPECT_GT(status_seen["revision"].get<long long>(), 0);
  ASSERT_TRUE(path_seen.is_object());
  EXPECT_GT(path_seen["frames"].size(), 1u);
  EXPECT_GT(path_seen["keyframes"].size(), 0u);
  EXPECT_LE(path_seen["keyframes"].size(), path_seen["frames"].size());
  // Each answer is exactly the render of the revision it names (a half-updated map, or one
  // snapshot's header on another's image, would differ).
  Equirectangular erp(64, 32);
  ViewRenderOptions vo;
  vo.depth = true;
  vo.threads = 1;
  auto raster = splat::make_rasterizer("cpu");
  std::map<long long, std::string> direct;
  std::size_t compared = 0;
  std::set<long long> revisions_seen;
  for (const auto& list : answers)
    for (const Answer& a : list) {
      revisions_seen.insert(a.revision);
      if (!direct.count(a.revision)) {
        ASSERT_TRUE(snapshots.count(a.revision)) << "revision " << a.revision << " was never published";
        const ViewImages v = render_view(*raster, snapshots.at(a.revision)->model, erp, Pose(), vo);
        direct[a.revision] = encode_png(depth_to_mm16(v.depth));
      }
      EXPECT_EQ(a.png, direct[a.revision]) << "revision " << a.revision;
      ++compared;
    }
  EXPECT_GE(revisions_seen.size(), 2u) << "every render came from one revision";
  std::printf("[ serve    ] %zu answers from %zu revisions matched direct renders\n", compared, revisions_seen.size());
}

}  // namespace
}  // namespace odgs::runtime
