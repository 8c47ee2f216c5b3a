// Dataset loading: 360VO logs (hold-out split, cubemap faces, TUM override, missing
// poses) and nerfstudio transforms.json (OpenGL -> OpenCV axes).
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <opencv2/imgcodecs.hpp>

#include "input_error_message.h"
#include "odgs/capture/error.h"
#include "odgs/capture/log_io.h"
#include "odgs/capture/trajectory_io.h"
#include "odgs/splat/dataset.h"
#include "odgs/synth/synth.h"

using odgs::test::input_error_message;
using namespace odgs::splat;
using ::testing::HasSubstr;
namespace fs = std::filesystem;

namespace {

fs::path fresh_dir(const std::string& name) {
  const fs::path d = fs::temp_directory_path() / ("odgs_train_ds_" + std::to_string(::getpid())) / name;
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

odgs::Pose pose_at(int i) { return odgs::Pose(Eigen::Quaterniond::Identity(), Eigen::Vector3d(0.1 * i, 0, 0)); }

// A 10-frame 32x16 log; frame `unposed` (if >= 0) has no pose.
std::string make_log(const std::string& name, int unposed = -1) {
  const fs::path d = fresh_dir(name);
  odgs::LogWriter w(d.string());
  for (int i = 0; i < 10; ++i) {
    cv::Mat img(16, 32, CV_8UC3, cv::Scalar(10 * i, 100, 200));
    std::optional<odgs::Pose> p;
    if (i != unposed) p = pose_at(i);
    w.add_frame(img, 0.1 * i, p);
  }
  w.add_view("v0.png", cv::Mat(8, 8, CV_8UC3, cv::Scalar(1, 2, 3)), 3, odgs::Pinhole(4, 4, 4, 4, 8, 8), pose_at(3));
  w.finish();
  return d.string();
}

}  // namespace

TEST(TrainDataset, HoldOutEveryEighthFrame) {
  const Dataset ds = load_dataset(make_log("holdout"), DatasetOptions{});
  EXPECT_EQ(ds.kind, "360vo");
  EXPECT_EQ(ds.num_frames, 10u);
  ASSERT_EQ(ds.test.size(), 2u);  // frames 0 and 8
  EXPECT_EQ(ds.test[0].frame, 0);
  EXPECT_EQ(ds.test[1].frame, 8);
  EXPECT_EQ(ds.test[1].name, "000008.png");
  EXPECT_EQ(ds.train.size(), 8u);
  for (const auto& v : ds.train) EXPECT_FALSE(is_held_out(v.frame, 8));
  ASSERT_EQ(ds.persp.size(), 1u);
  EXPECT_EQ(ds.persp[0].camera->type(), odgs::CameraType::kPinhole);
  EXPECT_EQ(ds.persp[0].frame, 3);  // its ERP frame (whose exposure it shares)
  // BGR 8-bit -> RGB float.
  EXPECT_NEAR(ds.train[0].rgb[0], 200 / 255.0f, 1e-6);
  EXPECT_NEAR(ds.train[0].rgb[2], 10 / 255.0f, 1e-6);
  EXPECT_NEAR(ds.train[0].T_wc.t.x(), 0.1, 1e-9);
  EXPECT_NEAR(camera_extent(ds.train), 1.1 * (0.9 - 3.7 / 8), 1e-5);  // mean x of frames 1..7, 9 is 3.7 / 8
}

TEST(TrainDataset, SceneDepthIsTheMedianOfTheViewsMedianRanges) {
  std::vector<View> views(4);
  EXPECT_EQ(scene_depth(views), 0.0f);  // no range samples at all
  // View 0: ranges 1, 2, 9 (median 2); view 1: 4, 5, 100 (5); view 2: 3 (3); view 3: none.
  views[0].depth_points = {{1, 0, 0}, {0, 2, 0}, {0, 0, 9}};
  views[1].depth_points = {{0, 0, -4}, {3, 4, 0}, {0, 100, 0}};
  views[2].depth_points = {{0, 3, 0}};
  EXPECT_FLOAT_EQ(scene_depth(views), 3.0f);  // median of 2, 5, 3; view 3 does not count
  // Independent of where the cameras are (the samples are in each camera's frame).
  views[1].T_wc.t = {50, 0, 0};
  EXPECT_FLOAT_EQ(scene_depth(views), 3.0f);
}

TEST(TrainDataset, CubemapModeMakesSixFacesPerTrainingFrame) {
  DatasetOptions o;
  o.camera_mode = CameraMode::kCubemap;
  const Dataset ds = load_dataset(make_log("cube"), o);
  EXPECT_EQ(ds.face_size, 8);  // W / 4
  ASSERT_EQ(ds.train.size(), 8u * 6);
  EXPECT_EQ(ds.train[1].name, "000001_right.png");
  EXPECT_EQ(ds.train[1].width(), 8);
  EXPECT_EQ(ds.train[1].face, 1);
  // Face pose = frame pose * face rotation.
  const Eigen::Matrix3d R = ds.train[1].T_wc.rotation();
  EXPECT_TRUE(R.isApprox(odgs::cube_face_rotation(odgs::CubeFace::kRight), 1e-9));
  EXPECT_TRUE(ds.test[0].is_erp());  // evaluation stays on the ERP frames
}

TEST(TrainDataset, MissingPosesAreAnErrorUnlessATrajectoryGivesThem) {
  const std::string dir = make_log("unposed", 3);
  EXPECT_THAT(input_error_message([&] { load_dataset(dir, DatasetOptions{}); }), HasSubstr("have no pose"));
  std::vector<odgs::StampedPose> tum;
  for (int i = 0; i < 10; ++i) tum.push_back({0.1 * i, odgs::Pose(Eigen::Quaterniond::Identity(), Eigen::Vector3d(0, i, 0))});
  const std::string tum_path = (fs::path(dir) / "traj.tum").string();
  odgs::write_tum(tum_path, tum);
  DatasetOptions o;
  o.trajectory = tum_path;
  const Dataset ds = load_dataset(dir, o);
  EXPECT_NEAR(ds.train[2].T_wc.t.y(), 3.0, 1e-9);  // frame 3 (index 2 after holding out frame 0)
  tum.pop_back();
  odgs::write_tum(tum_path, tum);
  EXPECT_THAT(input_error_message([&] { load_dataset(dir, o); }), HasSubstr("no pose within"));
}

TEST(TrainDataset, TransformsJsonConvertsOpenGLAxes) {
  const fs::path d = fresh_dir("ns");
  fs::create_directories(d / "images");
  for (int i = 0; i < 3; ++i)
    cv::imwrite((d / "images" / ("f" + std::to_string(i) + ".png")).string(), cv::Mat(6, 10, CV_8UC3, cv::Scalar(0, 0, 255)));
  std::ofstream(d / "transforms.json") << R"({"camera_model": "OPENCV", "fl_x": 8, "fl_y": 9, "cx": 5, "cy": 3, "w": 10, "h": 6,
    "k1": 0, "k2": 0, "p1": 0, "p2": 0, "ply_file_path": "points.ply",
    "frames": [
      {"file_path": "images/f0.png", "transform_matrix": [[1,0,0,1],[0,1,0,2],[0,0,1,3],[0,0,0,1]]},
      {"file_path": "images/f1.png", "transform_matrix": [[1,0,0,0],[0,1,0,0],[0,0,1,0],[0,0,0,1]]},
      {"file_path": "images/f2.png", "transform_matrix": [[1,0,0,0],[0,1,0,0],[0,0,1,1],[0,0,0,1]]}]})";
  DatasetOptions o;
  o.hold_out_every = 0;
  const Dataset ds = load_dataset(d.string(), o);
  EXPECT_EQ(ds.kind, "transforms.json");
  ASSERT_EQ(ds.train.size(), 3u);
  EXPECT_TRUE(ds.test.empty());
  EXPECT_EQ(ds.init_ply, (d / "points.ply").string());
  const auto& v = ds.train[0];
  EXPECT_EQ(v.camera->type(), odgs::CameraType::kPinhole);
  EXPECT_NEAR(v.T_wc.t.z(), 3.0, 1e-12);
  // An identity OpenGL camera looks along world -Z: our +z (forward) axis maps to -Z, +y (down) to -Y.
  EXPECT_TRUE((v.T_wc.rotation() * Eigen::Vector3d::UnitZ()).isApprox(-Eigen::Vector3d::UnitZ(), 1e-12));
  EXPECT_TRUE((v.T_wc.rotation() * Eigen::Vector3d::UnitY()).isApprox(-Eigen::Vector3d::UnitY(), 1e-12));
  EXPECT_NEAR(ds.train[0].rgb[0], 1.0f, 1e-6);  // red

  std::ofstream(d / "bad.json") << R"({"camera_model": "OPENCV_FISHEYE", "fl_x": 8, "cx": 5, "cy": 3,
    "frames": [{"file_path": "images/f0.png", "transform_matrix": [[1,0,0,0],[0,1,0,0],[0,0,1,0],[0,0,0,1]]}]})";
  EXPECT_THAT(input_error_message([&] { load_dataset((d / "bad.json").string(), o); }), HasSubstr("OPENCV_FISHEYE' is not supported"));
  std::ofstream(d / "dist.json") << R"({"camera_model": "OPENCV", "fl_x": 8, "cx": 5, "cy": 3, "k1": 0.1,
    "frames": [{"file_path": "images/f0.png", "transform_matrix": [[1,0,0,0],[0,1,0,0],[0,0,1,0],[0,0,0,1]]}]})";
  EXPECT_THAT(input_error_message([&] { load_dataset((d / "dist.json").string(), o); }), HasSubstr("distortion 'k1'"));
}

