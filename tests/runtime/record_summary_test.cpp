// `odgs record`'s stop path and summary (record_summary.json), over the fake V4L2 device:
// a stop request ends the recording with "stopped", and the summary's counts are the
// stream's (frames, gaps, drops, rejected and trimmed buffers).
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>

#include "capture/capture_test_util.h"
#include "capture/fake_v4l2_device.h"
#include "odgs/capture/log_io.h"
#include "odgs/capture/stream_recorder.h"
#include "record_summary.h"

namespace odgs::runtime {
namespace {

constexpr int kW = 128, kH = 64;

TEST(RecordSummary, StopRequestEndsTheRecordingAndTheSummaryCountsTheStream) {
  auto dev = std::make_shared<test::FakeV4l2Device>();
  dev->modes = {{V4L2_PIX_FMT_MJPEG, kW, kH}};
  V4l2Options o;
  o.device = dev->path;
  o.width = kW;
  o.height = kH;
  o.fps = 30;
  o.verbose = false;
  o.reconnect_timeout_s = 2;  // fake clock: no real wait
  V4l2Capture cap(*dev, o);
  cap.open();
  // Sequences 0 1 4 5 [truncated 6] 7: 2 driver drops, 1 rejected buffer, 2 gaps; frame 5
  // comes in a buffer with a stale tail of a longer frame (trimmed).
  cv::Mat noise(kH, kW, CV_8UC3);
  cv::randu(noise, cv::Scalar::all(0), cv::Scalar::all(255));
  const std::vector<std::uint8_t> longer = test::jpeg_bytes(noise, 98);
  const long long seqs[] = {0, 1, 4, 5, 6, 7};
  for (int k = 0; k < 6; ++k) {
    std::vector<std::uint8_t> bytes = test::jpeg_bytes(test::test_image(kW, kH, k));
    if (k == 3) bytes.insert(bytes.end(), longer.begin() + static_cast<std::ptrdiff_t>(bytes.size()), longer.end());
    if (k == 4) bytes.resize(bytes.size() / 2);
    test::FakeV4l2Device::Event e = test::FakeV4l2Device::frame(bytes);
    e.sequence = seqs[k];
    dev->script.push_back(e);
  }
  // Then the camera goes away for good: a recorder that ignored the stop request would end
  // with "device lost" (after the fake's reconnect back-off, which costs no real time).
  dev->script.push_back(test::FakeV4l2Device::unplug(-1));
  const std::string dir = test::fresh_dir("record_summary");
  EurocWriter writer(dir);
  const RecordResult r = record_stream(cap, writer, RecordLimits{}, [&] { return dev->script.size() <= 1; });
  EXPECT_EQ(r.end_reason, "stopped");
  EXPECT_EQ(r.frames, 5);
  const Json j = record_summary_json(o.device, r);
  EXPECT_EQ(j["device"], o.device);
  EXPECT_EQ(j["frames"], 5);
  EXPECT_EQ(j["gaps"], 2);
  EXPECT_EQ(j["driver_drops"], 2);
  EXPECT_EQ(j["rejected"], 1);
  EXPECT_EQ(j["truncated"], 1);
  EXPECT_EQ(j["stale_tails_trimmed"], 1);
  EXPECT_EQ(j["end_reason"], "stopped");
  // The fake stamps the 6 buffers it hands out 1/30 s apart: 5 frames over 5/30 s.
  ASSERT_TRUE(j["duration_s"].is_number());
  EXPECT_NEAR(j["duration_s"].get<double>(), 5 / 30.0, 1e-4);
  EXPECT_NEAR(j["mean_fps"].get<double>(), 4 / (5 / 30.0), 0.01);
  const std::string line = record_summary_line(r);
  EXPECT_NE(line.find("recorded 5 frames"), std::string::npos) << line;
  EXPECT_NE(line.find("(stopped): 2 driver drops, 1 rejected buffers"), std::string::npos) << line;
  EXPECT_NE(line.find("2 gaps"), std::string::npos) << line;
  // The summary is what write_json_atomic stores (one writer, parseable back).
  write_json_atomic(dir + "/record_summary.json", j);
  std::ifstream in(dir + "/record_summary.json");
  EXPECT_EQ(Json::parse(in), j);
}

}  // namespace
}  // namespace odgs::runtime
