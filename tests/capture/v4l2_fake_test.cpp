// The V4L2 backend against a scripted fake driver: every error path of capture.md §2.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "capture_test_util.h"
#include "fake_v4l2_device.h"
#include "odgs/capture/error.h"
#include "odgs/capture/replay_source.h"
#include "odgs/capture/stream_recorder.h"
#include "odgs/capture/v4l2_capture.h"
#include "odgs/capture/v4l2_devices.h"
#include "odgs/capture/v4l2_source.h"

namespace odgs {
namespace {

using test::FakeV4l2Device;
using Ev = FakeV4l2Device::Event;

constexpr int kW = 128, kH = 64;

std::shared_ptr<FakeV4l2Device> make_device() {
  auto d = std::make_shared<FakeV4l2Device>();
  d->modes = {{V4L2_PIX_FMT_MJPEG, kW, kH}, {V4L2_PIX_FMT_MJPEG, 64, 32}, {V4L2_PIX_FMT_YUYV, kW, kH}};
  return d;
}

V4l2Options options_for(const FakeV4l2Device& d) {
  V4l2Options o;
  o.device = d.path;
  o.width = kW;
  o.height = kH;
  o.fps = 30;
  o.verbose = false;
  return o;
}

std::vector<std::uint8_t> jpeg(int k) { return test::jpeg_bytes(test::test_image(kW, kH, k)); }

// Grabs until `n` frames arrived or `max_calls` grab() calls were made.
std::vector<RawFrame> grab_frames(V4l2Capture& cap, int n, int max_calls = 200) {
  std::vector<RawFrame> out;
  for (int i = 0; i < max_calls && static_cast<int>(out.size()) < n; ++i) {
    RawFrame r;
    if (cap.grab(&r) == GrabStatus::kFrame) out.push_back(r);
  }
  return out;
}

TEST(V4l2Fake, NegotiatesAdjustedSizeAndAcceptsFewerBuffers) {
  auto dev = make_device();
  dev->max_buffers = 2;
  dev->max_fps = 15;
  V4l2Options o = options_for(*dev);
  o.width = 130;  // not offered: the driver snaps to 128x64
  o.height = 66;
  V4l2Capture cap(*dev, o);
  cap.open();
  EXPECT_EQ(cap.format().pixel_format, kFourccMJPG);
  EXPECT_EQ(cap.format().width, kW);
  EXPECT_EQ(cap.format().height, kH);
  EXPECT_TRUE(cap.format().size_adjusted);
  EXPECT_EQ(cap.format().buffers_granted, 2);
  EXPECT_NEAR(cap.format().fps, 15.0, 1e-9);  // read back with G_PARM
  EXPECT_EQ(dev->queued(), 2u);
  for (int k = 0; k < 5; ++k) dev->script.push_back(FakeV4l2Device::frame(jpeg(k)));
  const auto frames = grab_frames(cap, 5);
  ASSERT_EQ(frames.size(), 5u);
  EXPECT_EQ(frames[3].data, jpeg(3));  // bytes unchanged
  EXPECT_LE(dev->max_outstanding, 1);  // every buffer was requeued before the next dequeue
  EXPECT_EQ(dev->queued(), 2u);
  const cv::Mat img = decode_raw_frame(frames[2]);
  ASSERT_FALSE(img.empty());
  EXPECT_LT(test::mean_abs_diff(img, test::test_image(kW, kH, 2)), 3.0);
  cap.close();
  EXPECT_EQ(dev->mapped, 0);
  EXPECT_TRUE(dev->fds.empty());
}

TEST(V4l2Fake, GetFormatFailureFallsBackToSetFormatAnswer) {
  auto dev = make_device();
  dev->g_fmt_einval = true;  // v4l2loopback quirk
  V4l2Capture cap(*dev, options_for(*dev));
  cap.open();
  EXPECT_EQ(cap.format().width, kW);
}

TEST(V4l2Fake, RejectsFormatTheDeviceDoesNotOffer) {
  auto dev = make_device();
  dev->modes = {{V4L2_PIX_FMT_YUYV, kW, kH}};
  V4l2Capture cap(*dev, options_for(*dev));
  try {
    cap.open();
    FAIL() << "expected InputError";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("offers: YUYV"), std::string::npos) << e.what();
  }
  EXPECT_TRUE(dev->fds.empty());
}

TEST(V4l2Fake, RejectsMetadataNode) {
  auto dev = make_device();
  dev->device_caps = V4L2_CAP_META_CAPTURE | V4L2_CAP_STREAMING;
  V4l2Capture cap(*dev, options_for(*dev));
  try {
    cap.open();
    FAIL() << "expected InputError";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("metadata node"), std::string::npos) << e.what();
  }
}