TEST(TrainDataset, EquirectangularTransformsAndBadPaths) {
  const fs::path d = fresh_dir("ns_erp");
  cv::imwrite((d / "e0.png").string(), cv::Mat(8, 16, CV_8UC3, cv::Scalar(0, 255, 0)));
  cv::imwrite((d / "e1.png").string(), cv::Mat(8, 16, CV_8UC3, cv::Scalar(0, 255, 0)));
  std::ofstream(d / "transforms.json") << R"({"camera_model": "EQUIRECTANGULAR", "fl_x": 8, "fl_y": 8, "cx": 8, "cy": 4, "w": 16, "h": 8,
    "frames": [{"file_path": "e0.png", "transform_matrix": [[1,0,0,0],[0,1,0,0],[0,0,1,0],[0,0,0,1]]},
               {"file_path": "e1.png", "transform_matrix": [[1,0,0,0],[0,1,0,0],[0,0,1,0],[0,0,0,1]]}]})";
  DatasetOptions o;
  o.hold_out_every = 0;
  o.camera_mode = CameraMode::kCubemap;
  const Dataset ds = load_dataset((d / "transforms.json").string(), o);
  EXPECT_TRUE(ds.erp);
  EXPECT_EQ(ds.train.size(), 12u);
  EXPECT_THAT(input_error_message([&] { load_dataset((d / "nope").string(), o); }), HasSubstr("does not exist"));
  EXPECT_THAT(input_error_message([] { parse_camera_mode("fisheye"); }), HasSubstr("not one of: erp, cubemap"));
}

