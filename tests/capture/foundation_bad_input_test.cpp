// Every bad-input case of the log and trajectory readers throws odgs::InputError whose
// message names the file (and the line where there is one).
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <filesystem>
#include <opencv2/imgcodecs.hpp>
#include <random>

#include "foundation_test_util.h"
#include "odgs/capture/log_io.h"
#include "odgs/capture/trajectory_io.h"

namespace odgs {
namespace {

namespace fs = std::filesystem;
using foundation_test::input_error_message;
using foundation_test::TempDir;
using foundation_test::write_text;
using ::testing::HasSubstr;

constexpr const char* kIdentity = "0 0 0 0 0 0 1";  // tx ty tz qx qy qz qw

// A valid 3-frame log (8x4 images, gt rows for frames 0..2) to break one thing at a time.
class BadLog : public ::testing::Test {
 protected:
  void SetUp() override {
    fs::create_directories(tmp_.path() / "images");
    cv::Mat img(4, 8, CV_8UC3, cv::Scalar(10, 20, 30));
    for (int k = 0; k < 3; ++k) ASSERT_TRUE(cv::imwrite(image(k), img));
    write_gt(std::string("0.0 0 ") + kIdentity + "\n0.1 1 " + kIdentity + "\n0.2 2 " + kIdentity + "\n");
  }
  std::string dir() const { return tmp_.str(); }
  std::string image(int k) const { return tmp_.str(cv::format("images/%06d.png", k)); }
  std::string gt() const { return tmp_.str("gt.txt"); }
  std::string views() const { return tmp_.str("persp/views.txt"); }
  void write_gt(const std::string& text) const { write_text(gt(), "# timestamp frame_id tx ty tz qx qy qz qw\n" + text); }
  std::string error() const { return input_error_message([&] { read_log(dir()); }); }