TEST(V4l2Fake, MissingDeviceIsAClearError) {
  auto dev = make_device();
  V4l2Options o = options_for(*dev);
  o.device = "/dev/v4l/by-id/usb-Nothing-video-index0";
  V4l2Capture cap(*dev, o);
  try {
    cap.open();
    FAIL() << "expected InputError";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("no such device"), std::string::npos) << e.what();
  }
}

TEST(V4l2Fake, EnospcAtStreamonIsReportedAsBandwidth) {
  auto dev = make_device();
  dev->enospc_streamons = 1;
  V4l2Capture cap(*dev, options_for(*dev));
  try {
    cap.open();
    FAIL() << "expected InputError";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("ENOSPC"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("USB bandwidth"), std::string::npos) << e.what();
  }
  EXPECT_EQ(dev->mapped, 0);
  EXPECT_TRUE(dev->fds.empty());
}

TEST(V4l2Fake, EagainAndPollTimeoutsThenStreamRestart) {
  auto dev = make_device();
  V4l2Options o = options_for(*dev);
  o.timeouts_before_restart = 3;
  V4l2Capture cap(*dev, o);
  cap.open();
  dev->script = {FakeV4l2Device::frame(jpeg(0)), FakeV4l2Device::of(Ev::kEagain), FakeV4l2Device::of(Ev::kPollTimeout),
                 FakeV4l2Device::of(Ev::kPollTimeout), FakeV4l2Device::of(Ev::kPollTimeout), FakeV4l2Device::frame(jpeg(1))};
  const auto frames = grab_frames(cap, 2, 10);
  ASSERT_EQ(frames.size(), 2u);
  EXPECT_EQ(cap.counters().eagain, 1);
  EXPECT_EQ(cap.counters().poll_timeouts, 3);
  EXPECT_EQ(cap.counters().stream_restarts, 1);
  EXPECT_EQ(dev->streamons, 2);
  EXPECT_EQ(frames[1].sequence, 0);  // the restarted stream counts from 0 again: not a drop
  EXPECT_EQ(cap.counters().driver_drops, 0);
}

TEST(V4l2Fake, SequenceGapsCountAsDriverDrops) {
  auto dev = make_device();
  V4l2Capture cap(*dev, options_for(*dev));
  cap.open();
  const long long seqs[] = {0, 1, 4, 5, 9};
  for (int k = 0; k < 5; ++k) {
    Ev e = FakeV4l2Device::frame(jpeg(k));
    e.sequence = seqs[k];
    dev->script.push_back(e);
  }
  const auto frames = grab_frames(cap, 5);
  ASSERT_EQ(frames.size(), 5u);
  EXPECT_EQ(cap.counters().driver_drops, 2 + 3);
  EXPECT_FALSE(frames[1].gap_before());
  EXPECT_EQ(frames[2].lost_before, 2);
  EXPECT_TRUE(frames[2].gap_before());
  EXPECT_FALSE(frames[3].gap_before());
  EXPECT_EQ(frames[4].lost_before, 3);
}

