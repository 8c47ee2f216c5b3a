// Replay sources: 360VO log, EuRoC folder, folder + timestamps.txt, MJPEG video; both modes.
#include <gtest/gtest.h>

#include <chrono>
#include <filesystem>
#include <opencv2/videoio.hpp>
#include <thread>

#include "capture_test_util.h"
#include "odgs/capture/error.h"
#include "odgs/capture/euroc.h"
#include "odgs/capture/replay_source.h"
#include "odgs/synth/synth.h"

namespace odgs {
namespace {

namespace fs = std::filesystem;
using test::ScopedDir;

constexpr int kW = 64, kH = 32;

std::string error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const InputError& e) {
    return e.what();
  }
  return "(no InputError)";
}

std::vector<Frame> drain(FrameSource& src) {
  std::vector<Frame> out;
  while (auto f = src.next()) out.push_back(*f);
  return out;
}

// EuRoC folder with n JPEG frames 50 ms apart starting at 1.5e18 ns... (monotonic-like 1000 s).
void write_euroc(const std::string& root, int n, std::int64_t period_ns = 50'000'000) {
  const std::string cam = root + "/mav0/cam0";
  fs::create_directories(cam + "/data");
  std::ofstream csv(cam + "/data.csv");
  csv << "#timestamp [ns],filename\n";
  for (int k = 0; k < n; ++k) {
    const std::int64_t ns = 1'000'000'000'000LL + k * period_ns;
    cv::imwrite(cam + "/data/" + std::to_string(ns) + ".jpg", test::test_image(kW, kH, k));
    csv << ns << "," << ns << ".jpg\n";
  }
}

TEST(Replay, LogDeterministicKeepsOrderTimestampsAndPoses) {
  ScopedDir dir("log");
  LogWriter w(dir.str());
  for (int k = 0; k < 4; ++k) {
    Pose p;
    p.t = Eigen::Vector3d(k, 0, 0);
    w.add_frame(test::test_image(kW, kH, k), 2.0 + 0.1 * k, p);
  }
  w.finish();
  auto src = make_log_replay(dir.str());
  const auto frames = drain(*src);
  ASSERT_EQ(frames.size(), 4u);
  for (int k = 0; k < 4; ++k) {
    EXPECT_NEAR(frames[k].timestamp, 2.0 + 0.1 * k, 1e-9);
    EXPECT_EQ(frames[k].sequence, k);
    ASSERT_TRUE(frames[k].ground_truth.has_value());
    EXPECT_NEAR(frames[k].ground_truth->t.x(), k, 1e-9);
    ASSERT_TRUE(frames[k].camera);
    EXPECT_EQ(frames[k].camera->type(), CameraType::kEquirectangular);
    EXPECT_FALSE(frames[k].gap_before);
  }
  EXPECT_EQ(src->stats().frames, 4);
  EXPECT_EQ(src->stats().end_reason, "end of recording");
}

TEST(Replay, SynthLogWithDepthDeterministicAndRealTime) {
  ScopedDir dir("synth");
  synth::SynthOptions so;
  so.width = 64;
  so.num_frames = 5;
  so.fps = 20.0;
  so.samples_per_axis = 1;
  so.persp_every = 0;
  so.threads = 1;
  synth::write_synth_log(dir.str() + "/log", so);
  ReplayOptions o;
  o.with_depth = true;
  const auto frames = drain(*make_log_replay(dir.str() + "/log", {}, o));
  ASSERT_EQ(frames.size(), 5u);
  for (int k = 0; k < 5; ++k) {
    EXPECT_NEAR(frames[k].timestamp, k / 20.0, 1e-9);
    EXPECT_TRUE(frames[k].ground_truth.has_value());
    ASSERT_EQ(frames[k].depth.type(), CV_32F);
    EXPECT_GT(cv::countNonZero(frames[k].depth > 0.1f), 0);
  }
  // Real time at 4x: 4 intervals of 50 ms / 4 = 50 ms minimum, same frames for a fast consumer.
  o.mode = ReplayMode::kRealTime;
  o.speed = 4.0;
  const auto t0 = std::chrono::steady_clock::now();
  const auto rt = drain(*make_log_replay(dir.str() + "/log", {}, o));
  const double elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  ASSERT_EQ(rt.size(), 5u);
  EXPECT_GE(elapsed, 0.045);
  EXPECT_LT(test::mean_abs_diff(rt[4].image, frames[4].image), 1e-9);
}

