#pragma once
// Deterministic procedural-scene generator: a textured room (or corridor) with boxes,
// ray traced into ERP frames (+ range depth) and pinhole test views, written as a
// 360VO-style log. Used by the tests (tiny sizes) and as the bundled default data set.
#include <opencv2/core.hpp>
#include <cstdint>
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
  void check() const;            // throws InputError naming the field
};

// Surface hit of a ray: distance along the (unit) ray and sRGB colour (0..1, BGR order).
struct Hit {
  double range = 0.0;
  float bgr[3] = {0, 0, 0};
  Eigen::Vector3d normal = Eigen::Vector3d::Zero();
  bool hit = false;
};

class Scene {
 public:
  virtual ~Scene() = default;
  virtual Hit intersect(const Eigen::Vector3d& origin, const Eigen::Vector3d& unit_dir) const = 0;
  // Axis-aligned bounds of the free space where cameras may move (world frame).
  virtual Eigen::AlignedBox3d free_space() const = 0;
  // Points on the scene surfaces with their colour (for initialising Gaussian models in
  // tests and benchmarks): deterministic for a seed.
  virtual void sample_surface(std::size_t count, std::uint64_t seed, std::vector<Eigen::Vector3d>* points,
                              std::vector<Eigen::Vector3f>* rgb) const = 0;
};

std::unique_ptr<Scene> make_scene(const SynthOptions& options);
// Camera-to-world poses of the configured trajectory (num_frames of them).
std::vector<Pose> make_trajectory(const SynthOptions& options, const Scene& scene);

// Ray traced ERP image (CV_8UC3 BGR, width x width/2) and range (CV_32F metres).
void render_erp(const Scene& scene, const Pose& T_wc, int width, int samples_per_axis, int threads,
                cv::Mat* bgr, cv::Mat* range);
void render_camera(const Scene& scene, const CameraModel& camera, const Pose& T_wc, int samples_per_axis,
                   int threads, cv::Mat* bgr, cv::Mat* range);

using Progress = std::function<void(int done, int total)>;
// Writes a full log to `dir` (images/, depth/, gt.txt, persp/). `poses` overrides the
// trajectory when non-empty (tests build hard cases: pure rotation, fast yaw ...).
void write_synth_log(const std::string& dir, const SynthOptions& options, const std::vector<Pose>& poses = {},
                     const Progress& progress = {});

}  // namespace odgs::synth