TEST(V4l2Fake, RejectsErrorFlaggedEmptyAndTruncatedBuffersAndKeepsRequeueing) {
  auto dev = make_device();
  V4l2Capture cap(*dev, options_for(*dev));
  cap.open();
  Ev flagged = FakeV4l2Device::frame(jpeg(1));
  flagged.flags = V4L2_BUF_FLAG_ERROR;
  Ev empty = FakeV4l2Device::frame(jpeg(2));
  empty.bytesused = 0;
  std::vector<std::uint8_t> cut = jpeg(3);
  cut.resize(cut.size() / 2);
  dev->script = {FakeV4l2Device::frame(jpeg(0)), flagged, empty, FakeV4l2Device::frame(cut), FakeV4l2Device::frame(jpeg(4))};
  const auto frames = grab_frames(cap, 2, 10);
  ASSERT_EQ(frames.size(), 2u);
  EXPECT_EQ(cap.counters().error_flagged, 1);
  EXPECT_EQ(cap.counters().empty, 1);
  EXPECT_EQ(cap.counters().truncated_jpeg, 1);
  EXPECT_EQ(cap.counters().rejected(), 3);
  EXPECT_EQ(frames[1].data, jpeg(4));
  EXPECT_EQ(frames[1].lost_before, 3);  // the mapper hears about the loss
  EXPECT_EQ(cap.counters().driver_drops, 0);
  EXPECT_LE(dev->max_outstanding, 1);
  EXPECT_EQ(dev->queued(), 4u);  // rejected buffers went back to the driver too
}

TEST(V4l2Fake, PersistentEioRestartsTheStream) {
  auto dev = make_device();
  V4l2Options o = options_for(*dev);
  o.eio_before_restart = 2;
  V4l2Capture cap(*dev, o);
  cap.open();
  dev->script = {FakeV4l2Device::of(Ev::kEio), FakeV4l2Device::of(Ev::kEio), FakeV4l2Device::frame(jpeg(0))};
  const auto frames = grab_frames(cap, 1, 10);
  ASSERT_EQ(frames.size(), 1u);
  EXPECT_EQ(cap.counters().eio, 2);
  EXPECT_EQ(cap.counters().stream_restarts, 1);
  EXPECT_TRUE(frames[0].gap_before());
}

TEST(V4l2Fake, UnplugMidStreamThenReappearance) {
  auto dev = make_device();
  V4l2Capture cap(*dev, options_for(*dev));
  cap.open();
  dev->script = {FakeV4l2Device::frame(jpeg(0)), FakeV4l2Device::frame(jpeg(1)), FakeV4l2Device::unplug(3),
                 FakeV4l2Device::frame(jpeg(2)), FakeV4l2Device::frame(jpeg(3))};
  const double t_unplug = dev->clock;
  const auto frames = grab_frames(cap, 4, 20);
  ASSERT_EQ(frames.size(), 4u);
  EXPECT_EQ(cap.counters().reconnects, 1);
  EXPECT_FALSE(frames[1].gap_before());
  EXPECT_TRUE(frames[2].reconnected_before);
  EXPECT_TRUE(frames[2].gap_before());
  EXPECT_FALSE(frames[3].gap_before());
  EXPECT_EQ(frames[3].data, jpeg(3));
  EXPECT_EQ(dev->failed_opens, 3);
  EXPECT_EQ(dev->streamons, 2);  // renegotiated and restarted
  EXPECT_EQ(dev->current.width, kW);
  // Back-off 0.5, 1, 2, 4 s (doubling, capped at 5) before the 4 open attempts.
  EXPECT_NEAR(dev->slept, 0.5 + 1 + 2 + 4, 1e-6);
  EXPECT_GT(frames[2].timestamp, t_unplug + 7.0);  // stamped after the reconnect
  EXPECT_EQ(dev->fds.size(), 1u);                  // the dead fd was closed
  cap.close();
  EXPECT_EQ(dev->mapped, 0);
}