TEST(Replay, CorruptFrameInTheMiddleIsReportedAndSkipped) {
  ScopedDir dir("corrupt");
  write_euroc(dir.str(), 5);
  const auto entries = read_euroc_csv(find_euroc_camera_dir(dir.str()));
  test::write_bytes(entries[2].path, "this is not a JPEG");
  auto src = make_euroc_replay(dir.str());
  const auto frames = drain(*src);
  ASSERT_EQ(frames.size(), 4u);
  EXPECT_EQ(src->stats().corrupt, 1);
  EXPECT_FALSE(frames[1].gap_before);
  EXPECT_TRUE(frames[2].gap_before);  // the frame after the hole
  EXPECT_EQ(frames[2].sequence, 3);
  EXPECT_NEAR(frames[2].timestamp, 1000.0 + 3 * 0.05, 1e-6);
}

TEST(Replay, EurocBadInputsAreClearErrors) {
  EXPECT_NE(error_of([] { make_euroc_replay("/nonexistent/odgs/rec"); }).find("does not exist"), std::string::npos);
  ScopedDir dir("euroc_bad");
  write_euroc(dir.str(), 3);
  const auto entries = read_euroc_csv(find_euroc_camera_dir(dir.str()));
  fs::remove(entries[1].path);
  const std::string e = error_of([&] { make_euroc_replay(dir.str()); });
  EXPECT_NE(e.find("data.csv:3"), std::string::npos) << e;
  EXPECT_NE(e.find("missing"), std::string::npos) << e;
  ScopedDir empty("euroc_empty");
  EXPECT_NE(error_of([&] { make_euroc_replay(empty.str()); }).find("no mav0/cam0/data.csv"), std::string::npos);
  test::write_bytes(empty / "mav0/cam0/data.csv", "#timestamp [ns],filename\n12x,a.jpg\n");
  EXPECT_NE(error_of([&] { make_euroc_replay(empty.str()); }).find("data.csv:2: timestamp '12x'"), std::string::npos);
  // Found by the euroc_csv fuzz target: these ended in std::stoll's exceptions (exit 3).
  test::write_bytes(empty / "mav0/cam0/data.csv", "9999999999999999999,a.jpg\n");
  EXPECT_NE(error_of([&] { make_euroc_replay(empty.str()); }).find("is not an integer (out of range)"), std::string::npos);
  test::write_bytes(empty / "mav0/cam0/data.csv", "-,a.jpg\n");
  EXPECT_NE(error_of([&] { make_euroc_replay(empty.str()); }).find("timestamp '-' is not an integer"), std::string::npos);
  test::write_bytes(empty / "mav0/cam0/data.csv", "1000,../../secret.jpg\n");
  EXPECT_NE(error_of([&] { make_euroc_replay(empty.str()); }).find("must be a plain file name inside data/"),
            std::string::npos);
}

