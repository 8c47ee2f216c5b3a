// Pinhole ring around the spheres scene, written as a nerfstudio transforms.json data set:
// the setting of the OpenSplat CPU measurements (peers.md §1.5), so the trainer can be put
// side by side with them on the same kind of data.
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <opencv2/imgcodecs.hpp>
#include <nlohmann/json.hpp>
#include <sstream>

#include "odgs/capture/error.h"
#include "odgs/capture/log_io.h"
#include "odgs/synth/synth.h"
#include "option_error.h"
#include "random.h"

namespace odgs::synth {
namespace fs = std::filesystem;

namespace {

constexpr double kPi = 3.14159265358979323846;

std::string fmt(double v) {
  char b[40];
  std::snprintf(b, sizeof b, "%.9g", v);
  return b;
}

}  // namespace

void RingSceneOptions::check() const {
  if (width < 8 || width > 8192) bad_option("width", "must be in [8, 8192], got " + std::to_string(width));
  if (height < 8 || height > 8192) bad_option("height", "must be in [8, 8192], got " + std::to_string(height));
  if (cameras < 2 || cameras > 100000) bad_option("frames", "must be in [2, 100000] cameras, got " + std::to_string(cameras));
  if (!(radius > 0.5) || !std::isfinite(radius)) bad_option("radius", "must be > 0.5 m");
  if (!(min_elevation_deg > 0) || !(max_elevation_deg >= min_elevation_deg) || !(max_elevation_deg < 89))
    bad_option("elevation", "needs 0 < min <= max < 89 degrees");
  if (!(focal_factor > 0.05) || !std::isfinite(focal_factor)) bad_option("focal", "must be > 0.05 (focal length / width)");
  if (samples_per_axis < 1 || samples_per_axis > 8) bad_option("samples", "must be in [1, 8], got " + std::to_string(samples_per_axis));
  if (points < 0) bad_option("points", "must be >= 0, got " + std::to_string(points));
  if (threads < 0 || threads > 1024) bad_option("threads", "must be in [0, 1024] (0 = all cores)");
}

std::vector<Pose> ring_poses(const RingSceneOptions& o) {
  o.check();
  const Eigen::Vector3d target(0, 0, 0.4);
  std::vector<Pose> poses;
  for (int k = 0; k < o.cameras; ++k) {
    const double az = 2.0 * kPi * k / o.cameras;
    const double el = (o.min_elevation_deg + (o.max_elevation_deg - o.min_elevation_deg) * k / (o.cameras - 1)) * kPi / 180.0;
    const Eigen::Vector3d c = target + o.radius * Eigen::Vector3d(std::cos(az) * std::cos(el), std::sin(az) * std::cos(el), std::sin(el));
    // OpenCV camera axes: z towards the target, x right (horizontal), y down.
    const Eigen::Vector3d z = (target - c).normalized();
    const Eigen::Vector3d x = z.cross(Eigen::Vector3d::UnitZ()).normalized();
    const Eigen::Vector3d y = z.cross(x);
    Eigen::Matrix3d R;
    R << x, y, z;
    poses.emplace_back(Eigen::Quaterniond(R), c);
  }
  return poses;
}

void write_ring_scene(const std::string& dir, const RingSceneOptions& o, const Progress& progress) {
  o.check();
  const fs::path images = fs::path(dir) / "images";
  if (fs::is_directory(images) && !fs::is_empty(images))
    throw InputError(images.string(), 0, "already contains files; odgs synth writes into a new or empty directory");
  fs::create_directories(images);
  const auto scene = make_spheres_scene(o.seed);
  const std::vector<Pose> poses = ring_poses(o);
  const double f = o.focal_factor * o.width;
  const Pinhole camera(f, f, o.width / 2.0, o.height / 2.0, o.width, o.height);
  // nerfstudio / OpenSplat transforms.json (OPENCV model without distortion).
  nlohmann::ordered_json js = {{"camera_model", "OPENCV"}, {"fl_x", f}, {"fl_y", f}, {"cx", o.width / 2.0},
                               {"cy", o.height / 2.0}, {"w", o.width}, {"h", o.height}, {"k1", 0}, {"k2", 0},
                               {"p1", 0}, {"p2", 0}, {"ply_file_path", "points.ply"}};
  nlohmann::ordered_json frames = nlohmann::ordered_json::array();
  const Eigen::Matrix3d cv_to_gl = Eigen::Vector3d(1, -1, -1).asDiagonal();
  for (int k = 0; k < o.cameras; ++k) {
    cv::Mat bgr;
    render_camera(*scene, camera, poses[k], o.samples_per_axis, o.threads, &bgr, nullptr);
    char name[32];
    std::snprintf(name, sizeof name, "%04d.png", k);
    std::vector<unsigned char> png;
    cv::imencode(".png", bgr, png);
    write_file_atomic((images / name).string(), std::string(png.begin(), png.end()));
    const Eigen::Matrix3d R = poses[k].rotation() * cv_to_gl;
    const Eigen::Vector3d& t = poses[k].t;
    nlohmann::ordered_json m = nlohmann::ordered_json::array();
    for (int r = 0; r < 4; ++r) {
      nlohmann::ordered_json row = nlohmann::ordered_json::array();
      for (int c = 0; c < 4; ++c) row.push_back(r == 3 ? (c == 3 ? 1.0 : 0.0) : (c == 3 ? t[r] : R(r, c)));
      m.push_back(row);
    }
    frames.push_back({{"file_path", std::string("images/") + name}, {"transform_matrix", m}});
    if (progress) progress(k + 1, o.cameras);
  }
  js["frames"] = frames;
  // Surface samples with +-1 cm jitter (the peer generator's points.ply), ASCII PLY.
  std::vector<Eigen::Vector3d> pts;
  std::vector<Eigen::Vector3f> rgb;
  scene->sample_surface(static_cast<std::size_t>(o.points), o.seed, &pts, &rgb);
  Rng rng(o.seed ^ 0x9017ull);
  std::ostringstream ply;
  ply << "ply\nformat ascii 1.0\ncomment odgs synth: spheres scene surface samples, +-1 cm jitter\nelement vertex "
      << pts.size()
      << "\nproperty float x\nproperty float y\nproperty float z\nproperty uchar red\nproperty uchar green\n"
         "property uchar blue\nend_header\n";
  for (std::size_t i = 0; i < pts.size(); ++i) {
    for (int k = 0; k < 3; ++k) ply << fmt(static_cast<float>(pts[i][k] + rng.uniform(-0.01, 0.01))) << ' ';
    for (int k = 0; k < 3; ++k)
      ply << static_cast<int>(std::lround(std::clamp(rgb[i][k], 0.0f, 1.0f) * 255.0f)) << (k < 2 ? ' ' : '\n');
  }
  write_file_atomic((fs::path(dir) / "points.ply").string(), ply.str());
  write_file_atomic((fs::path(dir) / "transforms.json").string(), js.dump(2) + "\n");
}

}  // namespace odgs::synth