TEST(V4l2Fake, GivesUpWhenTheDeviceStaysAway) {
  auto dev = make_device();
  V4l2Options o = options_for(*dev);
  o.reconnect_timeout_s = 20;
  V4l2Capture cap(*dev, o);
  cap.open();
  dev->script = {FakeV4l2Device::unplug(-1)};
  GrabStatus last = GrabStatus::kNoFrame;
  RawFrame r;
  for (int i = 0; i < 5 && last == GrabStatus::kNoFrame; ++i) last = cap.grab(&r);
  EXPECT_EQ(last, GrabStatus::kDeviceLost);
  EXPECT_GE(dev->slept, 20.0);
  EXPECT_LE(dev->slept, 20.0 + 5.0 + 1e-6);
}

TEST(V4l2Fake, StopRequestInterruptsTheBackoff) {
  auto dev = make_device();
  V4l2Capture cap(*dev, options_for(*dev));
  cap.open();
  dev->script = {FakeV4l2Device::unplug(-1)};
  RawFrame r;
  EXPECT_EQ(cap.grab(&r), GrabStatus::kNoFrame);  // sees the loss
  int calls = 0;
  EXPECT_EQ(cap.grab(&r, [&] { return ++calls > 3; }), GrabStatus::kStopped);
}

TEST(V4l2Fake, UnknownTimestampTypeIsStampedAtDequeue) {
  auto dev = make_device();
  dev->timestamp_flags = V4L2_BUF_FLAG_TIMESTAMP_UNKNOWN;
  V4l2Capture cap(*dev, options_for(*dev));
  cap.open();
  Ev e = FakeV4l2Device::frame(jpeg(0));
  e.timestamp = 3.0;  // meaningless driver stamp
  dev->script = {e, FakeV4l2Device::frame(jpeg(1))};
  const auto frames = grab_frames(cap, 2);
  ASSERT_EQ(frames.size(), 2u);
  EXPECT_EQ(frames[0].timestamp_source, TimestampSource::kDequeueTime);
  EXPECT_GT(frames[0].timestamp, 999.0);  // the fake's monotonic clock, not 3.0
  EXPECT_GT(frames[1].timestamp, frames[0].timestamp);
  EXPECT_EQ(cap.counters().timestamp_fallbacks, 2);
}

TEST(V4l2Fake, MonotonicTimestampsAreTheDriverStamps) {
  auto dev = make_device();
  V4l2Capture cap(*dev, options_for(*dev));
  cap.open();
  Ev e = FakeV4l2Device::frame(jpeg(0));
  e.timestamp = dev->clock + 0.25;
  dev->script = {e};
  const auto frames = grab_frames(cap, 1);
  ASSERT_EQ(frames.size(), 1u);
  EXPECT_EQ(frames[0].timestamp_source, TimestampSource::kDriverMonotonic);
  EXPECT_NEAR(frames[0].timestamp, e.timestamp, 2e-6);
}

TEST(V4l2Fake, StaleFirstBufferIsRejected) {
  // (a) a complete JPEG stamped before STREAMON; (b) v4l2loopback's stale full-size buffer
  // without EOI and with timestamp type UNKNOWN.
  {
    auto dev = make_device();
    V4l2Capture cap(*dev, options_for(*dev));
    cap.open();
    Ev stale = FakeV4l2Device::frame(jpeg(9));
    stale.timestamp = dev->clock - 5.0;
    dev->script = {stale, FakeV4l2Device::frame(jpeg(1))};
    const auto frames = grab_frames(cap, 1);
    ASSERT_EQ(frames.size(), 1u);
    EXPECT_EQ(cap.counters().stale, 1);
    EXPECT_EQ(frames[0].data, jpeg(1));
  }
  {
    auto dev = make_device();
    dev->timestamp_flags = V4L2_BUF_FLAG_TIMESTAMP_UNKNOWN;
    V4l2Capture cap(*dev, options_for(*dev));
    cap.open();
    std::vector<std::uint8_t> no_eoi = jpeg(9);
    no_eoi.resize(no_eoi.size() - 2);
    no_eoi.resize(static_cast<std::size_t>(kW) * kH * 2, 0x55);  // full buffer of junk after it
    dev->script = {FakeV4l2Device::frame(no_eoi), FakeV4l2Device::frame(jpeg(1))};
    const auto frames = grab_frames(cap, 1);
    ASSERT_EQ(frames.size(), 1u);
    EXPECT_EQ(cap.counters().truncated_jpeg, 1);
    EXPECT_EQ(frames[0].data, jpeg(1));
  }
}