  TempDir tmp_;
};

TEST_F(BadLog, BaselineIsValid) {
  const Log360 log = read_log(dir());
  EXPECT_EQ(log.frames.size(), 3u);
  EXPECT_TRUE(log.all_frames_have_poses());
}

TEST_F(BadLog, MissingDirectoryOrImages) {
  const std::string missing = tmp_.str("nowhere");
  EXPECT_THAT(input_error_message([&] { read_log(missing); }), HasSubstr(missing + ": log directory does not exist"));
  fs::remove_all(tmp_.path() / "images");
  EXPECT_THAT(error(), HasSubstr(tmp_.str("images") + ": log has no images/ directory"));
  fs::create_directories(tmp_.path() / "images");
  write_text(tmp_.str("images/readme.txt"), "x");
  EXPECT_THAT(error(), HasSubstr(tmp_.str("images") + ": no .png/.jpg images"));
}

TEST_F(BadLog, GtFrameIdWithoutImage) {
  write_gt(std::string("0.0 0 ") + kIdentity + "\n0.1 7 " + kIdentity + "\n");
  const std::string msg = error();
  EXPECT_THAT(msg, HasSubstr(gt() + ":3: frame_id 7 has no image in " + tmp_.str("images")));
}

TEST_F(BadLog, GtFrameIdTwice) {
  write_gt(std::string("0.0 0 ") + kIdentity + "\n0.1 0 " + kIdentity + "\n");
  EXPECT_THAT(error(), HasSubstr(gt() + ":3: frame_id 0 appears twice"));
}

TEST_F(BadLog, TwoImagesWithOneFrameId) {
  ASSERT_TRUE(cv::imwrite(tmp_.str("images/000001.jpg"), cv::Mat(4, 8, CV_8UC3, cv::Scalar::all(0))));
  EXPECT_THAT(error(), HasSubstr("two images share frame id 1"));
}

TEST_F(BadLog, CorruptImageAtLoadFrame) {
  write_text(image(1), "\x89PNG this is not really a png");
  const Log360 log = read_log(dir());  // only the first image is decoded up front
  EXPECT_THAT(input_error_message([&] { log.load_frame(1); }),
              HasSubstr(image(1) + ": image cannot be decoded (corrupt or unsupported format)"));
  EXPECT_NO_THROW(log.load_frame(0));
  // A corrupt first image fails at read_log already.
  write_text(image(0), "garbage");
  EXPECT_THAT(error(), HasSubstr(image(0) + ": image cannot be decoded"));
}

// Found by fuzz_transforms: an image name longer than the file system allows made
// std::filesystem throw (an "internal error") instead of an InputError naming the file.
TEST_F(BadLog, ImageNameTooLongForTheFileSystem) {
  const std::string name = tmp_.str(std::string(5000, 'a') + ".png");
  EXPECT_THAT(input_error_message([&] { read_image_checked(name); }), HasSubstr(": cannot be read: File name too long"));
  EXPECT_THAT(input_error_message([&] { read_depth_png(name); }), HasSubstr(": cannot be read: File name too long"));
  EXPECT_THAT(input_error_message([&] { read_image_checked(tmp_.str("missing.png")); }), HasSubstr("image file is missing"));
}

TEST_F(BadLog, ImageVanishedOrResizedAfterRead) {
  const Log360 log = read_log(dir());
  fs::remove(image(2));
  EXPECT_THAT(input_error_message([&] { log.load_frame(2); }), HasSubstr(image(2) + ": image file is missing"));
  ASSERT_TRUE(cv::imwrite(image(1), cv::Mat(5, 10, CV_8UC3, cv::Scalar::all(0))));
  EXPECT_THAT(input_error_message([&] { log.load_frame(1); }), HasSubstr(image(1) + ": image is 10x5, expected 8x4"));
  fs::create_directory(image(2));  // a folder where the image was
  EXPECT_THAT(input_error_message([&] { log.load_frame(2); }), HasSubstr(image(2) + ": is a directory, not an image file"));
  EXPECT_THAT(input_error_message([&] { read_depth_png(image(2)); }), HasSubstr("is a directory, not a depth image"));
}

TEST_F(BadLog, WidthNotTwiceHeight) {
  for (int k = 0; k < 3; ++k) ASSERT_TRUE(cv::imwrite(image(k), cv::Mat(4, 9, CV_8UC3, cv::Scalar::all(0))));
  EXPECT_THAT(error(), HasSubstr(image(0) + ": ERP image must have width = 2 x height, got 9x4"));
}

TEST_F(BadLog, WrongColumnCount) {
  write_gt(std::string("0.0 0 ") + kIdentity + "\n0.1 1 0 0 0 0 0 1\n");
  EXPECT_THAT(error(), HasSubstr(gt() + ":3: expected 9 columns (timestamp frame_id tx ty tz qx qy qz qw), found 8"));
  write_gt(std::string("0.0 0 ") + kIdentity + " 5\n");
  EXPECT_THAT(error(), HasSubstr(gt() + ":2: expected 9 columns"));
}

TEST_F(BadLog, NanAndNonNumericValues) {
  write_gt(std::string("0.0 0 ") + kIdentity + "\n0.1 1 0 nan 0 0 0 0 1\n");
  EXPECT_THAT(error(), HasSubstr(gt() + ":3: translation 'nan' is not a finite number"));
  write_gt("0.0 0 0 0 0 0 0 NaN 1\n");
  EXPECT_THAT(error(), HasSubstr(gt() + ":2: quaternion 'NaN' is not a finite number"));
  write_gt("inf 0 0 0 0 0 0 0 1\n");
  EXPECT_THAT(error(), HasSubstr(gt() + ":2: timestamp 'inf' is not a finite number"));
  write_gt("0.0 0 0 0 1.5m 0 0 0 1\n");
  EXPECT_THAT(error(), HasSubstr(gt() + ":2: translation '1.5m' is not a finite number"));
  write_gt("0.0 one 0 0 0 0 0 0 1\n");
  EXPECT_THAT(error(), HasSubstr(gt() + ":2: frame_id 'one' is not an integer"));
  write_gt("0.0 1.0 0 0 0 0 0 0 1\n");
  EXPECT_THAT(error(), HasSubstr(gt() + ":2: frame_id '1.0' is not an integer"));
}

TEST_F(BadLog, NonUnitQuaternion) {
  write_gt(std::string("0.0 0 ") + kIdentity + "\n0.1 1 0 0 0 0 0 0 1.01\n");
  const std::string msg = error();
  EXPECT_THAT(msg, HasSubstr(gt() + ":3: pose: quaternion norm 1.010000 is not 1"));
  // Within 1e-3: accepted and normalised.
  write_gt("0.0 0 0 0 0 0 0 0 1.0009\n");
  const Log360 log = read_log(dir());
  EXPECT_NEAR(log.frames[0].T_wc->q.norm(), 1.0, 1e-15);
}

TEST_F(BadLog, NonMonotonicAndDuplicateTimestamps) {
  write_gt(std::string("0.0 0 ") + kIdentity + "\n0.2 1 " + kIdentity + "\n0.1 2 " + kIdentity + "\n");
  EXPECT_THAT(error(), HasSubstr(gt() + ":4: timestamp 0.1 does not increase (line 3 has 0.2"));
  write_gt(std::string("0.0 0 ") + kIdentity + "\n0.1 1 " + kIdentity + "\n0.1 2 " + kIdentity + "\n");
  EXPECT_THAT(error(), HasSubstr(gt() + ":4: timestamp 0.1 does not increase"));
  // Rows increase in the file but not in image order.
  write_gt(std::string("0.0 1 ") + kIdentity + "\n0.1 0 " + kIdentity + "\n");
  EXPECT_THAT(error(), HasSubstr(gt() + ": timestamps are not increasing in image order at 000001.png"));
}

TEST_F(BadLog, TimestampsFile) {
  const std::string times = tmp_.str("timestamps.txt");
  fs::remove(gt());
  write_text(times, "# timestamp_s frame_id\n1.0 0\n2.0 1\n3.0 2\n");
  EXPECT_DOUBLE_EQ(read_log(dir()).frames[2].timestamp, 3.0);
  write_text(times, "1.0 0\n1.0 1\n");
  EXPECT_THAT(error(), HasSubstr(times + ":2: timestamp 1.0 does not increase"));
  write_text(times, "1.0 0\n2.0 9\n");
  EXPECT_THAT(error(), HasSubstr(times + ":2: frame_id 9 has no image"));
  write_text(times, "1.0 0 extra\n");
  EXPECT_THAT(error(), HasSubstr(times + ":1: expected 2 columns (timestamp frame_id), found 3"));
  write_text(times, "1.0 1\n2.0 0\n");
  EXPECT_THAT(error(), HasSubstr(times + ": timestamps are not increasing in image order at 000001.png"));
  write_text(times, "1.0 0\n1.5 0\n");
  EXPECT_THAT(error(), HasSubstr(times + ":2: frame_id 0 appears twice"));
  // Found by fuzz_log_tables: a file that times only some images; the others keep index /
  // fps_without_gt (10 Hz) and frame 1's 0.1 s collided with frame 0's file time.
  write_text(times, "0.1 0\n");
  EXPECT_THAT(error(), HasSubstr(times + ": timestamps are not increasing in image order at 000001.png (0.100000 s, "
                                         "from its index at 10.000000 fps: it has no row there) after 000000.png"));
  write_text(times, "0.05 0\n");  // consistent with the index times: accepted
  EXPECT_DOUBLE_EQ(read_log(dir()).frames[1].timestamp, 0.1);
  // gt.txt and timestamps.txt must agree.
  write_text(times, "0.0 0\n0.1 1\n0.3 2\n");
  write_gt(std::string("0.0 0 ") + kIdentity + "\n0.1 1 " + kIdentity + "\n0.2 2 " + kIdentity + "\n");
  EXPECT_THAT(error(), HasSubstr(gt() + ":4: timestamp 0.2 of frame_id 2 disagrees with " + times));
}

TEST_F(BadLog, BadDepthImage) {
  fs::create_directories(tmp_.path() / "depth");
  const std::string depth = tmp_.str("depth/000001.png");
  ASSERT_TRUE(cv::imwrite(depth, cv::Mat(4, 8, CV_8UC1, cv::Scalar::all(3))));  // 8-bit, not mm
  const Log360 log = read_log(dir());
  EXPECT_THAT(input_error_message([&] { log.load_frame(1, true); }),
              HasSubstr(depth + ": depth image must be 16-bit single channel (mm)"));
  ASSERT_TRUE(cv::imwrite(depth, cv::Mat(2, 4, CV_16UC1, cv::Scalar::all(3))));
  EXPECT_THAT(input_error_message([&] { log.load_frame(1, true); }),
              HasSubstr(depth + ": depth size differs from the image size"));
  write_text(depth, "junk");
  EXPECT_THAT(input_error_message([&] { log.load_frame(1, true); }), HasSubstr(depth + ": depth image missing or unreadable"));
  EXPECT_NO_THROW(log.load_frame(1, false));
}

TEST_F(BadLog, RequirePosesNamesTheFrame) {
  write_gt(std::string("0.0 0 ") + kIdentity + "\n0.2 2 " + kIdentity + "\n");
  LogReadOptions opt;
  EXPECT_NO_THROW(read_log(dir(), opt));
  opt.require_poses = true;
  EXPECT_THAT(input_error_message([&] { read_log(dir(), opt); }), HasSubstr(gt() + ": no pose for image 000001.png"));
}

TEST_F(BadLog, Views) {
  const std::string row_pose = " 0 0 0 0 0 0 1\n";
  fs::create_directories(tmp_.path() / "persp");
  ASSERT_TRUE(cv::imwrite(tmp_.str("persp/a.png"), cv::Mat(4, 4, CV_8UC3, cv::Scalar::all(0))));
  write_text(views(), "# views\na.png 0 2 2 2 2 4 4" + row_pose);
  EXPECT_EQ(read_log(dir()).views.size(), 1u);
  write_text(views(), "a.png 0 2 2 2 2 4 4" + row_pose + "b.png 1 2 2 2 2 4 4" + row_pose);
  EXPECT_THAT(error(), HasSubstr(views() + ":2: view image " + tmp_.str("persp/b.png") + " is missing"));
  write_text(views(), "a.png 5 2 2 2 2 4 4" + row_pose);
  EXPECT_THAT(error(), HasSubstr(views() + ":1: frame_id 5 has no image in " + tmp_.str("images")));
  write_text(views(), "a.png 0 2 2 2 2 4" + row_pose);
  EXPECT_THAT(error(), HasSubstr(views() + ":1: expected 15 columns"));
  write_text(views(), "a.png 0 -2 2 2 2 4 4" + row_pose);
  EXPECT_THAT(error(), HasSubstr(views() + ":1: pinhole camera needs fx, fy > 0"));
  write_text(views(), "a.png 0 2 2 2 2 4.5 4" + row_pose);
  EXPECT_THAT(error(), HasSubstr(views() + ":1: width '4.5' is not an integer"));
  // Found by fuzz_log_tables: 99999999999 wrapped to a 1215752191-pixel-wide view.
  write_text(views(), "a.png 0 2 2 2 2 99999999999 4" + row_pose);
  EXPECT_THAT(error(), HasSubstr(views() + ":1: width 99999999999 is outside [1, 16384]"));
  write_text(views(), "a.png 0 2 2 2 2 4 0" + row_pose);
  EXPECT_THAT(error(), HasSubstr(views() + ":1: height 0 is outside [1, 16384]"));
  write_text(views(), "a.png 0 2 2 2 2 4 4 0 0 0 0 0 0 2\n");
  EXPECT_THAT(error(), HasSubstr(views() + ":1: pose: quaternion norm 2.000000 is not 1"));
}

class BadTum : public ::testing::Test {
 protected:
  std::string error(const std::string& text) {
    write_text(path(), text);
    return input_error_message([&] { read_tum(path()); });
  }
  std::string path() const { return tmp_.str("traj.tum"); }
  TempDir tmp_;
};

TEST_F(BadTum, Rows) {
  const std::string ok = std::string("0.0 ") + kIdentity + "\n";
  EXPECT_THAT(error(ok + "0.1 0 0 0 0 0 1\n"), HasSubstr(path() + ":2: expected 8 columns (timestamp tx ty tz qx qy qz qw), found 7"));
  EXPECT_THAT(error(ok + "0.1 1 2 3 0 0 0 1 9\n"), HasSubstr(path() + ":2: expected 8 columns"));
  EXPECT_THAT(error("# header\n" + ok + "0.1 x 0 0 0 0 0 1\n"), HasSubstr(path() + ":3: translation 'x' is not a finite number"));
  EXPECT_THAT(error(ok + "0.1 0 0 0 0 0 0 nan\n"), HasSubstr(path() + ":2: quaternion 'nan' is not a finite number"));
  EXPECT_THAT(error(ok + "-nan 0 0 0 0 0 0 1\n"), HasSubstr(path() + ":2: timestamp '-nan' is not a finite number"));
  EXPECT_THAT(error(ok + "0.1 0 0 0 0 0 0.5 0.5\n"), HasSubstr(path() + ":2: pose: quaternion norm 0.707107 is not 1"));
  EXPECT_THAT(error(ok + "-0.1 " + kIdentity + "\n"), HasSubstr(path() + ":2: timestamp -0.1 does not increase"));
  EXPECT_THAT(error(ok + "0.0 " + kIdentity + "\n"), HasSubstr(path() + ":2: timestamp 0.0 does not increase"));
  EXPECT_THAT(input_error_message([&] { read_tum(tmp_.str("missing.tum")); }),
              HasSubstr(tmp_.str("missing.tum") + ": cannot open file"));
  EXPECT_EQ(read_tum((write_text(path(), ok + "0.1 0 0 0 0 0 0 1.0005\n"), path())).size(), 2u);
}

// Issue 11 consistency: byte-order marks, CR-only line ends, directories, trailing comments,
// and a gt.txt row that lost its frame id.
TEST_F(BadTum, TextQuirksAndGtFiles) {
  const std::string r0 = std::string("0.0 ") + kIdentity, r1 = std::string("0.1 ") + kIdentity;
  write_text(path(), "\xEF\xBB\xBF" + r0 + "\n" + r1 + "\n");
  EXPECT_EQ(read_tum(path()).size(), 2u) << "UTF-8 BOM";
  write_text(path(), "# header\r" + r0 + "\r" + r1 + "\r");
  EXPECT_EQ(read_tum(path()).size(), 2u) << "CR-only line ends";
  write_text(path(), r0 + "\r\n" + r1 + "  # a trailing comment\r\n");
  EXPECT_EQ(read_trajectory(path()).size(), 2u) << "CRLF and a trailing comment";
  EXPECT_THAT(input_error_message([&] { read_tum(tmp_.str("")); }), HasSubstr("is a directory"));
  // gt.txt: 9 columns; one that lost its frame id is an error naming the layout, not a TUM row.
  const std::string gt = tmp_.str("gt.txt");
  write_text(gt, std::string("0.0 0 ") + kIdentity + "\n" + "0.1 1 " + kIdentity + "\n");
  std::vector<std::string> stamps;
  const auto poses = read_trajectory(gt, QuatOrder::kXYZW, &stamps);
  ASSERT_EQ(poses.size(), 2u);
  EXPECT_DOUBLE_EQ(poses[1].timestamp, 0.1);
  EXPECT_EQ(stamps, (std::vector<std::string>{"0.0", "0.1"}));  // as written, for file names
  write_text(gt, std::string("0.0 ") + kIdentity + "\n");
  EXPECT_THAT(input_error_message([&] { read_trajectory(gt); }), HasSubstr(gt + ":1: expected 9 columns"));
  write_text(gt, std::string("0.0 0 ") + kIdentity + "\n0.1 1 0 0 0 0 0 0\n");  // qw missing
  EXPECT_THAT(input_error_message([&] { read_trajectory(gt); }), HasSubstr(gt + ":2: expected 9 columns"));
  write_text(gt, std::string("0.0 x ") + kIdentity + "\n");
  EXPECT_THAT(input_error_message([&] { read_trajectory(gt); }), HasSubstr("frame_id"));
}

}  // namespace
}  // namespace odgs
