#pragma once
// Deterministic procedural-scene generator: a textured room (or corridor) with boxes,
// ray traced into ERP frames (+ range depth) and pinhole test views, written as a
// 360VO-style log. Used by the tests (tiny sizes) and as the bundled default data set.
#include <opencv2/core.hpp>
#include <cstdint>
#include <array>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "odgs/capture/camera_model.h"
#include "odgs/capture/pose.h"

namespace odgs::synth {

struct SynthOptions {
  int width = 512;               // ERP width; height = width / 2
  int num_frames = 60;
  double fps = 10.0;
  std::string scene = "room";    // "room" | "corridor"
  std::string trajectory = "roam";  // "roam" (forward path) | "ego" (circle, facing out) | "rotation" (pure yaw)
  std::uint64_t seed = 0;
  int threads = 0;               // 0 = hardware concurrency
  int samples_per_axis = 2;      // supersampling: samples_per_axis^2 rays per pixel
  bool depth = true;             // write depth/ (ray range, mm)
  int persp_every = 10;          // perspective views every N frames (0 = none)
  int persp_size = 128;          // square 90-degree views: front/right/back/left
  // points3d.ply: a sparse coloured point cloud standing in for an SfM result (as in the
  // benchmark data): pixels of the training frames (every frame but each 8th, the trainer's
  // default hold-out) back-projected with the exact range and pose, +-1 cm noise. 0 = none.
  int sparse_points = 10000;
  void check() const;            // throws InputError naming the field
};

// Surface hit of a ray: distance along the (unit) ray, sRGB colour (0..1, BGR order) and
// the unit surface normal facing the ray origin.
struct Hit {
  double range = 0.0;
  float bgr[3] = {0, 0, 0};
  Eigen::Vector3d normal = Eigen::Vector3d::Zero();
  bool hit = false;
  int surface = -1;  // id of the surface hit (distinct per wall / box face), -1 = none
};

class Scene {
 public:
  virtual ~Scene() = default;
  virtual Hit intersect(const Eigen::Vector3d& origin, const Eigen::Vector3d& unit_dir) const = 0;
  // Range only (no shading), 0 when nothing is hit. Default: intersect().range.
  virtual double trace_range(const Eigen::Vector3d& origin, const Eigen::Vector3d& unit_dir) const;
  // Distance from `p` to the nearest surface; negative inside solid geometry or outside
  // the enclosure. Default: minimum ray range over a fixed sphere of directions (approximate).
  virtual double clearance(const Eigen::Vector3d& p) const;
  // Axis-aligned bounds of the free space where cameras may move (world frame).
  virtual Eigen::AlignedBox3d free_space() const = 0;
  // Points on the scene surfaces with their colour (for initialising Gaussian models in
  // tests and benchmarks): deterministic for a seed.
  virtual void sample_surface(std::size_t count, std::uint64_t seed, std::vector<Eigen::Vector3d>* points,
                              std::vector<Eigen::Vector3f>* rgb) const = 0;
};

// The procedural scene of options.scene / options.seed. The layout does not depend on
// options.trajectory: every trajectory of a seed sees the same scene.
//   room:     interior [0, 8] x [0, 6] x [0, 3] m, 7-10 boxes along the walls and corners.
//   corridor: L-shaped, bounds [0, 14] x [0, 10] x [0, 3]; 3 m wide legs along y = [0, 3]
//             and x = [11, 14]; 10-13 boxes along the walls.
std::unique_ptr<Scene> make_scene(const SynthOptions& options);
// Camera-to-world poses of the configured trajectory (num_frames of them), at least
// kMinClearance from every surface of `scene` (checked: throws std::logic_error otherwise).
//   roam:     forward along the scene's track at 1 m/s (0.1 m per frame at 10 fps; the
//             corridor's open track shortens the step when it would run out), heading
//             along the path with yaw sway and pitch/roll wobble, height 0.88-1.12 m.
//   ego:      circle of radius 0.5 m at 1 m height, camera facing outwards, level.
//   rotation: pure yaw in place at 1 m height.
// ego / rotation turn by min(2 pi / num_frames, 0.15 rad) per frame.
constexpr double kMinClearance = 0.5;
std::vector<Pose> make_trajectory(const SynthOptions& options, const Scene& scene);

// Ray traced ERP image (CV_8UC3 BGR, width x width/2) and range (CV_32F metres) of the
// ray through each pixel centre; colour averages samples_per_axis^2 stratified rays (fixed
// pattern). threads <= 0 = hardware concurrency; the result does not depend on it.
// Either output may be null.
void render_erp(const Scene& scene, const Pose& T_wc, int width, int samples_per_axis, int threads,
                cv::Mat* bgr, cv::Mat* range);
// Same for any camera model (range is along the ray, not z-depth).
void render_camera(const Scene& scene, const CameraModel& camera, const Pose& T_wc, int samples_per_axis,
                   int threads, cv::Mat* bgr, cv::Mat* range);

using Progress = std::function<void(int done, int total)>;
// Writes a full log to `dir` (images/, depth/, gt.txt, persp/, synth.json) through
// odgs::LogWriter; timestamps are k / fps. Perspective views (front/right/back/left cube
// faces, persp_size^2) of every persp_every-th frame are named NNNNNN_<face>.png with
// T_wc = T_wc_erp * cube_face_rotation(face). `poses` overrides the trajectory when
// non-empty (tests build hard cases: pure rotation, fast yaw ...); its size then sets the
// number of frames. Throws InputError when dir/images/ already holds files. Same options
// (and poses) => byte-identical files.
void write_synth_log(const std::string& dir, const SynthOptions& options, const std::vector<Pose>& poses = {},
                     const Progress& progress = {});

// A camera's auto exposure and white balance, for logs that need them: frame k's gain per
// channel, exp(amplitude x sin(2 pi k / period + phase_c)), phases 0, 0.6, 1.2 rad (the
// overall gain and a colour cast both wander; amplitude 0 = gain 1).
std::array<float, 3> exposure_gain(std::int64_t frame, double amplitude, int period);

// Copies the 360VO log `in` to `out` (new or empty) with every frame's image and its
// perspective views multiplied by exposure_gain(frame id, amplitude, period) (8-bit,
// rounded and clipped like a sensor) and writes out/exposure.txt ("frame_id gain_r gain_g
// gain_b" per frame). Everything else is copied as it is. Throws InputError naming the
// file for a bad log, a non-empty `out`, amplitude outside [0, 2] or period < 2.
void reexpose_log(const std::string& in, const std::string& out, double amplitude, int period,
                  const Progress& progress = {});

// The peer-comparison scene: five checker-textured spheres on a checkerboard ground plane
// (z = 0, z up) under a sky gradient, re-creating the scene OpenSplat's CPU figures were
// measured on (../shared/reference/peers.md §1.5). Deterministic for a seed.
std::unique_ptr<Scene> make_spheres_scene(std::uint64_t seed);

// A pinhole ring around the spheres scene, written as a nerfstudio transforms.json data set
// (camera_model OPENCV without distortion, OpenGL camera-to-world matrices) the way the peer
// measurement was set up: `cameras` cameras on a circle of `radius` m, elevation rising
// linearly from min to max degrees, each looking at the scene centre, focal length
// focal_factor * width.
struct RingSceneOptions {
  int width = 640, height = 480;
  int cameras = 40;
  double radius = 4.0;
  double min_elevation_deg = 6.0, max_elevation_deg = 34.0;
  double focal_factor = 0.9;
  int samples_per_axis = 2;  // supersampling, samples^2 rays per pixel
  int points = 20000;        // points.ply: surface samples with +-1 cm jitter (ASCII, x y z red green blue)
  std::uint64_t seed = 0;
  int threads = 0;
  void check() const;        // throws InputError naming the field
};
// Camera-to-world poses (OpenCV camera axes) of the ring.
std::vector<Pose> ring_poses(const RingSceneOptions& options);
// Writes DIR/images/NNNN.png, DIR/transforms.json (ply_file_path = points.ply), DIR/points.ply.
// Throws InputError when DIR/images/ already holds files.
void write_ring_scene(const std::string& dir, const RingSceneOptions& options, const Progress& progress = {});

}  // namespace odgs::synth