TEST(V4l2Fake, YuyvFramesDecodeOnTheConsumerSide) {
  auto dev = make_device();
  V4l2Options o = options_for(*dev);
  o.pixel_format = "YUYV";
  V4l2Capture cap(*dev, o);
  cap.open();
  EXPECT_EQ(cap.format().bytes_per_line, 2 * kW);
  const cv::Mat grey(kH, kW, CV_8UC2, cv::Scalar(128, 128));  // Y = 128, U = V = 128: mid grey
  std::vector<std::uint8_t> yuyv(grey.data, grey.data + grey.total() * 2);
  dev->script = {FakeV4l2Device::frame(yuyv)};
  const auto frames = grab_frames(cap, 1);
  ASSERT_EQ(frames.size(), 1u);
  const cv::Mat bgr = decode_raw_frame(frames[0]);
  ASSERT_EQ(bgr.type(), CV_8UC3);
  EXPECT_NEAR(cv::mean(bgr)[1], 128.0, 3.0);
}

TEST(V4l2Fake, ThreadedSourceDeliversDecodedFramesThroughTheMailbox) {
  auto dev = make_device();
  for (int k = 0; k < 6; ++k) dev->script.push_back(FakeV4l2Device::frame(jpeg(k)));
  V4l2Source src(dev, options_for(*dev));
  std::int64_t last_seq = -1;
  int got = 0;
  // Keep-latest: the consumer may see fewer than 6, but in order and decoded.
  while (got < 6) {
    std::optional<Frame> f = src.next();
    ASSERT_TRUE(f.has_value());
    EXPECT_GT(f->sequence, last_seq);
    last_seq = f->sequence;
    EXPECT_EQ(f->image.cols, kW);
    EXPECT_LT(test::mean_abs_diff(f->image, test::test_image(kW, kH, static_cast<int>(f->sequence))), 3.0);
    ++got;
    if (f->sequence == 5) break;
  }
  const SourceStats s = src.stats();
  EXPECT_EQ(s.frames + s.mailbox_overwrites, 6);
  src.stop();
  EXPECT_FALSE(src.next().has_value());
  EXPECT_EQ(src.stats().end_reason, "stopped");
}

