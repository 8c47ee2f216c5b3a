// Tests of the synthetic scene generator: determinism, thread independence, the log it
// writes, depth vs geometry, ERP conventions, trajectories, options.
#include <gtest/gtest.h>
#include <stdlib.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <map>
#include <opencv2/features2d.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <set>

#include "odgs/capture/conventions.h"
#include "odgs/capture/error.h"
#include "odgs/capture/log_io.h"
#include "odgs/synth/synth.h"

namespace fs = std::filesystem;

namespace odgs::synth {
namespace {

class TempDir {
 public:
  TempDir() {
    std::string tmpl = (fs::temp_directory_path() / "odgs_synth_test_XXXXXX").string();
    if (::mkdtemp(tmpl.data()) == nullptr) throw std::runtime_error("mkdtemp failed");
    path_ = tmpl;
  }
  ~TempDir() {
    std::error_code ec;
    fs::remove_all(path_, ec);
  }
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;
  std::string str(const std::string& rel = "") const { return rel.empty() ? path_.string() : (path_ / rel).string(); }

 private:
  fs::path path_;
};

std::string read_bytes(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}

// Every file under `dir`, relative path -> bytes.
std::map<std::string, std::string> all_files(const std::string& dir) {
  std::map<std::string, std::string> files;
  for (const auto& e : fs::recursive_directory_iterator(dir))
    if (e.is_regular_file()) files[fs::relative(e.path(), dir).string()] = read_bytes(e.path());
  return files;
}

SynthOptions tiny(std::uint64_t seed = 0) {
  SynthOptions o;
  o.width = 64;
  o.num_frames = 5;
  o.seed = seed;
  o.threads = 2;
  o.persp_every = 2;
  o.persp_size = 16;
  return o;
}

// A level camera at `position` with heading `yaw` (0 = world +x): R_wc columns are the
// camera x (right), y (down), z (forward) axes in the world.
Pose level_camera(const Eigen::Vector3d& position, double yaw) {
  Eigen::Matrix3d R;
  R.col(0) = Eigen::Vector3d(std::sin(yaw), -std::cos(yaw), 0);
  R.col(1) = Eigen::Vector3d(0, 0, -1);
  R.col(2) = Eigen::Vector3d(std::cos(yaw), std::sin(yaw), 0);
  return Pose(Eigen::Quaterniond(R), position);
}

bool same_mat(const cv::Mat& a, const cv::Mat& b) {
  return a.size() == b.size() && a.type() == b.type() && cv::norm(a, b, cv::NORM_INF) == 0;
}

std::string error_of(const SynthOptions& o) {
  try {
    o.check();
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

TEST(SynthOptions, DefaultsAreValid) { EXPECT_NO_THROW(SynthOptions().check()); }

TEST(SynthOptions, BadValuesNameTheField) {
  auto with = [](auto edit) {
    SynthOptions o;
    edit(o);
    return error_of(o);
  };
  EXPECT_NE(with([](SynthOptions& o) { o.width = 63; }).find("width"), std::string::npos);
  EXPECT_NE(with([](SynthOptions& o) { o.width = 4; }).find("width"), std::string::npos);
  EXPECT_NE(with([](SynthOptions& o) { o.num_frames = 0; }).find("frames"), std::string::npos);
  EXPECT_NE(with([](SynthOptions& o) { o.fps = 0; }).find("fps"), std::string::npos);
  EXPECT_NE(with([](SynthOptions& o) { o.fps = std::nan(""); }).find("fps"), std::string::npos);
  EXPECT_NE(with([](SynthOptions& o) { o.scene = "cave"; }).find("scene"), std::string::npos);
  EXPECT_NE(with([](SynthOptions& o) { o.trajectory = "fly"; }).find("trajectory"), std::string::npos);
  EXPECT_NE(with([](SynthOptions& o) { o.threads = -1; }).find("threads"), std::string::npos);
  EXPECT_NE(with([](SynthOptions& o) { o.samples_per_axis = 0; }).find("samples"), std::string::npos);
  EXPECT_NE(with([](SynthOptions& o) { o.persp_every = -2; }).find("persp-every"), std::string::npos);
  EXPECT_NE(with([](SynthOptions& o) { o.persp_size = 2; }).find("persp-size"), std::string::npos);
}

TEST(SynthLog, SameSeedGivesIdenticalBytes) {
  TempDir a, b, c;
  write_synth_log(a.str(), tiny(3));
  write_synth_log(b.str(), tiny(3));
  const auto fa = all_files(a.str()), fb = all_files(b.str());
  ASSERT_EQ(fa.size(), fb.size());
  EXPECT_TRUE(fa.count("gt.txt") && fa.count("persp/views.txt") && fa.count("images/000004.png") &&
              fa.count("depth/000004.png") && fa.count("persp/000004_left.png"));
  for (const auto& kv : fa) {
    ASSERT_TRUE(fb.count(kv.first)) << kv.first;
    EXPECT_TRUE(kv.second == fb.at(kv.first)) << kv.first << " differs";
  }
  write_synth_log(c.str(), tiny(4));
  const auto fc = all_files(c.str());
  EXPECT_NE(fa.at("images/000000.png"), fc.at("images/000000.png"));
  EXPECT_NE(fa.at("gt.txt"), fc.at("gt.txt"));
}

TEST(SynthLog, ThreadCountDoesNotChangeTheOutput) {
  SynthOptions o1 = tiny(1), o4 = tiny(1);
  o1.threads = 1;
  o4.threads = 4;
  TempDir a, b;
  write_synth_log(a.str(), o1);
  write_synth_log(b.str(), o4);
  EXPECT_TRUE(all_files(a.str()) == all_files(b.str()));

  const auto scene = make_scene(o1);
  const Pose pose = make_trajectory(o1, *scene)[2];
  cv::Mat bgr1, bgr4, r1, r4;
  render_erp(*scene, pose, 96, 2, 1, &bgr1, &r1);
  render_erp(*scene, pose, 96, 2, 4, &bgr4, &r4);
  EXPECT_TRUE(same_mat(bgr1, bgr4));
  EXPECT_TRUE(same_mat(r1, r4));
  const Pinhole cam = cube_face_camera(24);
  render_camera(*scene, cam, pose, 2, 1, &bgr1, &r1);
  render_camera(*scene, cam, pose, 2, 3, &bgr4, &r4);
  EXPECT_TRUE(same_mat(bgr1, bgr4));
  EXPECT_TRUE(same_mat(r1, r4));
}

TEST(SynthLog, LoadsWithReadLog) {
  TempDir dir;
  SynthOptions o = tiny(0);
  std::vector<std::pair<int, int>> progress;
  write_synth_log(dir.str(), o, {}, [&](int done, int total) { progress.emplace_back(done, total); });
  ASSERT_EQ(progress.size(), 5u);
  EXPECT_EQ(progress.back(), std::make_pair(5, 5));

  LogReadOptions ro;
  ro.require_poses = true;
  const Log360 log = read_log(dir.str(), ro);
  EXPECT_EQ(log.width, 64);
  EXPECT_EQ(log.height, 32);
  ASSERT_EQ(log.frames.size(), 5u);
  EXPECT_TRUE(log.all_frames_have_poses());
  const auto scene = make_scene(o);
  const auto poses = make_trajectory(o, *scene);
  for (std::size_t k = 0; k < 5; ++k) {
    EXPECT_NEAR(log.frames[k].timestamp, k / o.fps, 1e-6);
    EXPECT_LT((log.frames[k].T_wc->t - poses[k].t).norm(), 1e-8);
    EXPECT_LT(rotation_angle(log.frames[k].T_wc->q, poses[k].q), 1e-8);
    const Frame f = log.load_frame(k, true);
    EXPECT_EQ(f.image.type(), CV_8UC3);
    ASSERT_FALSE(f.depth.empty());
    EXPECT_EQ(f.depth.type(), CV_32FC1);
  }
  // Views of frames 0, 2, 4: front, right, back, left, each with its own T_wc.
  ASSERT_EQ(log.views.size(), 12u);
  const CubeFace faces[4] = {CubeFace::kFront, CubeFace::kRight, CubeFace::kBack, CubeFace::kLeft};
  for (std::size_t v = 0; v < log.views.size(); ++v) {
    const PerspectiveView& view = log.views[v];
    const int k = static_cast<int>(v / 4) * 2;
    EXPECT_EQ(view.frame_id, k);
    EXPECT_EQ(view.camera.width(), 16);
    EXPECT_DOUBLE_EQ(view.camera.fx(), 8.0);
    const Eigen::Matrix3d R = poses[k].rotation() * cube_face_rotation(faces[v % 4]);
    EXPECT_LT((view.T_wc.rotation() - R).norm(), 1e-7) << view.name;
    EXPECT_LT((view.T_wc.t - poses[k].t).norm(), 1e-8);
    EXPECT_EQ(read_image_checked(view.image_path, 16, 16).cols, 16);
  }
  EXPECT_TRUE(fs::exists(dir.str("synth.json")));
}

TEST(SynthLog, RefusesADirectoryWithImages) {
  TempDir dir;
  write_synth_log(dir.str(), tiny(0));
  EXPECT_THROW(write_synth_log(dir.str(), tiny(0)), InputError);
}

TEST(SynthLog, CustomPosesAndNoDepth) {
  TempDir dir;
  SynthOptions o = tiny(0);
  o.depth = false;
  o.persp_every = 0;
  std::vector<Pose> poses;
  for (int k = 0; k < 3; ++k) poses.push_back(level_camera({4.0, 3.0, 1.0}, 0.5 * k));  // fast yaw
  write_synth_log(dir.str(), o, poses);
  const Log360 log = read_log(dir.str());
  ASSERT_EQ(log.frames.size(), 3u);
  EXPECT_TRUE(log.frames[0].depth_path.empty());
  EXPECT_TRUE(log.views.empty());
  EXPECT_LT(rotation_angle(log.frames[2].T_wc->q, poses[2].q), 1e-8);
}

TEST(SynthLog, ReexposedLogMultipliesEachFramesImagesByItsGains) {
  TempDir in, out_parent;
  write_synth_log(in.str(), tiny(0));
  const std::string out = out_parent.str("reexposed");
  reexpose_log(in.str(), out, 0.3, 4);
  const Log360 a = read_log(in.str()), b = read_log(out);
  ASSERT_EQ(a.frames.size(), b.frames.size());
  ASSERT_EQ(a.views.size(), b.views.size());
  EXPECT_TRUE(fs::exists(fs::path(out) / "gt.txt"));
  EXPECT_TRUE(fs::exists(fs::path(out) / "depth"));
  // Frame k and its perspective views: channel c times exp(0.3 sin(2 pi k / 4 + 0.6 c)), rounded, clipped.
  std::ifstream table(fs::path(out) / "exposure.txt");
  std::string header;
  std::getline(table, header);
  for (std::size_t i = 0; i < a.frames.size(); ++i) {
    std::int64_t id = -1;
    float g[3];
    table >> id >> g[0] >> g[1] >> g[2];
    ASSERT_EQ(id, a.frames[i].frame_id);
    const std::array<float, 3> expect = exposure_gain(id, 0.3, 4);
    for (int c = 0; c < 3; ++c) EXPECT_NEAR(g[c], expect[c], 1e-4);
    const cv::Mat x = read_image_checked(a.frames[i].image_path, 64, 32), y = read_image_checked(b.frames[i].image_path, 64, 32);
    for (int p = 0; p < 64 * 32; p += 13)
      for (int c = 0; c < 3; ++c)  // BGR
        EXPECT_EQ(y.at<cv::Vec3b>(p / 64, p % 64)[c],
                  cv::saturate_cast<uchar>(std::lround(x.at<cv::Vec3b>(p / 64, p % 64)[c] * expect[2 - c])));
  }
  const cv::Mat v0 = read_image_checked(a.views[0].image_path, 16, 16), w0 = read_image_checked(b.views[0].image_path, 16, 16);
  const std::array<float, 3> g0 = exposure_gain(a.views[0].frame_id, 0.3, 4);
  EXPECT_EQ(w0.at<cv::Vec3b>(8, 8)[0], cv::saturate_cast<uchar>(std::lround(v0.at<cv::Vec3b>(8, 8)[0] * g0[2])));
  // Amplitude 0 is the identity; bad arguments and a non-empty output are refused.
  EXPECT_EQ(exposure_gain(7, 0.0, 4), (std::array<float, 3>{1, 1, 1}));
  EXPECT_THROW(reexpose_log(in.str(), out, 0.3, 4), InputError);
  EXPECT_THROW(reexpose_log(in.str(), out_parent.str("x"), -1, 4), InputError);
  EXPECT_THROW(reexpose_log(in.str(), out_parent.str("y"), 0.3, 1), InputError);
  // A corrupt image: refused, and nothing half-written is left.
  std::ofstream(a.frames[3].image_path, std::ios::binary | std::ios::trunc) << "not a png";
  EXPECT_THROW(reexpose_log(in.str(), out_parent.str("z"), 0.3, 4), InputError);
  EXPECT_FALSE(fs::exists(out_parent.str("z")));
  EXPECT_FALSE(fs::exists(out_parent.str("z.partial")));
}

// Range of a ray from inside the room to the enclosure planes (ignoring boxes).
double room_range(const Eigen::Vector3d& o, const Eigen::Vector3d& d) {
  const Eigen::Vector3d lo(0, 0, 0), hi(8, 6, 3);
  double t = std::numeric_limits<double>::infinity();
  for (int a = 0; a < 3; ++a) {
    if (d[a] > 1e-12) t = std::min(t, (hi[a] - o[a]) / d[a]);
    if (d[a] < -1e-12) t = std::min(t, (lo[a] - o[a]) / d[a]);
  }
  return t;
}

TEST(SynthGeometry, DepthAgreesWithTheRoomWalls) {
  TempDir dir;
  SynthOptions o = tiny(5);
  o.width = 128;
  o.num_frames = 2;
  o.persp_every = 0;
  write_synth_log(dir.str(), o);
  const Log360 log = read_log(dir.str());
  const auto scene = make_scene(o);
  const Equirectangular erp(128, 64);
  for (std::size_t k = 0; k < log.frames.size(); ++k) {
    const Frame f = log.load_frame(k, true);
    const Pose& T = *log.frames[k].T_wc;
    int on_walls = 0;
    for (int j = 0; j < 64; ++j) {
      for (int i = 0; i < 128; ++i) {
        const Eigen::Vector3d d = T.q * erp.unproject(Eigen::Vector2d(i + 0.5, j + 0.5));
        const double wall = room_range(T.t, d);
        const double depth = f.depth.at<float>(j, i);
        ASSERT_GT(depth, 0.0);
        // The hit lies on a surface, never behind the walls; most pixels see a wall.
        ASSERT_LE(depth, wall + 1e-3) << i << "," << j;
        if (std::fabs(depth - wall) <= 1e-3) ++on_walls;
        ASSERT_NEAR(scene->clearance(T.t + double(depth) * d), 0.0, 1e-3) << i << "," << j;
      }
    }
    EXPECT_GT(on_walls, 128 * 64 / 2);
  }
}

TEST(SynthGeometry, KnownRaysHitKnownPlanes) {
  const auto scene = make_scene(tiny(0));
  const Eigen::Vector3d c(4.0, 3.0, 1.0);  // room centre, kept free of boxes
  const Hit up = scene->intersect(c, Eigen::Vector3d::UnitZ());
  ASSERT_TRUE(up.hit);
  EXPECT_NEAR(up.range, 2.0, 1e-9);
  EXPECT_LT((up.normal - Eigen::Vector3d(0, 0, -1)).norm(), 1e-12);
  const Hit down = scene->intersect(c, -Eigen::Vector3d::UnitZ());
  EXPECT_NEAR(down.range, 1.0, 1e-9);
  EXPECT_NE(up.surface, down.surface);
  EXPECT_NEAR(scene->clearance(c), 1.0, 1e-9);  // floor is the nearest surface
  const Eigen::AlignedBox3d fs_box = scene->free_space();
  EXPECT_LT((fs_box.min() - Eigen::Vector3d(0, 0, 0)).norm(), 1e-12);
  EXPECT_LT((fs_box.max() - Eigen::Vector3d(8, 6, 3)).norm(), 1e-12);

  // Corridor: the inner wall of the long leg is at y = 3.
  SynthOptions co = tiny(0);
  co.scene = "corridor";
  const auto corridor = make_scene(co);
  const Hit side = corridor->intersect({5.0, 1.5, 2.8}, Eigen::Vector3d::UnitY());  // above the boxes
  ASSERT_TRUE(side.hit);
  EXPECT_NEAR(side.range, 1.5, 1e-9);
  EXPECT_NEAR(corridor->clearance({5.0, 1.5, 1.0}), 1.0, 1e-9);  // floor at 1 m, walls at 1.5 m
}

TEST(SynthGeometry, ErpPixelsFollowTheConventions) {
  const auto scene = make_scene(tiny(2));
  const int W = 64, H = 32;
  const Pose T = level_camera({4.0, 3.0, 1.2}, 0.3);
  cv::Mat bgr, range;
  render_erp(*scene, T, W, 1, 2, &bgr, &range);
  // Each pixel colour is the colour of the scene point its centre ray hits, and that
  // point projects back (conventions.h formulas) onto the pixel centre.
  for (int j = 0; j < H; j += 3) {
    for (int i = 0; i < W; i += 5) {
      double lon, lat, x, y, z;
      erp_pixel_to_lonlat(i + 0.5, j + 0.5, W, H, &lon, &lat);
      lonlat_to_bearing(lon, lat, &x, &y, &z);
      const Eigen::Vector3d d = T.q * Eigen::Vector3d(x, y, z);
      const Hit h = scene->intersect(T.t, d);
      ASSERT_TRUE(h.hit);
      const Eigen::Vector3d X = T.t + h.range * d;  // world point
      const Eigen::Vector3d b = T.inverse() * X;
      double lon2, lat2, u, v;
      bearing_to_lonlat(b.x(), b.y(), b.z(), &lon2, &lat2);
      lonlat_to_erp_pixel(lon2, lat2, W, H, &u, &v);
      EXPECT_NEAR(u, i + 0.5, 1e-6);
      EXPECT_NEAR(v, j + 0.5, 1e-6);
      const cv::Vec3b px = bgr.at<cv::Vec3b>(j, i);
      for (int k = 0; k < 3; ++k) EXPECT_EQ(px[k], std::lround(h.bgr[k] * 255.0f)) << i << "," << j;
      EXPECT_NEAR(range.at<float>(j, i), h.range, 1e-5);
    }
  }
}

// A scene whose colour encodes the world direction of the ray: (d + 1) / 2 in BGR = xyz.
class DirectionScene final : public Scene {
 public:
  Hit intersect(const Eigen::Vector3d&, const Eigen::Vector3d& d) const override {
    Hit h;
    h.hit = true;
    h.range = 2.0;
    for (int k = 0; k < 3; ++k) h.bgr[k] = float(0.5 * (d[k] + 1.0));
    h.normal = -d;
    return h;
  }
  Eigen::AlignedBox3d free_space() const override { return {}; }
  void sample_surface(std::size_t, std::uint64_t, std::vector<Eigen::Vector3d>*,
                      std::vector<Eigen::Vector3f>*) const override {}
};

TEST(SynthGeometry, ErpLayoutOfALevelCamera) {
  // Level camera looking along world +x: R_wc columns (0,-1,0), (0,0,-1), (1,0,0).
  const Pose T = level_camera(Eigen::Vector3d::Zero(), 0.0);
  Eigen::Matrix3d R_expected;
  R_expected << 0, 0, 1, -1, 0, 0, 0, -1, 0;
  EXPECT_LT((T.rotation() - R_expected).norm(), 1e-12);
  const DirectionScene scene;
  cv::Mat bgr, range;
  const int W = 256, H = 128;
  render_erp(scene, T, W, 2, 2, &bgr, &range);
  auto world_dir = [&](int i, int j) -> Eigen::Vector3d {
    const cv::Vec3b p = bgr.at<cv::Vec3b>(j, i);
    return Eigen::Vector3d(p[0], p[1], p[2]) / 127.5 - Eigen::Vector3d::Ones();
  };
  const double tol = 0.03;  // half a pixel (0.7 deg) plus 8-bit rounding
  EXPECT_LT((world_dir(W / 2, H / 2) - Eigen::Vector3d(1, 0, 0)).norm(), tol);       // centre: forward = +x
  EXPECT_LT((world_dir(3 * W / 4, H / 2) - Eigen::Vector3d(0, -1, 0)).norm(), tol);  // 3W/4: right = -y
  EXPECT_LT((world_dir(W / 4, H / 2) - Eigen::Vector3d(0, 1, 0)).norm(), tol);       // W/4: left = +y
  EXPECT_LT((world_dir(0, H / 2) - Eigen::Vector3d(-1, 0, 0)).norm(), tol);          // seam: backward
  EXPECT_GT(world_dir(W / 3, 0).z(), 0.99);                                            // row 0: up
  EXPECT_LT(world_dir(W / 3, H - 1).z(), -0.99);                                       // last row: down
  EXPECT_FLOAT_EQ(range.at<float>(5, 7), 2.0f);
  // The default (ray based) clearance and trace_range of a foreign Scene.
  EXPECT_NEAR(scene.clearance(Eigen::Vector3d::Zero()), 2.0, 1e-12);
  EXPECT_DOUBLE_EQ(scene.trace_range(Eigen::Vector3d::Zero(), Eigen::Vector3d::UnitX()), 2.0);
}

TEST(SynthGeometry, PerspectiveViewMatchesTheErpRays) {
  const auto scene = make_scene(tiny(0));
  const Pose T = level_camera({4.0, 3.0, 1.0}, 1.0);
  const Pinhole cam = cube_face_camera(32);
  for (CubeFace face : {CubeFace::kFront, CubeFace::kRight, CubeFace::kBack, CubeFace::kLeft}) {
    const Pose Tv = T * Pose(Eigen::Quaterniond(cube_face_rotation(face)), Eigen::Vector3d::Zero());
    cv::Mat bgr, range;
    render_camera(*scene, cam, Tv, 1, 2, &bgr, &range);
    // The centre ray of the view (between four pixels) is the ERP camera's face axis.
    const Eigen::Vector3d axis = T.rotation() * cube_face_rotation(face).col(2);
    const Eigen::Vector3d d = (Tv.q * cam.unproject(Eigen::Vector2d(16.5, 16.5))).normalized();
    EXPECT_NEAR(range.at<float>(16, 16), scene->trace_range(T.t, d), 1e-4);
    EXPECT_LT((Tv.q * cam.unproject(Eigen::Vector2d(16.0, 16.0)) - axis).norm(), 1e-9);
  }
}

TEST(SynthTrajectory, CollisionFreeAndShaped) {
  for (const std::string scene_name : {"room", "corridor"}) {
    for (std::uint64_t seed = 0; seed < 6; ++seed) {
      SynthOptions o;
      o.scene = scene_name;
      o.seed = seed;
      o.num_frames = 240;  // more than a room loop / the corridor length
      const auto scene = make_scene(o);
      for (const std::string traj : {"roam", "ego", "rotation"}) {
        o.trajectory = traj;
        std::vector<Pose> poses;
        ASSERT_NO_THROW(poses = make_trajectory(o, *scene)) << scene_name << " " << traj << " seed " << seed;
        ASSERT_EQ(poses.size(), 240u);
        for (std::size_t k = 0; k < poses.size(); ++k) {
          const Pose& p = poses[k];
          ASSERT_GE(scene->clearance(p.t), kMinClearance) << scene_name << " " << traj << " " << k;
          EXPECT_NEAR(p.q.norm(), 1.0, 1e-12);
          EXPECT_GE(p.t.z(), 0.8);
          EXPECT_LE(p.t.z(), 1.2);
          const Eigen::Matrix3d R = p.rotation();
          if (traj != "roam") {
            EXPECT_LT((R.col(1) - Eigen::Vector3d(0, 0, -1)).norm(), 1e-12);  // level
            if (k > 0) {
              EXPECT_NEAR(rotation_angle(p.q, poses[k - 1].q), std::min(2 * kPi<double> / 240, 0.15), 1e-9);
            }
          }
          if (traj == "rotation" && k > 0) {
            EXPECT_LT((p.t - poses[0].t).norm(), 1e-12);
          }
          if (traj == "ego" && k > 0) {
            // Circle of radius 0.5 around a fixed centre, camera facing outwards.
            const Eigen::Vector3d centre = p.t - 0.5 * R.col(2);
            const Eigen::Vector3d centre0 = poses[0].t - 0.5 * poses[0].rotation().col(2);
            EXPECT_LT((centre - centre0).norm(), 1e-9);
          }
          if (traj == "roam" && k > 0) {
            const Eigen::Vector3d step = p.t - poses[k - 1].t;
            EXPECT_LT(step.norm(), 0.105);
            if (scene_name == "room") {
              EXPECT_GT(step.norm(), 0.095);
            }
            EXPECT_GT(step.normalized().dot(R.col(2)), std::cos(0.35));  // heading follows the path
          }
        }
      }
    }
  }
}

TEST(SynthTrajectory, DeterministicForASeed) {
  SynthOptions o;
  o.num_frames = 30;
  const auto scene = make_scene(o);
  const auto a = make_trajectory(o, *scene), b = make_trajectory(o, *scene);
  for (std::size_t k = 0; k < a.size(); ++k) {
    EXPECT_EQ(a[k].t, b[k].t);
    EXPECT_EQ(a[k].q.coeffs(), b[k].q.coeffs());
  }
  o.seed = 9;
  const auto scene9 = make_scene(o);
  EXPECT_GT((make_trajectory(o, *scene9)[0].t - a[0].t).norm(), 1e-3);
}

TEST(SynthScene, SurfaceSamplesLieOnSurfaces) {
  const auto scene = make_scene(tiny(7));
  std::vector<Eigen::Vector3d> p1, p2;
  std::vector<Eigen::Vector3f> c1, c2;
  scene->sample_surface(500, 11, &p1, &c1);
  scene->sample_surface(500, 11, &p2, &c2);
  ASSERT_EQ(p1.size(), 500u);
  ASSERT_EQ(c1.size(), 500u);
  EXPECT_TRUE(p1 == p2);
  EXPECT_TRUE(c1 == c2);
  double spread = 0;
  for (std::size_t k = 0; k < p1.size(); ++k) {
    EXPECT_NEAR(scene->clearance(p1[k]), 0.0, 1e-9);
    EXPECT_GE(c1[k].minCoeff(), 0.0f);
    EXPECT_LE(c1[k].maxCoeff(), 1.0f);
    spread += (c1[k] - c1[0]).norm();
  }
  EXPECT_GT(spread / 500, 0.05);  // colours vary
}

TEST(SynthScene, SeedsChangeTheLayoutAndWallsDiffer) {
  const auto a = make_scene(tiny(0)), b = make_scene(tiny(1));
  // Sideways rays from the centre hit the four walls (or boxes) with distinct surfaces.
  const Eigen::Vector3d c(4.0, 3.0, 2.8);  // above every box
  std::set<int> surfaces;
  const Eigen::Vector3d dirs[4] = {{1, 0, 0}, {-1, 0, 0}, {0, 1, 0}, {0, -1, 0}};
  for (const Eigen::Vector3d& d : dirs)
    surfaces.insert(a->intersect(c, d).surface);
  EXPECT_EQ(surfaces.size(), 4u);
  int different = 0;
  for (int k = 0; k < 64; ++k) {
    const double ang = 2 * kPi<double> * k / 64;
    const Eigen::Vector3d d(std::cos(ang), std::sin(ang), -0.3);
    different += std::fabs(a->trace_range({4, 3, 1}, d.normalized()) - b->trace_range({4, 3, 1}, d.normalized())) > 1e-6;
  }
  EXPECT_GT(different, 0);
}

TEST(SynthScene, TexturesAreRichEnoughForOrb) {
  SynthOptions o;
  o.width = 512;
  o.num_frames = 2;
  for (const std::string scene_name : {"room", "corridor"}) {
    o.scene = scene_name;
    const auto scene = make_scene(o);
    const auto poses = make_trajectory(o, *scene);
    cv::Mat f0, f1, g0, g1;
    render_erp(*scene, poses[0], 512, 1, 0, &f0, nullptr);
    render_erp(*scene, poses[1], 512, 1, 0, &f1, nullptr);
    cv::cvtColor(f0, g0, cv::COLOR_BGR2GRAY);
    cv::cvtColor(f1, g1, cv::COLOR_BGR2GRAY);
    auto orb = cv::ORB::create(1000);
    std::vector<cv::KeyPoint> k0, k1;
    cv::Mat d0, d1;
    orb->detectAndCompute(g0, cv::noArray(), k0, d0);
    orb->detectAndCompute(g1, cv::noArray(), k1, d1);
    EXPECT_GT(k0.size(), 700u) << scene_name;
    // Consecutive frames (0.1 m apart) match well: ratio test + small image motion.
    cv::BFMatcher matcher(cv::NORM_HAMMING);
    std::vector<std::vector<cv::DMatch>> knn;
    matcher.knnMatch(d0, d1, knn, 2);
    int good = 0;
    for (const auto& m : knn)
      if (m.size() == 2 && m[0].distance < 0.75f * m[1].distance &&
          cv::norm(k0[m[0].queryIdx].pt - k1[m[0].trainIdx].pt) < 20)
        ++good;
    EXPECT_GT(good, 250) << scene_name;
  }
}

// The `odgs` executable sits next to the tests folder of the build tree.
std::string odgs_binary() {
  std::error_code ec;
  const fs::path self = fs::read_symlink("/proc/self/exe", ec);
  if (ec) return "";
  const fs::path p = self.parent_path().parent_path() / "odgs";
  return fs::exists(p) ? p.string() : "";
}

TEST(SynthCommand, WritesALogAndRejectsBadValues) {
  const std::string odgs = odgs_binary();
  if (odgs.empty()) GTEST_SKIP() << "odgs executable not built next to the tests";
  TempDir dir;
  const std::string out = dir.str("log");
  const std::string err = dir.str("err.txt");
  const std::string ok_cmd = odgs + " synth --out " + out + " --width 32 --frames 3 --persp-every 0 2>" + err + " >/dev/null";
  ASSERT_EQ(std::system(ok_cmd.c_str()), 0);
  EXPECT_EQ(read_log(out).frames.size(), 3u);
  EXPECT_NE(read_bytes(err).find("synth: frame 3/3"), std::string::npos);
  const std::string bad_cmd = odgs + " synth --out " + dir.str("bad") + " --scene cave 2>" + err + " >/dev/null";
  EXPECT_EQ(WEXITSTATUS(std::system(bad_cmd.c_str())), 1);  // an input error, not an internal one (3)
  EXPECT_NE(read_bytes(err).find("scene"), std::string::npos);
  const std::string bad_width = odgs + " synth --out " + dir.str("bad") + " --width 33 2>" + err + " >/dev/null";
  EXPECT_EQ(WEXITSTATUS(std::system(bad_width.c_str())), 1);
  EXPECT_NE(read_bytes(err).find("width"), std::string::npos);
}

}  // namespace
// points3d.ply stands in for an SfM cloud: training-frame pixels back-projected onto the
// surfaces (within the +-1 cm noise), coloured, none from held-out frames' private views.
TEST(SynthLog, SparsePointCloudLiesOnTheSurfaces) {
  TempDir dir;
  SynthOptions o = tiny();
  o.sparse_points = 300;
  write_synth_log(dir.str(), o);
  const std::string ply = read_bytes(dir.str("points3d.ply"));
  const std::string end = "end_header\n";
  const auto header_end = ply.find(end);
  ASSERT_NE(header_end, std::string::npos);
  const std::string header = ply.substr(0, header_end);
  EXPECT_NE(header.find("format binary_little_endian 1.0"), std::string::npos);
  EXPECT_NE(header.find("element vertex 300"), std::string::npos);
  const std::size_t record = 3 * sizeof(float) + 3;
  ASSERT_EQ(ply.size() - header_end - end.size(), 300 * record);
  const auto scene = make_scene(o);
  const char* p = ply.data() + header_end + end.size();
  int near_surface = 0;
  for (int i = 0; i < 300; ++i, p += record) {
    float xyz[3];
    std::memcpy(xyz, p, sizeof xyz);
    const double c = std::abs(scene->clearance(Eigen::Vector3d(xyz[0], xyz[1], xyz[2])));
    near_surface += c < 0.011;
  }
  EXPECT_GE(near_surface, 295);  // clearance is approximate at box edges

  // Every point comes from a training frame (not each 8th, the trainer's hold-out): it lies
  // within the noise (+-1 cm per axis) of the ray through a pixel centre of that frame, at
  // that pixel's range, with that pixel's colour. By chance a point fits a frame it did not
  // come from about 1 time in 10^3 (range and colour must both agree).
  const Log360 log = read_log(dir.str());
  ASSERT_EQ(log.frames.size(), 5u);
  std::vector<Frame> frames;
  for (std::size_t k = 0; k < log.frames.size(); ++k) frames.push_back(log.load_frame(k, true));
  const Equirectangular erp(o.width, o.width / 2);
  const double noise = 0.01 * std::sqrt(3.0) + 0.001;  // + depth PNG millimetres
  auto fits = [&](const Eigen::Vector3d& X, const unsigned char rgb[3], const Frame& f) {
    const Eigen::Vector3d Xc = f.ground_truth->inverse() * X;
    Eigen::Vector2d px;
    if (!erp.project(Xc, &px)) return false;
    // The noise can move the point into a neighbouring pixel: try the 3 x 3 around it.
    for (int dj = -1; dj <= 1; ++dj)
      for (int di = -1; di <= 1; ++di) {
        const int i = ((static_cast<int>(std::floor(px.x())) + di) % o.width + o.width) % o.width;
        const int j = std::clamp(static_cast<int>(std::floor(px.y())) + dj, 0, o.width / 2 - 1);
        const Eigen::Vector3d b = erp.unproject({i + 0.5, j + 0.5});
        const double range = f.depth.at<float>(j, i);
        const cv::Vec3b c = f.image.at<cv::Vec3b>(j, i);
        if ((Xc - b * Xc.dot(b)).norm() <= noise && std::abs(Xc.dot(b) - range) <= noise && c[2] == rgb[0] &&
            c[1] == rgb[1] && c[0] == rgb[2])
          return true;
      }
    return false;
  };
  int from_training = 0, fits_held_out_only = 0;
  p = ply.data() + header_end + end.size();
  for (int i = 0; i < 300; ++i, p += record) {
    float xyz[3];
    unsigned char rgb[3];
    std::memcpy(xyz, p, sizeof xyz);
    std::memcpy(rgb, p + sizeof xyz, 3);
    const Eigen::Vector3d X(xyz[0], xyz[1], xyz[2]);
    bool training = false;
    for (std::size_t k = 0; k < frames.size(); ++k)
      if (k % 8 != 0) training |= fits(X, rgb, frames[k]);
    from_training += training;
    fits_held_out_only += !training && fits(X, rgb, frames[0]);
  }
  EXPECT_GE(from_training, 297);
  EXPECT_EQ(fits_held_out_only, 0);
  o.sparse_points = 0;
  TempDir none;
  write_synth_log(none.str(), o);
  EXPECT_FALSE(fs::exists(none.str("points3d.ply")));
}

}  // namespace odgs::synth