TEST(Replay, FolderWithTimestampsTxt) {
  ScopedDir dir("folder");
  std::string named, plain;
  for (int k = 0; k < 3; ++k) {
    const std::string name = "frame_" + std::to_string(k) + ".png";
    cv::imwrite(dir / name, test::test_image(kW, kH, k));
    named += std::to_string(10.0 + 0.5 * k) + " " + name + "\n";
    plain += std::to_string(1'000'000'000'000LL + 250'000'000LL * k) + "\n";  // ns, no names
  }
  test::write_bytes(dir / "timestamps.txt", "# t file\n" + named);
  auto a = drain(*make_folder_replay(dir.str()));
  ASSERT_EQ(a.size(), 3u);
  EXPECT_NEAR(a[2].timestamp, 11.0, 1e-9);
  EXPECT_EQ(a[1].name, "frame_1.png");
  test::write_bytes(dir / "timestamps.txt", plain);
  auto b = drain(*open_replay(dir.str()));  // detected from timestamps.txt
  ASSERT_EQ(b.size(), 3u);
  EXPECT_NEAR(b[2].timestamp, 1000.5, 1e-6);
  EXPECT_LT(test::mean_abs_diff(b[2].image, test::test_image(kW, kH, 2)), 1.0);
  test::write_bytes(dir / "timestamps.txt", "1.0\n2.0\n");
  EXPECT_NE(error_of([&] { make_folder_replay(dir.str()); }).find("2 timestamps for 3 images"), std::string::npos);
  test::write_bytes(dir / "timestamps.txt", "1.0 frame_0.png\n0.5 frame_1.png\n2.0 frame_2.png\n");
  EXPECT_NE(error_of([&] { make_folder_replay(dir.str()); }).find("does not increase"), std::string::npos);
  fs::remove(dir / "timestamps.txt");
  EXPECT_NE(error_of([&] { make_folder_replay(dir.str()); }).find("timestamps.txt: missing"), std::string::npos);
}

TEST(Replay, MjpegVideoUsesTheStreamPts) {
  ScopedDir dir("video");
  const std::string path = dir / "erp.avi";
  {
    cv::VideoWriter vw(path, cv::VideoWriter::fourcc('M', 'J', 'P', 'G'), 10.0, cv::Size(kW, kH));
    if (!vw.isOpened()) GTEST_SKIP() << "OpenCV has no MJPG AVI writer here";
    for (int k = 0; k < 12; ++k) vw.write(test::test_image(kW, kH, k));
  }
  auto src = make_video_replay(path);
  const auto frames = drain(*src);
  ASSERT_EQ(frames.size(), 12u);
  for (int k = 0; k < 12; ++k) {
    EXPECT_NEAR(frames[k].timestamp, 0.1 * k, 1e-6) << k;
    EXPECT_EQ(frames[k].sequence, k);
    EXPECT_LT(test::mean_abs_diff(frames[k].image, test::test_image(kW, kH, k)), 4.0) << k;
  }
  ASSERT_TRUE(frames[0].camera);
  EXPECT_EQ(frames[0].camera->width(), kW);
  EXPECT_NE(error_of([&] { make_video_replay(dir / "missing.mp4"); }).find("video file does not exist"), std::string::npos);
  test::write_bytes(dir / "junk.mp4", "not a video at all");
  EXPECT_NE(error_of([&] { make_video_replay(dir / "junk.mp4"); }).find("cannot open as a video"), std::string::npos);
}