TEST(V4l2Fake, RecordThenReplayIsSymmetric) {
  auto dev = make_device();
  V4l2Capture cap(*dev, options_for(*dev));
  cap.open();
  // Driver sequence: f0 f1 f2 [truncated] f3 f4 -- 2 drops -- f5 f6 f7.
  std::vector<std::vector<std::uint8_t>> sent;
  const long long seqs[] = {0, 1, 2, 4, 5, 8, 9, 10};
  for (int k = 0; k < 8; ++k) {
    sent.push_back(jpeg(k));
    Ev e = FakeV4l2Device::frame(sent.back());
    e.sequence = seqs[k];
    dev->script.push_back(e);
    if (k == 2) {
      std::vector<std::uint8_t> cut = jpeg(99);
      cut.resize(cut.size() / 3);
      Ev c = FakeV4l2Device::frame(cut);
      c.sequence = 3;
      dev->script.push_back(c);
    }
  }
  const std::string dir = test::fresh_dir("record");
  EurocWriter writer(dir);
  RecordLimits limits;
  limits.max_frames = 8;
  const RecordResult r = record_stream(cap, writer, limits);
  EXPECT_EQ(r.frames, 8);
  EXPECT_EQ(r.counters.truncated_jpeg, 1);
  EXPECT_EQ(r.counters.driver_drops, 2);
  EXPECT_TRUE(std::filesystem::exists(dir + "/mav0/cam0/sensor.yaml"));

  auto replay = make_euroc_replay(dir);
  const auto entries = read_euroc_csv(find_euroc_camera_dir(dir));
  ASSERT_EQ(entries.size(), 8u);
  for (std::size_t k = 0; k < entries.size(); ++k) {
    std::ifstream in(entries[k].path, std::ios::binary);
    const std::vector<std::uint8_t> stored((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    EXPECT_EQ(stored, sent[k]) << "frame " << k << " was not stored byte for byte";
  }
  double last_t = 0;
  for (int k = 0; k < 8; ++k) {
    std::optional<Frame> f = replay->next();
    ASSERT_TRUE(f.has_value());
    EXPECT_GT(f->timestamp, last_t);
    EXPECT_NEAR(f->timestamp, 1000.0 + k / 30.0, 1e-6 + 0.04);  // the fake's capture clock
    last_t = f->timestamp;
    EXPECT_EQ(f->gap_before, k == 3 || k == 5) << "frame " << k;
    EXPECT_LT(test::mean_abs_diff(f->image, test::test_image(kW, kH, k)), 3.0);
  }
  EXPECT_FALSE(replay->next().has_value());
}

TEST(V4l2Fake, RecordingYuyvNeedsAnEncoderAndReplaysLosslessly) {
  auto dev = make_device();
  V4l2Options o = options_for(*dev);
  o.pixel_format = "YUYV";
  V4l2Capture cap(*dev, o);
  cap.open();
  const cv::Mat grey(kH, kW, CV_8UC2, cv::Scalar(90, 128));
  for (int k = 0; k < 3; ++k) dev->script.push_back(FakeV4l2Device::frame(std::vector<std::uint8_t>(grey.data, grey.data + grey.total() * 2)));
  test::ScopedDir dir("record_yuyv");
  {
    EurocWriter w(dir.str() + "/a");
    EXPECT_THROW(record_stream(cap, w, RecordLimits{}), InputError);  // no silent re-encode
  }
  EurocWriter w(dir.str() + "/b");
  RecordLimits limits;
  limits.max_frames = 3;
  const RawFrameEncoder png = [](const RawFrame& raw) {
    std::vector<unsigned char> bytes;
    cv::imencode(".png", decode_raw_frame(raw), bytes);
    return std::make_pair(std::string(bytes.begin(), bytes.end()), std::string(".png"));
  };
  EXPECT_EQ(record_stream(cap, w, limits, {}, png).frames, 3);
  auto replay = make_euroc_replay(dir.str() + "/b");
  const auto f = replay->next();
  ASSERT_TRUE(f.has_value());
  EXPECT_EQ(f->name.substr(f->name.size() - 4), ".png");
  EXPECT_LT(test::mean_abs_diff(f->image, decode_raw_frame([&] {
              RawFrame r;
              r.pixel_format = kFourccYUYV;
              r.width = kW;
              r.height = kH;
              r.data.assign(grey.data, grey.data + grey.total() * 2);
              return r;
            }())),
            1e-9);
}

TEST(V4l2Fake, OdgsDevicesSaysClearlyWhenThereAreNone) {
  // The `odgs` binary sits next to tests/ in the build tree (runtime/CMakeLists.txt).
  const std::string exe = std::filesystem::read_symlink("/proc/self/exe").parent_path().parent_path().string() + "/odgs";
  if (!std::filesystem::exists(exe)) GTEST_SKIP() << exe << " not built";
  test::ScopedDir empty("devdir");
  const std::string cmd = exe + " devices --dev-dir " + empty.str() + " 2>&1";
  FILE* p = ::popen(cmd.c_str(), "r");
  ASSERT_NE(p, nullptr);
  std::string out;
  char buf[256];
  while (std::fgets(buf, sizeof buf, p)) out += buf;
  EXPECT_EQ(::pclose(p), 0);
  EXPECT_NE(out.find("No V4L2 video devices found"), std::string::npos) << out;
}

TEST(V4l2Fake, DeviceListingLooksLikeV4l2Ctl) {
  struct ListingFake : FakeV4l2Device {
    std::vector<std::string> video_nodes(const std::string&) override { return {path, "/dev/video1"}; }
    std::vector<std::pair<std::string, std::string>> by_id_links(const std::string&) override {
      return {{"/dev/v4l/by-id/usb-Fake-video-index0", path}};
    }
  } dev;
  dev.path = "/dev/video0";
  dev.modes = {{V4L2_PIX_FMT_MJPEG, 1280, 720}, {V4L2_PIX_FMT_YUYV, 640, 480}};
  dev.listing_nodes["/dev/video1"] = V4L2_CAP_META_CAPTURE | V4L2_CAP_STREAMING;
  const auto devices = list_v4l2_devices(dev);
  ASSERT_EQ(devices.size(), 2u);
  EXPECT_TRUE(devices[0].video_capture);
  EXPECT_FALSE(devices[1].video_capture);
  ASSERT_EQ(devices[0].formats.size(), 2u);
  const std::string text = format_device_list(devices);
  EXPECT_NE(text.find("'MJPG' (Motion-JPEG, compressed)"), std::string::npos) << text;
  EXPECT_NE(text.find("Size: Discrete 1280x720"), std::string::npos) << text;
  EXPECT_NE(text.find("(30.000 fps)"), std::string::npos) << text;
  EXPECT_NE(text.find("usb-Fake-video-index0"), std::string::npos) << text;
  EXPECT_NE(text.find("not a video capture node"), std::string::npos) << text;
  EXPECT_TRUE(dev.fds.empty());
  const std::string none = format_device_list({});
  EXPECT_NE(none.find("No V4L2 video devices found"), std::string::npos);
}

TEST(V4l2Fake, ZeroPaddingAfterEoiIsTrimmed) {
  // v4l2loopback's first buffer (seen in the VM test) and padded UVC payloads report
  // bytesused = buffer length: JPEG + zeros. The delivered bytes are the JPEG itself.
  auto dev = make_device();
  V4l2Capture cap(*dev, options_for(*dev));
  cap.open();
  std::vector<std::uint8_t> padded = jpeg(5);
  padded.resize(static_cast<std::size_t>(kW) * kH * 2, 0);
  dev->script = {FakeV4l2Device::frame(padded)};
  const auto frames = grab_frames(cap, 1);
  ASSERT_EQ(frames.size(), 1u);
  EXPECT_EQ(frames[0].data, jpeg(5));
}

// A noisy frame: a much longer JPEG than the smooth test images.
std::vector<std::uint8_t> long_jpeg() {
  cv::Mat noise(kH, kW, CV_8UC3);
  cv::randu(noise, cv::Scalar::all(0), cv::Scalar::all(255));
  return test::jpeg_bytes(noise, 98);
}

TEST(V4l2Fake, StaleTailOfAnEarlierFrameIsTrimmedAndCounted) {
  // v4l2loopback re-uses a buffer that held a longer frame and reports the longer
  // bytesused: the new JPEG, then the old frame's remaining bytes, ending in its own EOI.
  const std::vector<std::uint8_t> old_frame = long_jpeg(), fresh = jpeg(5);
  ASSERT_GT(old_frame.size(), fresh.size() + 100);
  std::vector<std::uint8_t> torn = fresh;
  torn.insert(torn.end(), old_frame.begin() + static_cast<std::ptrdiff_t>(fresh.size()), old_frame.end());
  ASSERT_EQ(torn.size(), old_frame.size());
  EXPECT_EQ(jpeg_end_of_image(torn.data(), torn.size()), fresh.size());
  EXPECT_EQ(jpeg_end_of_image(old_frame.data(), old_frame.size()), old_frame.size());
  auto dev = make_device();
  V4l2Capture cap(*dev, options_for(*dev));
  cap.open();
  dev->script = {FakeV4l2Device::frame(old_frame), FakeV4l2Device::frame(torn)};
  const auto frames = grab_frames(cap, 2);
  ASSERT_EQ(frames.size(), 2u);
  EXPECT_EQ(frames[0].data, old_frame);
  EXPECT_EQ(frames[1].data, fresh);  // byte for byte what the camera sent
  EXPECT_EQ(cap.counters().stale_tail, 1);
  EXPECT_EQ(cap.counters().rejected(), 0);
}

// The threaded live source (not only V4l2Capture) flags the frame after a loss: driver
// sequence gaps, rejected (truncated) buffers and mailbox overwrites, with the counters.
TEST(V4l2Fake, LiveSourceFlagsGapsAfterDriverDropsAndRejectedBuffers) {
  for (const bool threaded : {false, true}) {
    SCOPED_TRACE(threaded ? "threaded" : "consumer thread");
    auto dev = make_device();
    std::vector<std::uint8_t> truncated = jpeg(3);
    truncated.resize(truncated.size() / 2);
    const long long seqs[] = {0, 1, 4, 5, 6, 7};
    for (int k = 0; k < 6; ++k) {
      Ev e = FakeV4l2Device::frame(k == 4 ? truncated : jpeg(k));
      e.sequence = seqs[k];
      dev->script.push_back(e);
    }
    LiveOptions live;
    live.threaded = threaded;
    V4l2Source src(dev, options_for(*dev), live);
    std::vector<Frame> got;
    while (got.empty() || got.back().sequence < 7) {
      std::optional<Frame> f = src.next();
      ASSERT_TRUE(f.has_value());
      got.push_back(std::move(*f));
    }
    const SourceStats s = src.stats();
    EXPECT_EQ(s.driver_drops, 2);
    EXPECT_EQ(s.rejected, 1);
    std::int64_t previous = -1, flagged = 0;
    for (const Frame& f : got) {
      // Anything missing before a frame (the first included, when it is not sequence 0)
      // must be flagged; nothing else may be.
      const bool lost = f.sequence != previous + 1;
      EXPECT_EQ(f.gap_before, lost) << "sequence " << f.sequence << " after " << previous;
      flagged += f.gap_before;
      previous = f.sequence;
    }
    EXPECT_EQ(s.gaps, flagged);
    if (!threaded) {
      ASSERT_EQ(got.size(), 5u);  // 0, 1, 4, 5, 7 (2 and 3 dropped by the driver, 6 truncated)
      EXPECT_EQ(got[2].sequence, 4);
      EXPECT_EQ(got[4].sequence, 7);
      EXPECT_EQ(s.gaps, 2);
      EXPECT_EQ(s.mailbox_overwrites, 0);
    } else {
      EXPECT_GE(s.gaps, 1);
      EXPECT_EQ(s.frames + s.mailbox_overwrites, 5);
    }
    src.stop();
  }
}

TEST(V4l2Fake, JpegCompletenessCheck) {
  std::vector<std::uint8_t> j = jpeg(0);
  EXPECT_TRUE(jpeg_looks_complete(j.data(), j.size()));
  j.push_back(0);
  j.push_back(0);
  EXPECT_TRUE(jpeg_looks_complete(j.data(), j.size()));  // zero padding after EOI is fine
  j.resize(j.size() - 4);
  EXPECT_FALSE(jpeg_looks_complete(j.data(), j.size()));
  const std::uint8_t junk[] = {0x00, 0x11, 0xFF, 0xD9};
  EXPECT_FALSE(jpeg_looks_complete(junk, sizeof junk));
}

}  // namespace
}  // namespace odgs
