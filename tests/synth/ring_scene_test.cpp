// The peer-comparison scene (spheres on a checkerboard under a sky) and its pinhole ring
// written as transforms.json: geometry of the ring, known ray hits, surface samples,
// determinism and bad options.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <iterator>

#include "odgs/capture/error.h"
#include "odgs/synth/synth.h"

namespace fs = std::filesystem;

namespace odgs::synth {
namespace {

fs::path fresh_dir(const std::string& name) {
  const fs::path d = fs::temp_directory_path() / ("odgs_ring_" + std::to_string(::getpid())) / name;
  fs::remove_all(d);
  return d;
}

std::string slurp(const fs::path& p) {
  std::ifstream f(p, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(f), {});
}

TEST(RingScene, CamerasSitOnTheRingAndLookAtTheCentre) {
  RingSceneOptions o;
  o.cameras = 12;
  const auto poses = ring_poses(o);
  ASSERT_EQ(poses.size(), 12u);
  const Eigen::Vector3d target(0, 0, 0.4);
  for (std::size_t k = 0; k < poses.size(); ++k) {
    const Eigen::Vector3d c = poses[k].t;
    EXPECT_NEAR((c - target).norm(), o.radius, 1e-9);
    const double elevation = std::asin((c - target).z() / o.radius) * 180.0 / M_PI;
    EXPECT_NEAR(elevation, o.min_elevation_deg + (o.max_elevation_deg - o.min_elevation_deg) * k / 11.0, 1e-9);
    const Eigen::Matrix3d R = poses[k].rotation();
    EXPECT_TRUE((R.col(2)).isApprox((target - c).normalized(), 1e-9)) << "camera " << k << " does not face the centre";
    EXPECT_NEAR(R.col(0).z(), 0.0, 1e-9);  // x axis horizontal: no roll
    EXPECT_GT(R.col(1).dot(-Eigen::Vector3d::UnitZ()), 0.0);  // image y points down in the world
    EXPECT_NEAR(R.determinant(), 1.0, 1e-9);
  }
}

TEST(SpheresScene, KnownRaysAndSurfaceSamples) {
  const auto scene = make_spheres_scene(0);
  // Straight down from above the ring hits the ground plane at z = 0.
  const Hit down = scene->intersect(Eigen::Vector3d(3.5, 3.5, 2.0), -Eigen::Vector3d::UnitZ());
  ASSERT_TRUE(down.hit);
  EXPECT_NEAR(down.range, 2.0, 1e-12);
  EXPECT_TRUE(down.normal.isApprox(Eigen::Vector3d::UnitZ()));
  // Straight up: sky (no hit), blue-ish (BGR: blue >= red).
  const Hit up = scene->intersect(Eigen::Vector3d(3.5, 3.5, 2.0), Eigen::Vector3d::UnitZ());
  EXPECT_FALSE(up.hit);
  EXPECT_GT(up.bgr[0], up.bgr[2]);
  // Straight down onto the centre sphere (radius 0.8-0.95, resting on the ground): its top.
  const Hit top = scene->intersect(Eigen::Vector3d(0, 0, 5.0), -Eigen::Vector3d::UnitZ());
  ASSERT_TRUE(top.hit);
  EXPECT_EQ(top.surface, 1);
  EXPECT_GE(top.range, 5.0 - 1.9 - 1e-9);
  EXPECT_LE(top.range, 5.0 - 1.6 + 1e-9);
  EXPECT_TRUE(top.normal.isApprox(Eigen::Vector3d::UnitZ(), 1e-9));
  std::vector<Eigen::Vector3d> pts;
  std::vector<Eigen::Vector3f> rgb;
  scene->sample_surface(2000, 1, &pts, &rgb);
  ASSERT_EQ(pts.size(), 2000u);
  ASSERT_EQ(rgb.size(), 2000u);
  int on_spheres = 0;
  for (std::size_t i = 0; i < pts.size(); ++i) {
    EXPECT_GE(pts[i].z(), -1e-9);
    EXPECT_NEAR(scene->clearance(pts[i]), 0.0, 1e-9) << "sample " << i << " is off every surface";
    if (pts[i].z() > 1e-6) ++on_spheres;
  }
  EXPECT_GT(on_spheres, 100);  // spheres get their share of the area
  EXPECT_LT(on_spheres, 1000);
}

TEST(RingScene, WritesADeterministicTransformsJsonDataSet) {
  RingSceneOptions o;
  o.width = 48, o.height = 36, o.cameras = 5, o.points = 300, o.samples_per_axis = 1;
  const fs::path a = fresh_dir("a"), b = fresh_dir("b");
  o.threads = 1;
  write_ring_scene(a.string(), o);
  o.threads = 3;
  write_ring_scene(b.string(), o);
  for (const char* f : {"transforms.json", "points.ply", "images/0000.png", "images/0004.png"}) {
    ASSERT_TRUE(fs::exists(a / f)) << f;
    EXPECT_EQ(slurp(a / f), slurp(b / f)) << f << " differs between runs";
  }
  const std::string js = slurp(a / "transforms.json");
  EXPECT_NE(js.find("\"camera_model\": \"OPENCV\""), std::string::npos);
  EXPECT_NE(js.find("\"fl_x\": 43.2"), std::string::npos);  // 0.9 * 48
  EXPECT_NE(js.find("\"ply_file_path\": \"points.ply\""), std::string::npos);
  EXPECT_NE(slurp(a / "points.ply").find("element vertex 300\n"), std::string::npos);
  // A second write into the same directory is refused.
  EXPECT_THROW(write_ring_scene(a.string(), o), InputError);
  o.cameras = 1;
  EXPECT_THROW(o.check(), InputError);
}

}  // namespace
}  // namespace odgs::synth
