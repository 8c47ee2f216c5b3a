// The mapper checkpoint: bit-exact round trip, refusal of foreign / newer / truncated /
// corrupt / hostile files, and atomicity under kill -9 during a save.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <poll.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <limits>
#include <random>
#include <sstream>
#include <thread>

#include "odgs/capture/error.h"
#include "odgs/splat/map_checkpoint.h"

using namespace odgs::splat;
using ::testing::HasSubstr;
namespace fs = std::filesystem;

namespace {

// A fresh directory per test, removed afterwards (also when an assertion ends the test).
struct TempDir {
  fs::path path;
  explicit TempDir(const std::string& name)
      : path(fs::temp_directory_path() / ("odgs_ckpt_" + std::to_string(::getpid()) + "_" + name)) {
    fs::remove_all(path);
    fs::create_directories(path);
  }
  ~TempDir() {
    std::error_code ec;
    fs::remove_all(path, ec);
  }
};

std::string read_bytes(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

void write_bytes(const fs::path& p, const std::string& s) {
  fs::remove(p);  // a fresh file: ext4 flushes a truncated-and-rewritten one on close (slow)
  std::ofstream out(p, std::ios::binary | std::ios::trunc);
  out.write(s.data(), static_cast<std::streamsize>(s.size()));
}

// Same hash as the writer, to re-seal files that the tests make hostile on purpose.
std::uint64_t fnv1a64(const char* p, std::size_t n) {
  std::uint64_t h = 14695981039346656037ull;
  for (std::size_t i = 0; i < n; ++i) h = (h ^ static_cast<unsigned char>(p[i])) * 1099511628211ull;
  return h;
}

// Rewrites the size field and both checksums, so only the content is wrong.
std::string reseal(std::string d) {
  d.resize(d.size() - 8);
  const std::uint64_t total = d.size() + 8;
  std::memcpy(&d[12], &total, 8);
  const std::uint64_t pre = fnv1a64(d.data(), 20);
  std::memcpy(&d[20], &pre, 8);
  const std::uint64_t sum = fnv1a64(d.data(), d.size());
  d.append(reinterpret_cast<const char*>(&sum), 8);
  return d;
}

GaussianModel random_model(std::size_t n, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<float> g(0.0f, 3.0f);
  GaussianModel m;
  m.max_sh_degree = 3;
  m.active_sh_degree = 2;  // differs from max: both must survive
  m.resize(n);
  for (int p = 0; p < kNumParams; ++p)
    for (auto& v : m.buffer(static_cast<Param>(p))) v = g(rng);
  if (n > 0) {
    m.mean[0] = -0.0f;
    m.opacity[0] = std::numeric_limits<float>::denorm_min();
    m.sh[5] = std::numeric_limits<float>::quiet_NaN();  // raw bits survive, not just values
  }
  return m;
}

odgs::Pose random_pose(std::mt19937& rng) {
  std::normal_distribution<double> g(0.0, 1.0);
  odgs::Pose p(Eigen::Quaterniond(g(rng), g(rng), g(rng), g(rng)), Eigen::Vector3d(g(rng), g(rng), g(rng)) * 10.0);
  p.t.x() = 0.1;  // not exactly representable: text must not round it
  return p;
}

MapCheckpoint make_checkpoint(std::size_t gaussians, unsigned seed, int views = 3) {
  std::mt19937 rng(seed);
  MapCheckpoint c;
  c.model = random_model(gaussians, seed);
  for (int i = 0; i < views; ++i) {
    CheckpointView v;
    v.name = "frame \"" + std::to_string(i) + "\"\n\t\\é.png";  // every escape path
    v.frame_index = 10 * i + seed;
    v.timestamp = 1.0 / 3.0 + i * 0.1;
    v.height = 16 + 8 * i;
    v.width = 2 * v.height;
    v.T_wc_frontend = random_pose(rng);
    v.T_correction = random_pose(rng);
    v.keyframe = i % 2 == 0;
    v.image_bgr = cv::Mat(v.height, v.width, CV_8UC3);
    cv::randu(v.image_bgr, 0, 256);
    for (int k = 0; k < 2 * i; ++k) v.depth_points.emplace_back(0.1f * k, -1.0f / 3.0f, 2.5f + k);  // view 0: none
    c.views.push_back(v);
  }
  c.frames_consumed = 1234567890123ll + seed;
  c.mapper_iterations = 987654321ll * seed;
  c.metric_scale = 1.0 / 7.0;
  c.scale_is_metric = true;
  c.source = "/logs/room \"A\"";
  c.metadata_json = "{\n  \"config\": {\"lr\": 1.6e-4},\n  \"note\": \"bytes \\u0000 and \x01\"\n}";
  return c;
}

bool same_bits(const void* a, const void* b, std::size_t n) { return n == 0 || std::memcmp(a, b, n) == 0; }

bool same_pose(const odgs::Pose& a, const odgs::Pose& b) {
  return same_bits(a.q.coeffs().data(), b.q.coeffs().data(), 4 * sizeof(double)) &&
         same_bits(a.t.data(), b.t.data(), 3 * sizeof(double));
}

bool same_image(const cv::Mat& a, const cv::Mat& b) {
  if (a.empty() || b.empty()) return a.empty() && b.empty();
  if (a.size() != b.size() || a.type() != b.type()) return false;
  for (int r = 0; r < a.rows; ++r)
    if (!same_bits(a.ptr(r), b.ptr(r), a.cols * a.elemSize())) return false;
  return true;
}

// Non-fatal checks of every field; returns whether all matched (for the kill test).
bool expect_same(const MapCheckpoint& a, const MapCheckpoint& b) {
  bool ok = true;
  auto check = [&](bool c, const std::string& what) {
    EXPECT_TRUE(c) << what;
    ok = ok && c;
  };
  check(a.model.size() == b.model.size(), "model size");
  for (int p = 0; p < kNumParams && ok; ++p) {
    const auto& x = a.model.buffer(static_cast<Param>(p));
    const auto& y = b.model.buffer(static_cast<Param>(p));
    check(x.size() == y.size() && same_bits(x.data(), y.data(), x.size() * sizeof(float)),
          "parameter family " + std::to_string(p));
  }
  check(a.model.active_sh_degree == b.model.active_sh_degree, "active_sh_degree");
  check(a.model.max_sh_degree == b.model.max_sh_degree, "max_sh_degree");
  check(a.frames_consumed == b.frames_consumed, "frames_consumed");
  check(a.mapper_iterations == b.mapper_iterations, "mapper_iterations");
  check(same_bits(&a.metric_scale, &b.metric_scale, sizeof(double)), "metric_scale");
  check(a.scale_is_metric == b.scale_is_metric, "scale_is_metric");
  check(a.source == b.source, "source");
  check(a.metadata_json == b.metadata_json, "metadata_json");
  check(a.views.size() == b.views.size(), "view count");
  for (std::size_t i = 0; i < a.views.size() && ok; ++i) {
    const auto &u = a.views[i], &v = b.views[i];
    const std::string at = "view " + std::to_string(i) + ": ";
    check(u.name == v.name, at + "name");
    check(u.frame_index == v.frame_index, at + "frame_index");
    check(same_bits(&u.timestamp, &v.timestamp, sizeof(double)), at + "timestamp");
    check(u.width == v.width && u.height == v.height, at + "size");
    check(same_pose(u.T_wc_frontend, v.T_wc_frontend), at + "T_wc_frontend");
    check(same_pose(u.T_correction, v.T_correction), at + "T_correction");
    check(u.keyframe == v.keyframe, at + "keyframe");
    check(same_image(u.image_bgr, v.image_bgr), at + "image");
    check(u.depth_points.size() == v.depth_points.size() &&
              same_bits(u.depth_points.data(), v.depth_points.data(), u.depth_points.size() * sizeof(Eigen::Vector3f)),
          at + "depth_points");
  }
  return ok;
}

// The InputError message for loading `path`, or "" when it loaded.
std::string load_error(const fs::path& path) {
  try {
    load_checkpoint(path.string());
  } catch (const odgs::InputError& e) {
    return e.what();
  }
  return "";
}

}  // namespace

TEST(MapCheckpoint, RoundTripIsBitExact) {
  const TempDir tmp("roundtrip");
  const fs::path path = tmp.path / "map.ckpt";
  const MapCheckpoint c = make_checkpoint(300, 1);
  save_checkpoint(path.string(), c);
  expect_same(load_checkpoint(path.string()), c);
  EXPECT_EQ(read_bytes(path).compare(0, 8, "ODGSCKPT"), 0);
}

// A file written before the DPTS section existed (same version): its views load without
// range samples.
TEST(MapCheckpoint, LoadsFilesWithoutDepthPoints) {
  const TempDir tmp("nodpts");
  const fs::path path = tmp.path / "map.ckpt";
  MapCheckpoint c = make_checkpoint(20, 2);
  save_checkpoint(path.string(), c);
  std::string d = read_bytes(path);
  std::size_t payload = 0;
  for (const auto& v : c.views) payload += 4 + 12 * v.depth_points.size();
  const std::size_t section = 4 + 8 + payload;  // the last section, before the checksum
  ASSERT_EQ(d.compare(d.size() - 8 - section, 4, "DPTS"), 0);
  d.erase(d.size() - 8 - section, section);
  std::uint32_t count;
  std::memcpy(&count, &d[28], 4);
  --count;
  std::memcpy(&d[28], &count, 4);
  write_bytes(path, reseal(d));
  const MapCheckpoint back = load_checkpoint(path.string());
  for (auto& v : c.views) v.depth_points.clear();
  expect_same(back, c);
}

// The optimiser state (TRST) and the views' optimisation state (VSTA) come back exactly; a
// state that does not fit the model, a negative second moment or a bad rng are refused.
TEST(MapCheckpoint, OptimiserAndViewStatesRoundTripAndAreChecked) {
  const TempDir tmp("training");
  const fs::path path = tmp.path / "map.ckpt";
  MapCheckpoint c = make_checkpoint(40, 3);
  std::mt19937 rng(5);
  std::uniform_real_distribution<float> u(0.0f, 1.0f);
  TrainingState t;
  t.adam_steps = 1234;
  for (int p = 0; p < kNumParams; ++p) {
    for (std::size_t i = 0; i < 40 * std::size_t(kParamWidth[p]); ++i) {
      t.adam_m[p].push_back(u(rng) - 0.5f);
      t.adam_v[p].push_back(u(rng) * 1e-6f);
    }
  }
  t.densify.reset(40);
  for (std::size_t i = 0; i < 40; ++i) t.densify.grad_accum[i] = u(rng), t.densify.denom[i] = float(i % 5);
  std::mt19937_64 trainer_rng(11), mapper_rng(12);
  trainer_rng.discard(17);
  std::ostringstream a, b;
  a << trainer_rng;
  b << mapper_rng;
  t.trainer_rng = a.str(), t.mapper_rng = b.str();
  c.training = t;
  for (std::size_t i = 0; i < c.views.size(); ++i) {
    CheckpointViewState s;
    s.pose_adam_m = {1e-3, -2e-3, 0, 0.5, 1, -1};
    s.pose_adam_v = {1e-6, 2e-6, 0, 1, 2, 3};
    s.pose_adam_t = int(7 + i), s.last_loss = 0.125 * double(i + 1), s.last_fitted = 40 + long(i), s.iterations = 3;
    c.views[i].state = s;
  }
  save_checkpoint(path.string(), c);
  const MapCheckpoint back = load_checkpoint(path.string());
  expect_same(back, c);
  ASSERT_TRUE(back.training.has_value());
  EXPECT_EQ(back.training->adam_steps, 1234);
  for (int p = 0; p < kNumParams; ++p) {
    EXPECT_EQ(back.training->adam_m[p], t.adam_m[p]);
    EXPECT_EQ(back.training->adam_v[p], t.adam_v[p]);
  }
  EXPECT_EQ(back.training->densify.grad_accum, t.densify.grad_accum);
  EXPECT_EQ(back.training->densify.denom, t.densify.denom);
  std::mt19937_64 restored;
  std::istringstream(back.training->trainer_rng) >> restored;
  EXPECT_EQ(restored(), trainer_rng());
  for (std::size_t i = 0; i < c.views.size(); ++i) {
    ASSERT_TRUE(back.views[i].state.has_value());
    EXPECT_EQ(back.views[i].state->pose_adam_m, c.views[i].state->pose_adam_m);
    EXPECT_EQ(back.views[i].state->pose_adam_t, c.views[i].state->pose_adam_t);
    EXPECT_EQ(back.views[i].state->last_loss, c.views[i].state->last_loss);
    EXPECT_EQ(back.views[i].state->last_fitted, c.views[i].state->last_fitted);
  }
  // Refused at save: moments of another size, states on some views only.
  MapCheckpoint wrong = c;
  wrong.training->adam_m[0].pop_back();
  EXPECT_THROW(save_checkpoint((tmp.path / "w.ckpt").string(), wrong), std::invalid_argument);
  wrong = c;
  wrong.views[1].state.reset();
  EXPECT_THROW(save_checkpoint((tmp.path / "w.ckpt").string(), wrong), std::invalid_argument);
  // Refused at load (a resealed file, so only the content is wrong).
  const std::string d = read_bytes(path);
  const std::size_t trst = d.find("TRST");
  ASSERT_NE(trst, std::string::npos);
  auto error_with = [&](std::size_t at, const std::string& bytes) {
    std::string bad = d;
    bad.replace(at, bytes.size(), bytes);
    write_bytes(tmp.path / "bad.ckpt", reseal(bad));
    return load_error(tmp.path / "bad.ckpt");
  };
  const std::uint64_t n41 = 41;
  EXPECT_THAT(error_with(trst + 12, std::string(reinterpret_cast<const char*>(&n41), 8)),
              HasSubstr("optimiser state for 41 Gaussians, the model has 40"));
  const float negative = -1.0f;  // the first second moment of the means
  EXPECT_THAT(error_with(trst + 12 + 16 + 40 * 3 * 4, std::string(reinterpret_cast<const char*>(&negative), 4)),
              HasSubstr("Adam second moments"));
}

TEST(MapCheckpoint, RoundTripEdgeCases) {
  const TempDir tmp("edges");
  const fs::path& dir = tmp.path;
  MapCheckpoint empty;  // no Gaussians, no views, empty strings
  save_checkpoint((dir / "empty.ckpt").string(), empty);
  expect_same(load_checkpoint((dir / "empty.ckpt").string()), empty);

  MapCheckpoint c = make_checkpoint(5, 2);
  c.views[1].image_bgr = cv::Mat();  // a view without a stored image
  c.model.max_sh_degree = c.model.active_sh_degree = 0;
  save_checkpoint((dir / "c.ckpt").string(), c);
  expect_same(load_checkpoint((dir / "c.ckpt").string()), c);
}

TEST(MapCheckpoint, SaveRefusesWhatCannotBeLoaded) {
  const TempDir tmp("invalid");
  const std::string path = (tmp.path / "map.ckpt").string();
  MapCheckpoint c = make_checkpoint(4, 3);
  c.views[0].image_bgr = cv::Mat(c.views[0].height, c.views[0].width, CV_8UC1, cv::Scalar(0));
  EXPECT_THROW(save_checkpoint(path, c), std::invalid_argument);
  c = make_checkpoint(4, 3);
  c.views[2].width += 2;  // not W = 2H
  EXPECT_THROW(save_checkpoint(path, c), std::invalid_argument);
  c = make_checkpoint(4, 3);
  c.model.sh.pop_back();
  EXPECT_THROW(save_checkpoint(path, c), std::invalid_argument);
  EXPECT_FALSE(fs::exists(path));
}

TEST(MapCheckpoint, RefusesMissingAndForeignFiles) {
  const TempDir tmp("foreign");
  const fs::path& dir = tmp.path;
  EXPECT_THAT(load_error(dir / "nothing.ckpt"), HasSubstr("nothing.ckpt: cannot open"));
  write_bytes(dir / "map.ply", "ply\nformat binary_little_endian 1.0\nend_header\n");
  EXPECT_THAT(load_error(dir / "map.ply"), HasSubstr("not an odgs checkpoint"));
  write_bytes(dir / "tiny", "OD");
  EXPECT_THAT(load_error(dir / "tiny"), HasSubstr("truncated"));
}

TEST(MapCheckpoint, RefusesNewerVersion) {
  const TempDir tmp("version");
  const fs::path path = tmp.path / "map.ckpt";
  save_checkpoint(path.string(), make_checkpoint(10, 4));
  std::string d = read_bytes(path);
  const std::uint32_t v2 = 2;
  std::memcpy(&d[8], &v2, 4);
  write_bytes(path, d);
  const std::string e = load_error(path);
  EXPECT_THAT(e, HasSubstr("map.ckpt"));
  EXPECT_THAT(e, HasSubstr("checkpoint version 2 is newer than this build reads (1)"));
}

TEST(MapCheckpoint, DetectsTruncation) {
  const TempDir tmp("truncated");
  const fs::path& dir = tmp.path;
  save_checkpoint((dir / "full.ckpt").string(), make_checkpoint(200, 5));
  const std::string d = read_bytes(dir / "full.ckpt");
  for (std::size_t n = 0; n < d.size(); n += 97) {
    write_bytes(dir / "cut.ckpt", d.substr(0, n));
    EXPECT_THAT(load_error(dir / "cut.ckpt"), HasSubstr("truncated")) << "cut at " << n;
  }
  write_bytes(dir / "cut.ckpt", d.substr(0, d.size() - 1));
  EXPECT_THAT(load_error(dir / "cut.ckpt"), HasSubstr("truncated"));
}

TEST(MapCheckpoint, DetectsFlippedBytes) {
  const TempDir tmp("flipped");
  const fs::path& dir = tmp.path;
  save_checkpoint((dir / "good.ckpt").string(), make_checkpoint(200, 6));
  const std::string d = read_bytes(dir / "good.ckpt");
  auto flipped_error = [&](std::size_t at) {
    std::string bad = d;
    bad[at] = static_cast<char>(bad[at] ^ 0x5a);
    write_bytes(dir / "bad.ckpt", bad);
    return load_error(dir / "bad.ckpt");
  };
  EXPECT_THAT(flipped_error(d.size() / 2), HasSubstr("corrupt checkpoint: checksum mismatch"));
  for (std::size_t at = 0; at < d.size(); at += 97) {
    const char* expected = at < 8 ? "not an odgs checkpoint" : at < 12 ? "is newer than" : "corrupt";
    EXPECT_THAT(flipped_error(at), HasSubstr(expected)) << "flipped byte " << at;
  }
  write_bytes(dir / "long.ckpt", d + "x");
  EXPECT_THAT(load_error(dir / "long.ckpt"), HasSubstr("corrupt"));
}

// Files with valid checksums whose content lies: the reader must refuse, not allocate or crash.
TEST(MapCheckpoint, RefusesHostileContent) {
  const TempDir tmp("hostile");
  const fs::path& dir = tmp.path;
  save_checkpoint((dir / "good.ckpt").string(), make_checkpoint(20, 7));
  const std::string d = read_bytes(dir / "good.ckpt");
  auto error_with = [&](std::size_t at, const std::string& bytes) {
    std::string bad = d;
    bad.replace(at, bytes.size(), bytes);
    write_bytes(dir / "bad.ckpt", reseal(bad));
    return load_error(dir / "bad.ckpt");
  };
  auto u64 = [](std::uint64_t v) { return std::string(reinterpret_cast<const char*>(&v), 8); };
  const std::size_t gaus = d.find("GAUS");
  const std::size_t views = d.find("\nviews 3\n");
  const std::size_t png = d.find("IMG ");
  ASSERT_NE(gaus, std::string::npos);
  ASSERT_NE(views, std::string::npos);
  ASSERT_NE(png, std::string::npos);
  const std::vector<std::pair<std::size_t, std::string>> cases = {
      {28, std::string("\xff\xff\xff\xff", 4)},  // section count
      {36, u64(~0ull)},                          // HEAD length
      {gaus + 4, u64(1ull << 62)},               // GAUS length
      {gaus + 12, u64(~0ull / 3)},               // Gaussian count
      {gaus + 12, u64(21)},                      // one Gaussian too many
      {gaus + 20, std::string("\x07\x00\x00\x00", 4)},  // active_sh_degree 7
      {views, "\nviews 9\n"},                    // view count disagrees
      {views, "\nviewz 3\n"},                    // required key missing
      {png + 12 + 16, std::string("\x00\x01\x00\x00", 4)},  // PNG width 65536 vs header
      {png + 12, "GIF8"},                        // not a PNG
      {gaus, "JUNK"},                            // no GAUS section
  };
  for (const auto& [at, bytes] : cases)
    EXPECT_THAT(error_with(at, bytes), HasSubstr("corrupt checkpoint")) << "at " << at;

  const std::size_t line = d.find("\nview \"");  // a view's width -> 2^31 (overflows int)
  const std::size_t w = d.find(" 32 16 ", line);
  ASSERT_NE(w, std::string::npos);
  std::string text = d;
  text.replace(w, 7, " 2147483648 16 ");  // grows the header: fix its length field
  std::uint64_t len;
  std::memcpy(&len, &text[36], 8);
  len += 8;
  std::memcpy(&text[36], &len, 8);
  write_bytes(dir / "bad.ckpt", reseal(text));
  EXPECT_THAT(load_error(dir / "bad.ckpt"), HasSubstr("bad width"));
}

// Every file beside the checkpoint must be a temp file of a killed save: read on its own it
// is either whole (written, not yet renamed) or refused as truncated, never a wrong map.
int check_temp_files(const fs::path& dir, const MapCheckpoint& a, const MapCheckpoint& b) {
  int temps = 0;
  for (const auto& e : fs::directory_iterator(dir)) {
    if (e.path().filename() == "map.ckpt") continue;
    ++temps;
    EXPECT_EQ(e.path().filename().string().rfind(".map.ckpt.tmp.", 0), 0u) << e.path();
    try {
      const MapCheckpoint t = load_checkpoint(e.path().string());
      EXPECT_TRUE(expect_same(t, t.mapper_iterations == 1 ? a : b)) << e.path();
    } catch (const odgs::InputError& err) {
      EXPECT_THAT(err.what(), HasSubstr("truncated")) << e.path();
    }
  }
  return temps;
}

// Saves a and b alternately for ever, writing one byte to `progress` after each save.
[[noreturn]] void save_forever(const std::string& path, const MapCheckpoint& a, const MapCheckpoint& b, int progress) {
  try {
    for (int i = 0;; ++i) {
      save_checkpoint(path, i % 2 ? a : b);
      if (::write(progress, "s", 1) != 1) ::_exit(4);
    }
  } catch (...) {
    ::_exit(3);
  }
}

// A child saves two different checkpoints in a loop and is SIGKILLed at random moments;
// the file must always be one of them, whole.
TEST(MapCheckpoint, SurvivesKillDuringSave) {
  const TempDir tmp("kill");
  const fs::path& dir = tmp.path;
  const std::string path = (dir / "map.ckpt").string();
  MapCheckpoint a = make_checkpoint(12000, 11), b = make_checkpoint(14000, 12);  // ~3 MB each
  a.mapper_iterations = 1;
  b.mapper_iterations = 2;
  const auto t0 = std::chrono::steady_clock::now();
  save_checkpoint(path, a);  // the file exists before the first kill
  // Kills land uniformly over about two save cycles, however fast this machine is.
  const int cycle_us = static_cast<int>(
      std::chrono::duration_cast<std::chrono::microseconds>(std::chrono::steady_clock::now() - t0).count());
  std::mt19937 rng(99);
  std::uniform_int_distribution<int> delay_us(0, std::clamp(2 * cycle_us, 5000, 100000));
  int saw[3] = {0, 0, 0}, rounds_with_temp = 0, saves = 0;
  for (int round = 0; round < 10; ++round) {
    int fds[2];
    ASSERT_EQ(::pipe(fds), 0);
    const pid_t pid = ::fork();
    ASSERT_GE(pid, 0);
    if (pid == 0) save_forever(path, a, b, fds[1]);
    ::close(fds[1]);
    // Wait for the child's first save, so it is mid-loop (not still starting) when killed.
    pollfd pfd{fds[0], POLLIN, 0};
    const bool started = ::poll(&pfd, 1, 5000) == 1;
    std::this_thread::sleep_for(std::chrono::microseconds(delay_us(rng)));
    ::kill(pid, SIGKILL);
    int status = 0;
    ASSERT_EQ(::waitpid(pid, &status, 0), pid);
    char buf[256];
    for (ssize_t n; (n = ::read(fds[0], buf, sizeof buf)) > 0;) saves += static_cast<int>(n);
    ::close(fds[0]);
    ASSERT_TRUE(started) << "the saving child made no progress in 5 s";
    ASSERT_TRUE(WIFSIGNALED(status) && WTERMSIG(status) == SIGKILL) << "the saving child failed on its own";
    const MapCheckpoint got = load_checkpoint(path);
    ASSERT_TRUE(got.mapper_iterations == 1 || got.mapper_iterations == 2);
    ++saw[got.mapper_iterations];
    ASSERT_TRUE(expect_same(got, got.mapper_iterations == 1 ? a : b)) << "round " << round;
    rounds_with_temp += check_temp_files(dir, a, b) > 0;
  }
  std::cout << "[          ] " << saves << " saves by children; loaded A " << saw[1] << "x, B " << saw[2]
            << "x; " << rounds_with_temp << " of 10 kills left a temp file\n";
  save_checkpoint(path, a);  // the next save removes the dead writers' leftovers
  std::vector<std::string> left;
  for (const auto& e : fs::directory_iterator(dir)) left.push_back(e.path().filename().string());
  EXPECT_EQ(left, std::vector<std::string>{"map.ckpt"});
  expect_same(load_checkpoint(path), a);
}
