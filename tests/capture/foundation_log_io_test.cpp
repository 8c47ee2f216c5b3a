// Log and trajectory I/O round trips (capture/log_io.h, trajectory_io.h) and atomic
// file writes. Bad-input cases are in foundation_bad_input_test.cpp.
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <cmath>
#include <filesystem>
#include <opencv2/imgcodecs.hpp>
#include <random>
#include <thread>

#include "foundation_test_util.h"
#include "odgs/capture/conventions.h"
#include "odgs/capture/file_ops.h"
#include "odgs/capture/log_io.h"
#include "odgs/capture/trajectory_io.h"

namespace odgs {
namespace {

namespace fs = std::filesystem;
using foundation_test::input_error_message;
using foundation_test::read_text;
using foundation_test::TempDir;
using foundation_test::write_text;
using ::testing::HasSubstr;

cv::Mat random_image(int w, int h, std::mt19937_64& rng) {
  cv::Mat img(h, w, CV_8UC3);
  for (int j = 0; j < h; ++j)
    for (int i = 0; i < 3 * w; ++i) img.ptr<uchar>(j)[i] = static_cast<uchar>(rng() & 0xff);
  return img;
}

Pose random_pose(std::mt19937_64& rng) {
  std::normal_distribution<double> n(0.0, 1.0);
  return Pose(Eigen::Quaterniond(n(rng), n(rng), n(rng), n(rng)), Eigen::Vector3d(10 * n(rng), 10 * n(rng), n(rng)));
}

void expect_pose_near(const Pose& a, const Pose& b, double tol) {
  EXPECT_LT((a.t - b.t).cwiseAbs().maxCoeff(), tol);
  // Written coefficients are read back as-is (same sign), so compare them directly.
  EXPECT_LT((a.q.coeffs() - b.q.coeffs()).cwiseAbs().maxCoeff(), tol);
}

bool images_equal(const cv::Mat& a, const cv::Mat& b) {
  return a.size() == b.size() && a.type() == b.type() && cv::norm(a, b, cv::NORM_INF) == 0.0;
}

TEST(FoundationLogIo, WriteReadRoundTrip) {
  TempDir tmp;
  const std::string dir = tmp.str("log");
  std::mt19937_64 rng(99);
  const int W = 32, H = 16;
  std::vector<cv::Mat> images, depths;
  std::vector<Pose> poses;
  const std::vector<double> stamps = {0.0, 0.1, 0.25, 1700000000.123456};
  LogWriter writer(dir);
  for (std::size_t k = 0; k < stamps.size(); ++k) {
    images.push_back(random_image(W, H, rng));
    poses.push_back(random_pose(rng));
    cv::Mat d(H, W, CV_32FC1);
    std::uniform_real_distribution<float> r(0.3f, 60.0f);
    for (int j = 0; j < H; ++j)
      for (int i = 0; i < W; ++i) d.at<float>(j, i) = (i + j) % 7 == 0 ? 0.0f : r(rng);
    d.at<float>(0, 1) = 80.0f;  // beyond 65.535 m: clamps
    depths.push_back(d);
    EXPECT_EQ(writer.add_frame(images[k], stamps[k], poses[k], d), cv::format("%06d.png", static_cast<int>(k)));
  }
  const Pinhole vcam(12.5, 13.25, 6.0, 5.5, 12, 10);
  const cv::Mat view0 = random_image(12, 10, rng), view1 = random_image(12, 10, rng);
  const Pose vpose0 = random_pose(rng), vpose1 = random_pose(rng);
  writer.add_view("000000_front.png", view0, 0, vcam, vpose0);
  writer.add_view("000002_back.png", view1, 2, vcam, vpose1);
  writer.finish();

  const Log360 log = read_log(dir);
  EXPECT_EQ(log.root, dir);
  EXPECT_EQ(log.width, W);
  EXPECT_EQ(log.height, H);
  ASSERT_EQ(log.frames.size(), stamps.size());
  EXPECT_TRUE(log.all_frames_have_poses());
  for (std::size_t k = 0; k < stamps.size(); ++k) {
    SCOPED_TRACE(k);
    const LogFrame& lf = log.frames[k];
    EXPECT_EQ(lf.name, cv::format("%06d.png", static_cast<int>(k)));
    EXPECT_EQ(lf.frame_id, static_cast<std::int64_t>(k));
    EXPECT_NEAR(lf.timestamp, stamps[k], 1e-6);
    ASSERT_TRUE(lf.T_wc.has_value());
    expect_pose_near(*lf.T_wc, poses[k], 1e-9);
    EXPECT_FALSE(lf.depth_path.empty());

    const Frame f = log.load_frame(k, /*with_depth=*/true);
    EXPECT_TRUE(images_equal(f.image, images[k]));  // PNG: bit-exact
    EXPECT_EQ(f.sequence, static_cast<std::int64_t>(k));
    EXPECT_NEAR(f.timestamp, stamps[k], 1e-6);
    EXPECT_EQ(f.name, lf.name);
    ASSERT_TRUE(f.camera);
    EXPECT_EQ(f.camera->type(), CameraType::kEquirectangular);
    EXPECT_EQ(f.camera->width(), W);
    ASSERT_TRUE(f.ground_truth.has_value());
    expect_pose_near(*f.ground_truth, poses[k], 1e-9);
    ASSERT_EQ(f.depth.type(), CV_32FC1);
    ASSERT_EQ(f.depth.size(), depths[k].size());
    double max_err = 0;
    for (int j = 0; j < H; ++j)
      for (int i = 0; i < W; ++i) {
        const float want = std::min(depths[k].at<float>(j, i), 65.535f);
        max_err = std::max(max_err, std::abs(static_cast<double>(f.depth.at<float>(j, i)) - want));
        if (depths[k].at<float>(j, i) == 0.0f) {
          EXPECT_EQ(f.depth.at<float>(j, i), 0.0f);
        }
      }
    EXPECT_LE(max_err, 0.0005 + 1e-5);  // mm quantisation
    EXPECT_TRUE(log.load_frame(k).depth.empty());  // depth only when asked
  }
  ASSERT_EQ(log.views.size(), 2u);
  const PerspectiveView& v = log.views[1];
  EXPECT_EQ(log.views[0].name, "000000_front.png");
  EXPECT_EQ(v.name, "000002_back.png");
  EXPECT_EQ(v.frame_id, 2);
  EXPECT_NEAR(v.camera.fx(), 12.5, 1e-6);
  EXPECT_NEAR(v.camera.fy(), 13.25, 1e-6);
  EXPECT_NEAR(v.camera.cx(), 6.0, 1e-6);
  EXPECT_NEAR(v.camera.cy(), 5.5, 1e-6);
  EXPECT_EQ(v.camera.width(), 12);
  EXPECT_EQ(v.camera.height(), 10);
  expect_pose_near(log.views[0].T_wc, vpose0, 1e-9);
  expect_pose_near(v.T_wc, vpose1, 1e-9);
  EXPECT_TRUE(images_equal(read_image_checked(log.views[0].image_path), view0));
  EXPECT_TRUE(images_equal(read_image_checked(v.image_path, 12, 10), view1));
}

TEST(FoundationLogIo, LogWithoutGroundTruth) {
  TempDir tmp;
  const std::string dir = tmp.str("log");
  std::mt19937_64 rng(1);
  LogWriter writer(dir);
  for (int k = 0; k < 3; ++k) writer.add_frame(random_image(8, 4, rng), 123.0 + k, std::nullopt);
  writer.finish();
  EXPECT_FALSE(fs::exists(tmp.str("log/gt.txt")));
  EXPECT_FALSE(fs::exists(tmp.str("log/depth")));
  // Without poses the times go to timestamps.txt and come back.
  ASSERT_TRUE(fs::exists(tmp.str("log/timestamps.txt")));
  LogReadOptions opt;
  opt.fps_without_gt = 4.0;
  const Log360 log = read_log(dir, opt);
  ASSERT_EQ(log.frames.size(), 3u);
  EXPECT_FALSE(log.all_frames_have_poses());
  EXPECT_TRUE(log.views.empty());
  for (int k = 0; k < 3; ++k) {
    EXPECT_NEAR(log.frames[k].timestamp, 123.0 + k, 1e-9);
    EXPECT_FALSE(log.frames[k].T_wc.has_value());
    EXPECT_TRUE(log.frames[k].depth_path.empty());
  }
  // Without any time file: index / fps_without_gt.
  fs::remove(tmp.str("log/timestamps.txt"));
  const Log360 bare = read_log(dir, opt);
  for (int k = 0; k < 3; ++k) EXPECT_DOUBLE_EQ(bare.frames[k].timestamp, k / 4.0);
  LogReadOptions bad_fps;
  bad_fps.fps_without_gt = 0;
  EXPECT_THAT(input_error_message([&] { read_log(dir, bad_fps); }), HasSubstr("fps_without_gt must be"));
  opt.require_poses = true;
  const std::string msg = input_error_message([&] { read_log(dir, opt); });
  EXPECT_THAT(msg, HasSubstr(tmp.str("log/gt.txt")));
  EXPECT_THAT(msg, HasSubstr("no pose for image 000000.png"));
}

TEST(FoundationLogIo, MixedPosedAndUnposedFramesKeepAllTimes) {
  TempDir tmp;
  const std::string dir = tmp.str("log");
  std::mt19937_64 rng(11);
  LogWriter writer(dir);
  const Pose p1 = random_pose(rng);
  writer.add_frame(random_image(8, 4, rng), 5.0, std::nullopt);
  writer.add_frame(random_image(8, 4, rng), 5.5, p1);
  writer.add_frame(random_image(8, 4, rng), 7.25, std::nullopt);
  writer.finish();
  const Log360 log = read_log(dir);
  ASSERT_EQ(log.frames.size(), 3u);
  EXPECT_DOUBLE_EQ(log.frames[0].timestamp, 5.0);
  EXPECT_DOUBLE_EQ(log.frames[1].timestamp, 5.5);
  EXPECT_DOUBLE_EQ(log.frames[2].timestamp, 7.25);
  EXPECT_FALSE(log.frames[0].T_wc);
  ASSERT_TRUE(log.frames[1].T_wc);
  expect_pose_near(*log.frames[1].T_wc, p1, 1e-9);
}

TEST(FoundationLogIo, WriterRejectsFramesTheReaderWouldReject) {
  TempDir tmp;
  std::mt19937_64 rng(12);
  LogWriter writer(tmp.str("log"));
  EXPECT_THAT(input_error_message([&] { writer.add_frame(random_image(9, 4, rng), 0.0, std::nullopt); }),
              HasSubstr("000000.png: ERP image must be non-empty with width = 2 x height, got 9x4"));
  EXPECT_THAT(input_error_message([&] { writer.add_frame(cv::Mat(), 0.0, std::nullopt); }), HasSubstr("got 0x0"));
  writer.add_frame(random_image(8, 4, rng), 1.0, std::nullopt);
  EXPECT_THAT(input_error_message([&] { writer.add_frame(random_image(16, 8, rng), 2.0, std::nullopt); }),
              HasSubstr("image is 16x8, the log's first frame is 8x4"));
  EXPECT_THAT(input_error_message([&] { writer.add_frame(random_image(8, 4, rng), 1.0, std::nullopt); }),
              HasSubstr("timestamp 1.000000 does not increase"));
  writer.add_frame(random_image(8, 4, rng), 2.0, std::nullopt);
  writer.finish();
  EXPECT_EQ(read_log(tmp.str("log")).frames.size(), 2u);
}

TEST(FoundationLogIo, HandWrittenGtWithOrderOptionCommentsAndJpg) {
  TempDir tmp;
  std::mt19937_64 rng(2);
  // Frames 10 and 20 (numeric stems, not starting at 0), one PNG, one JPG.
  fs::create_directories(tmp.path() / "images");
  ASSERT_TRUE(cv::imwrite(tmp.str("images/000010.png"), random_image(8, 4, rng)));
  ASSERT_TRUE(cv::imwrite(tmp.str("images/000020.jpg"), random_image(8, 4, rng)));
  write_text(tmp.str("readme.txt"), "not part of the log\n");
  write_text(tmp.str("images/notes.txt"), "ignored: not an image\n");
  // wxyz order, a comment line, a trailing comment, blank lines, tabs.
  write_text(tmp.str("gt.txt"),
             "# timestamp frame_id tx ty tz qw qx qy qz\n"
             "\n"
             "0.5 10 1 2 3 1 0 0 0   # identity\n"
             "0.75\t20\t-1 -2 -3 0.70710678 0 0 0.70710678\n");
  LogReadOptions opt;
  opt.quat_order = QuatOrder::kWXYZ;
  const Log360 log = read_log(tmp.str(), opt);
  ASSERT_EQ(log.frames.size(), 2u);
  EXPECT_EQ(log.frames[0].frame_id, 10);
  EXPECT_EQ(log.frames[1].frame_id, 20);
  EXPECT_EQ(log.frames[1].name, "000020.jpg");
  EXPECT_DOUBLE_EQ(log.frames[0].timestamp, 0.5);
  EXPECT_DOUBLE_EQ(log.frames[1].timestamp, 0.75);
  ASSERT_TRUE(log.frames[1].T_wc);
  // 90 deg about z (w first): x -> y.
  EXPECT_LT((log.frames[1].T_wc->q * Eigen::Vector3d(1, 0, 0) - Eigen::Vector3d(0, 1, 0)).norm(), 1e-7);
  EXPECT_LT((log.frames[1].T_wc->t - Eigen::Vector3d(-1, -2, -3)).norm(), 1e-15);
  EXPECT_EQ(log.load_frame(1).image.type(), CV_8UC3);
  // Read as xyzw the same identity row "1 0 0 0" is a 180 deg turn about x.
  const Log360 as_xyzw = read_log(tmp.str());
  EXPECT_NEAR(rotation_angle(as_xyzw.frames[0].T_wc->q, Eigen::Quaterniond::Identity()), kPi<double>, 1e-12);
}

TEST(FoundationLogIo, NonNumericStemsUseTheIndex) {
  TempDir tmp;
  std::mt19937_64 rng(3);
  fs::create_directories(tmp.path() / "images");
  for (const char* name : {"b.png", "a.png", "c.png"}) ASSERT_TRUE(cv::imwrite(tmp.str(std::string("images/") + name), random_image(8, 4, rng)));
  const Log360 log = read_log(tmp.str());
  ASSERT_EQ(log.frames.size(), 3u);
  EXPECT_EQ(log.frames[0].name, "a.png");  // sorted by name
  EXPECT_EQ(log.frames[2].name, "c.png");
  EXPECT_EQ(log.frames[2].frame_id, 2);
}

TEST(FoundationTum, WriteReadRoundTrip) {
  TempDir tmp;
  std::mt19937_64 rng(4);
  std::vector<StampedPose> poses;
  for (int k = 0; k < 50; ++k) poses.push_back({1000.0 + 0.033333 * k, random_pose(rng)});
  const std::string path = tmp.str("traj.tum");
  write_tum(path, poses);
  const std::vector<StampedPose> back = read_tum(path);
  ASSERT_EQ(back.size(), poses.size());
  for (std::size_t k = 0; k < poses.size(); ++k) {
    EXPECT_NEAR(back[k].timestamp, poses[k].timestamp, 1e-6);
    expect_pose_near(back[k].T_wc, poses[k].T_wc, 1e-9);
  }
  EXPECT_THAT(read_text(path), HasSubstr("# timestamp tx ty tz qx qy qz qw"));
  // Empty trajectory: header only, reads back empty.
  write_tum(path, {});
  EXPECT_TRUE(read_tum(path).empty());
}

TEST(FoundationTum, QuaternionOrderOption) {
  TempDir tmp;
  const std::string path = tmp.str("t.txt");
  write_text(path, "0 1 2 3 0.70710678 0 0 0.70710678\n1 1 2 3 0 0 0 1\n");
  const auto xyzw = read_tum(path);
  const auto wxyz = read_tum(path, QuatOrder::kWXYZ);
  ASSERT_EQ(xyzw.size(), 2u);
  // xyzw: row 1 is 90 deg about x; wxyz: 90 deg about z.
  EXPECT_LT((xyzw[0].T_wc.q * Eigen::Vector3d(0, 1, 0) - Eigen::Vector3d(0, 0, 1)).norm(), 1e-7);
  EXPECT_LT((wxyz[0].T_wc.q * Eigen::Vector3d(1, 0, 0) - Eigen::Vector3d(0, 1, 0)).norm(), 1e-7);
  EXPECT_LT((xyzw[0].T_wc.t - Eigen::Vector3d(1, 2, 3)).norm(), 1e-15);
}

TEST(FoundationAtomicFile, ReplacesContentAndLeavesNoTempFile) {
  TempDir tmp;
  const std::string path = tmp.str("map.txt");
  write_file_atomic(path, "first\n");
  EXPECT_EQ(read_text(path), "first\n");
  write_file_atomic(path, "second, longer content\n");
  EXPECT_EQ(read_text(path), "second, longer content\n");
  write_file_atomic(path, "");
  EXPECT_EQ(read_text(path), "");
  const std::string big(1 << 20, 'x');
  write_file_atomic(path, big);
  EXPECT_EQ(read_text(path), big);
  int entries = 0;
  for (const auto& e : fs::directory_iterator(tmp.path())) {
    ++entries;
    EXPECT_EQ(e.path().filename(), "map.txt");
  }
  EXPECT_EQ(entries, 1);
  // Relative path (no parent directory component) goes to the cwd.
  const fs::path cwd = fs::current_path();
  fs::current_path(tmp.path());
  write_file_atomic("rel.txt", "r");
  fs::current_path(cwd);
  EXPECT_EQ(read_text(tmp.str("rel.txt")), "r");
}

TEST(FoundationAtomicFile, MissingDirectoryNamesTheFile) {
  TempDir tmp;
  const std::string path = tmp.str("no/such/dir/out.json");
  EXPECT_THAT(input_error_message([&] { write_file_atomic(path, "x"); }), HasSubstr(tmp.str("no/such/dir")));
  EXPECT_FALSE(fs::exists(path));
}

TEST(FoundationAtomicFile, FailedTempWriteKeepsOldFile) {
  // Root ignores permissions, so make the temp write fail with a file-size limit:
  // writes past RLIMIT_FSIZE fail with EFBIG (SIGXFSZ ignored).
  TempDir tmp;
  const std::string path = tmp.str("state.json");
  write_file_atomic(path, "old content\n");
  rlimit old_limit{};
  ASSERT_EQ(getrlimit(RLIMIT_FSIZE, &old_limit), 0);
  if (old_limit.rlim_max != RLIM_INFINITY && old_limit.rlim_max < 1024) GTEST_SKIP() << "hard file-size limit too low";
  auto old_handler = signal(SIGXFSZ, SIG_IGN);
  rlimit small = old_limit;
  small.rlim_cur = 1024;
  ASSERT_EQ(setrlimit(RLIMIT_FSIZE, &small), 0);
  std::string msg;
  try {
    write_file_atomic(path, std::string(8192, 'n'));
  } catch (const InputError& e) {
    msg = e.what();
  }
  setrlimit(RLIMIT_FSIZE, &old_limit);
  signal(SIGXFSZ, old_handler);
  EXPECT_THAT(msg, HasSubstr("write failed"));
  EXPECT_THAT(msg, HasSubstr("state.json"));
  EXPECT_EQ(read_text(path), "old content\n");
  int entries = 0;
  for (const auto& e : fs::directory_iterator(tmp.path())) {
    ++entries;
    EXPECT_EQ(e.path().filename(), "state.json");  // the temp file was removed
  }
  EXPECT_EQ(entries, 1);
}

// Issue 11: a kill during a save left ".map.ply.tmp.PID.N" forever, and write errors named
// the temp file instead of the file being written.
TEST(FoundationAtomicFile, TempFilesOfKilledWritersAreRemovedAndErrorsNameTheTarget) {
  TempDir tmp;
  const std::string path = tmp.str("map.ply");
  // A pid that is certainly gone: a child that has exited and been reaped.
  const pid_t child = fork();
  if (child == 0) _exit(0);
  ASSERT_GT(child, 0);
  int status = 0;
  ASSERT_EQ(waitpid(child, &status, 0), child);
  const std::string stale = tmp.str(".map.ply.tmp." + std::to_string(child) + ".0");
  const std::string live = tmp.str(".map.ply.tmp." + std::to_string(getppid()) + ".0");  // our parent: alive
  const std::string other = tmp.str(".other.ply.tmp." + std::to_string(child) + ".0");   // another target
  for (const auto& f : {stale, live, other}) write_text(f, "partial");
  write_file_atomic(path, "new map\n");
  EXPECT_EQ(read_text(path), "new map\n");
  EXPECT_FALSE(fs::exists(stale)) << "the dead writer's temp file stays";
  EXPECT_TRUE(fs::exists(live)) << "a live writer's temp file was removed";
  EXPECT_TRUE(fs::exists(other)) << "another file's temp file was removed";
  // An unwritable target (its folder is a file) is named in the error.
  const std::string bad = tmp.str("map.ply/inner.txt");
  EXPECT_THAT(input_error_message([&] { write_file_atomic(bad, "x"); }), HasSubstr(bad + ": cannot write"));
}

// Fault injection (issue 11): disk full part-way, EIO from fsync, a failing rename. Each keeps
// the previous file byte for byte, leaves no temp file and no open descriptor, and names the
// target and the system's reason. Short writes (a pipe-like kernel) still land whole.
namespace faults {
std::size_t written = 0;  // bytes the fake write accepted in this save
ssize_t disk_full_after_16_bytes(int fd, const void* p, std::size_t n) {
  if (written >= 16) return errno = ENOSPC, -1;
  const std::size_t k = std::min<std::size_t>(n, 16 - written);
  written += k;
  return ::write(fd, p, k);
}
ssize_t at_most_7_bytes(int fd, const void* p, std::size_t n) { return ::write(fd, p, std::min<std::size_t>(n, 7)); }
int fsync_eio(int) { return errno = EIO, -1; }
int rename_exdev(const char*, const char*) { return errno = EXDEV, -1; }
std::size_t open_descriptors() {
  return static_cast<std::size_t>(std::distance(fs::directory_iterator("/proc/self/fd"), fs::directory_iterator()));
}
}  // namespace faults

TEST(FoundationAtomicFile, InjectedFaultsKeepThePreviousFile) {
  TempDir tmp;
  const std::string path = tmp.str("map.ply");
  const std::string old_map(1000, 'o'), new_map(5000, 'n');
  write_file_atomic(path, old_map);
  const FileOps real = file_ops();
  struct Case {
    const char* name;
    FileOps ops;
    const char* reason;
  };
  const Case cases[] = {
      {"disk full", {&faults::disk_full_after_16_bytes, real.fsync, real.rename}, "No space left on device"},
      {"fsync EIO", {real.write, &faults::fsync_eio, real.rename}, "Input/output error"},
      {"rename EXDEV", {real.write, real.fsync, &faults::rename_exdev}, "Invalid cross-device link"},
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(c.name);
    faults::written = 0;
    const std::size_t fds = faults::open_descriptors();
    std::string msg;
    {
      ScopedFileOps inject(c.ops);
      msg = input_error_message([&] { write_file_atomic(path, new_map); });
    }
    EXPECT_THAT(msg, HasSubstr(path));
    EXPECT_THAT(msg, HasSubstr(c.reason));
    EXPECT_EQ(read_text(path), old_map);
    EXPECT_EQ(faults::open_descriptors(), fds) << "a descriptor leaked";
    std::size_t entries = 0;
    for (const auto& e : fs::directory_iterator(tmp.path())) {
      ++entries;
      EXPECT_EQ(e.path().filename(), "map.ply");
    }
    EXPECT_EQ(entries, 1u);
  }
  {
    ScopedFileOps inject({&faults::at_most_7_bytes, real.fsync, real.rename});
    write_file_atomic(path, new_map);
  }
  EXPECT_EQ(read_text(path), new_map);
  EXPECT_EQ(file_ops().write, real.write);  // the scope restored the real calls
}

TEST(FoundationAtomicFile, ConcurrentWritersOfOnePathNeverMix) {
  // Several threads of one process save the same file: each save must land whole
  // (the temp name must differ per call, not only per process).
  TempDir tmp;
  const std::string path = tmp.str("shared.txt");
  std::vector<std::string> contents;
  for (int t = 0; t < 4; ++t) contents.push_back(std::string(200000 + 1000 * t, static_cast<char>('a' + t)));
  std::atomic<int> failures{0};
  std::vector<std::thread> threads;
  for (int t = 0; t < 4; ++t) {
    threads.emplace_back([&, t] {
      for (int k = 0; k < 5; ++k) {
        try {
          write_file_atomic(path, contents[t]);
        } catch (const std::exception&) {
          ++failures;
        }
      }
    });
  }
  for (auto& th : threads) th.join();
  EXPECT_EQ(failures.load(), 0);
  const std::string final_content = read_text(path);
  EXPECT_NE(std::find(contents.begin(), contents.end(), final_content), contents.end());
  int entries = 0;
  for (const auto& e : fs::directory_iterator(tmp.path())) {
    (void)e;
    ++entries;
  }
  EXPECT_EQ(entries, 1);
}

}  // namespace
}  // namespace odgs