// Hostile transforms.json documents are InputErrors naming the file, line and field, never
// yaml-cpp's own exceptions, a silently wrong rotation or a non-finite pose.
TEST(TrainDataset, TransformsJsonRefusesWrongStructuresAndNonRigidPoses) {
  const fs::path d = fresh_dir("ns_bad");
  cv::imwrite((d / "e0.png").string(), cv::Mat(8, 16, CV_8UC3, cv::Scalar(0, 255, 0)));
  DatasetOptions o;
  o.hold_out_every = 0;
  const std::string frame = R"({"file_path": "e0.png", "transform_matrix": [[1,0,0,0],[0,1,0,0],[0,0,1,0],[0,0,0,1]]})";
  const auto error_of = [&](const std::string& name, const std::string& text) {
    std::ofstream(d / name) << text;
    return input_error_message([&] { load_dataset((d / name).string(), o); });
  };
  EXPECT_THAT(error_of("a.json", "[1, 2]"), HasSubstr("must be a JSON object with a 'frames' list"));
  EXPECT_THAT(error_of("b.json", R"({"frames": [1]})"), HasSubstr("frames[0] must be an object"));
  EXPECT_THAT(error_of("c.json", R"({"camera_model": "EQUIRECTANGULAR", "frames": [{"file_path": ["e0.png"]}]})"),
              HasSubstr("'frames[0].file_path' must be a string"));
  EXPECT_THAT(error_of("d.json", R"({"camera_model": ["EQUIRECTANGULAR"], "frames": [)" + frame + "]}"),
              HasSubstr("'camera_model' must be a string"));
  EXPECT_THAT(error_of("e.json", R"({"ply_file_path": {"a": 1}, "camera_model": "EQUIRECTANGULAR", "frames": [)" + frame + "]}"),
              HasSubstr("'ply_file_path' must be a string"));
  EXPECT_THAT(error_of("f.json", R"({"camera_model": "EQUIRECTANGULAR", "w": 1e300, "frames": [)" + frame + "]}"),
              HasSubstr("'w' must be a whole number of pixels"));
  EXPECT_THAT(error_of("g.json", R"({"camera_model": "EQUIRECTANGULAR", "frames": [{"file_path": "e0.png",
    "transform_matrix": [[1,0.5,0,0],[0,1,0,0],[0,0,1,0]]}]})"), HasSubstr("rotation is not orthonormal"));
  EXPECT_THAT(error_of("h.json", R"({"camera_model": "EQUIRECTANGULAR", "frames": [{"file_path": "e0.png",
    "transform_matrix": [[1,0,0,.inf],[0,1,0,0],[0,0,1,0]]}]})"), HasSubstr("translation is not finite"));
  EXPECT_THAT(error_of("i.json", R"({"camera_model": "EQUIRECTANGULAR", "frames": [{"file_path": "e0.png",
    "transform_matrix": [{"a": 1},[0,1,0,0],[0,0,1,0]]}]})"), HasSubstr("row 0 must have 4 numbers"));
  EXPECT_THAT(error_of("j.json", R"({"camera_model": "PINHOLE", "fl_x": 0, "cx": 8, "cy": 4, "frames": [)" + frame + "]}"),
              HasSubstr("frames[0]: pinhole camera needs fx, fy > 0"));
  EXPECT_THAT(error_of("k.json", R"({"camera_model": "EQUIRECTANGULAR", "frames": [{"file_path": "e0.png", "w": 16, "h": 9,
    "transform_matrix": [[1,0,0,0],[0,1,0,0],[0,0,1,0]]}]})"), HasSubstr("transforms.json says 16x9"));
}