TEST(Replay, CorruptVideoFrameInTheMiddleIsReportedAndSkipped) {
  ScopedDir dir("video_corrupt");
  const std::string path = dir / "erp.avi";
  {
    cv::VideoWriter vw(path, cv::VideoWriter::fourcc('M', 'J', 'P', 'G'), 10.0, cv::Size(kW, kH));
    if (!vw.isOpened()) GTEST_SKIP() << "OpenCV has no MJPG AVI writer here";
    for (int k = 0; k < 12; ++k) vw.write(test::test_image(kW, kH, k));
  }
  // Destroy the JPEG header of the 6th frame inside the AVI.
  std::ifstream in(path, std::ios::binary);
  std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  in.close();
  int seen = 0;
  for (std::size_t i = 0; i + 2 < bytes.size(); ++i) {
    if (static_cast<unsigned char>(bytes[i]) == 0xFF && static_cast<unsigned char>(bytes[i + 1]) == 0xD8 &&
        static_cast<unsigned char>(bytes[i + 2]) == 0xFF && seen++ == 5) {
      // Overwrite the whole JPEG (up to its EOI) so the decoder finds nothing to decode.
      const std::size_t eoi = bytes.find("\xFF\xD9", i);
      ASSERT_NE(eoi, std::string::npos);
      for (std::size_t j = i; j < eoi + 2; ++j) bytes[j] = 0x11;
      break;
    }
  }
  ASSERT_GT(seen, 5);
  test::write_bytes(path, bytes);
  ReplayOptions o;
  o.verbose = false;
  auto src = make_video_replay(path, o);
  const auto frames = drain(*src);
  ASSERT_EQ(frames.size(), 11u);
  EXPECT_EQ(src->stats().corrupt, 1);
  EXPECT_NEAR(frames[5].timestamp, 0.6, 1e-6);  // PTS of the frame after the hole
  EXPECT_TRUE(frames[5].gap_before);
  EXPECT_FALSE(frames[4].gap_before);
  EXPECT_LT(test::mean_abs_diff(frames[5].image, test::test_image(kW, kH, 6)), 4.0);
}

TEST(Replay, RealTimeFastConsumerSeesEveryFrameOnTime) {
  ScopedDir dir("rt_fast");
  write_euroc(dir.str(), 6, 30'000'000);  // 30 ms apart
  ReplayOptions o;
  o.mode = ReplayMode::kRealTime;
  auto src = make_euroc_replay(dir.str(), o);
  const auto t0 = std::chrono::steady_clock::now();
  const auto frames = drain(*src);
  const double elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  ASSERT_EQ(frames.size(), 6u);
  EXPECT_GE(elapsed, 5 * 0.030 - 0.01);  // released on their timestamps, not all at once
  for (int k = 0; k < 6; ++k) EXPECT_NEAR(frames[k].timestamp, 1000.0 + 0.03 * k, 1e-6);  // recorded stamps kept
  EXPECT_EQ(src->stats().mailbox_overwrites, 0);
}

TEST(Replay, RealTimeSlowConsumerLosesFramesLikeLive) {
  ScopedDir dir("rt_slow");
  write_euroc(dir.str(), 10, 20'000'000);  // 20 ms apart, consumer needs 70 ms per frame
  ReplayOptions o;
  o.mode = ReplayMode::kRealTime;
  o.speed = 1.0;
  auto src = make_euroc_replay(dir.str(), o);
  std::vector<Frame> got;
  while (auto f = src->next()) {
    got.push_back(*f);
    std::this_thread::sleep_for(std::chrono::milliseconds(70));
  }
  const SourceStats s = src->stats();
  EXPECT_LT(got.size(), 10u);
  EXPECT_GE(s.mailbox_overwrites, 1);
  EXPECT_EQ(static_cast<std::int64_t>(got.size()) + s.mailbox_overwrites, 10);
  bool any_gap = false;
  for (std::size_t i = 1; i < got.size(); ++i) {
    EXPECT_GT(got[i].sequence, got[i - 1].sequence);
    any_gap |= got[i].gap_before;
  }
  EXPECT_TRUE(any_gap);
  EXPECT_GT(s.max_age_s, 0.0);
}

TEST(Replay, OpenReplayDetectsTheFormat) {
  ScopedDir dir("detect");
  write_euroc(dir.str(), 2);
  EXPECT_NE(open_replay(dir.str())->describe().find("EuRoC"), std::string::npos);
  EXPECT_NE(error_of([] { open_replay("/nonexistent/x"); }).find("does not exist"), std::string::npos);
  ScopedDir other("detect_none");
  EXPECT_NE(error_of([&] { open_replay(other.str()); }).find("not a recording"), std::string::npos);
}

}  // namespace
}  // namespace odgs