// The pinhole ring of the peer comparison loads back with its poses, and --downscale
// reduces images by area averaging with intrinsics scaled to the same rays.
TEST(TrainDataset, RingTransformsJsonLoadsAndDownscales) {
  const fs::path d = fresh_dir("ring");
  odgs::synth::RingSceneOptions ro;
  ro.width = 64, ro.height = 48, ro.cameras = 8, ro.points = 50, ro.samples_per_axis = 1;
  odgs::synth::write_ring_scene(d.string(), ro);
  const auto poses = odgs::synth::ring_poses(ro);
  DatasetOptions o;  // every 8th held out: camera 0
  const Dataset full = load_dataset(d.string(), o);
  ASSERT_EQ(full.train.size(), 7u);
  ASSERT_EQ(full.test.size(), 1u);
  EXPECT_EQ(full.init_ply, (d / "points.ply").string());
  for (const View& v : full.train) {
    EXPECT_TRUE(v.T_wc.t.isApprox(poses[v.frame].t, 1e-6)) << v.name;
    EXPECT_TRUE(v.T_wc.rotation().isApprox(poses[v.frame].rotation(), 1e-6)) << v.name;
  }
  o.downscale = 4;
  const Dataset small = load_dataset(d.string(), o);
  ASSERT_EQ(small.width, 16);
  ASSERT_EQ(small.height, 12);
  const View& a = full.train[2];
  const View& b = small.train[2];
  ASSERT_EQ(b.width(), 16);
  ASSERT_EQ(b.height(), 12);
  // Pixel (i, j) of the small image sees the ray through the centre of its 4x4 block.
  const Eigen::Vector3d ray_small = b.camera->unproject(Eigen::Vector2d(5.5, 7.5));
  const Eigen::Vector3d ray_full = a.camera->unproject(Eigen::Vector2d(22.0, 30.0));
  EXPECT_TRUE(ray_small.isApprox(ray_full, 1e-9));
  // Its colour is the mean of the 4x4 block (INTER_AREA, through 8-bit).
  double mean = 0;
  for (int y = 28; y < 32; ++y)
    for (int x = 20; x < 24; ++x) mean += a.rgb[(static_cast<std::size_t>(y) * 64 + x) * 3 + 1];
  EXPECT_NEAR(b.rgb[(7 * 16 + 5) * 3 + 1], mean / 16.0, 1.0 / 255.0 + 1e-6);
  o.downscale = 5;
  EXPECT_THAT(input_error_message([&] { load_dataset(d.string(), o); }), HasSubstr("not divisible by --downscale 5"));
  o.downscale = 0;
  EXPECT_THAT(input_error_message([&] { load_dataset(d.string(), o); }), HasSubstr("downscale must be in [1, 64]"));
}
