// Options, the scene factory and the log writer of the synthetic generator.
#include <cstdio>
#include <filesystem>
#include <sstream>

#include "odgs/capture/error.h"
#include "odgs/capture/log_io.h"
#include "odgs/synth/synth.h"
#include "procedural_scene.h"

namespace odgs::synth {
namespace fs = std::filesystem;

namespace {

[[noreturn]] void bad(const std::string& field, const std::string& message) {
  throw InputError("synth option '" + field + "' (--" + field + ")", 0, message);
}

}  // namespace

void SynthOptions::check() const {
  if (width < 8 || width % 2 != 0 || width > 16384)
    bad("width", "must be an even number in [8, 16384] (height = width / 2), got " + std::to_string(width));
  if (num_frames < 1 || num_frames > 1000000) bad("frames", "must be in [1, 1000000], got " + std::to_string(num_frames));
  if (!(fps > 0.0) || !std::isfinite(fps) || fps > 10000.0) bad("fps", "must be a positive number <= 10000, got " + std::to_string(fps));
  if (scene != "room" && scene != "corridor") bad("scene", "must be 'room' or 'corridor', got '" + scene + "'");
  if (trajectory != "roam" && trajectory != "ego" && trajectory != "rotation")
    bad("trajectory", "must be 'roam', 'ego' or 'rotation', got '" + trajectory + "'");
  if (threads < 0 || threads > 1024) bad("threads", "must be in [0, 1024] (0 = all cores), got " + std::to_string(threads));
  if (samples_per_axis < 1 || samples_per_axis > 8)
    bad("samples", "must be in [1, 8] (rays per pixel = samples^2), got " + std::to_string(samples_per_axis));
  if (persp_every < 0) bad("persp-every", "must be >= 0 (0 = no perspective views), got " + std::to_string(persp_every));
  if (persp_size < 8 || persp_size > 8192) bad("persp-size", "must be in [8, 8192], got " + std::to_string(persp_size));
}

std::unique_ptr<Scene> make_scene(const SynthOptions& options) {
  options.check();
  return std::make_unique<ProceduralScene>(options.scene, options.seed);
}

void write_synth_log(const std::string& dir, const SynthOptions& options, const std::vector<Pose>& poses_in,
                     const Progress& progress) {
  options.check();
  const fs::path images = fs::path(dir) / "images";
  if (fs::is_directory(images) && !fs::is_empty(images))
    throw InputError(images.string(), 0, "already contains files; odgs synth writes into a new or empty directory");
  const auto scene = make_scene(options);
  const std::vector<Pose> poses = poses_in.empty() ? make_trajectory(options, *scene) : poses_in;
  const int total = static_cast<int>(poses.size());

  LogWriter writer(dir);
  const Pinhole face_camera = cube_face_camera(options.persp_size);
  const CubeFace faces[4] = {CubeFace::kFront, CubeFace::kRight, CubeFace::kBack, CubeFace::kLeft};
  int views = 0;
  cv::Mat bgr, range;
  for (int k = 0; k < total; ++k) {
    render_erp(*scene, poses[k], options.width, options.samples_per_axis, options.threads, &bgr,
               options.depth ? &range : nullptr);
    writer.add_frame(bgr, k / options.fps, poses[k], options.depth ? range : cv::Mat());
    if (options.persp_every > 0 && k % options.persp_every == 0) {
      for (const CubeFace face : faces) {
        const Pose T_wv = poses[k] * Pose(Eigen::Quaterniond(cube_face_rotation(face)), Eigen::Vector3d::Zero());
        cv::Mat view;
        render_camera(*scene, face_camera, T_wv, options.samples_per_axis, options.threads, &view, nullptr);
        char name[64];
        std::snprintf(name, sizeof name, "%06d_%s.png", k, to_string(face));
        writer.add_view(name, view, k, face_camera, T_wv);
        ++views;
      }
    }
    if (progress) progress(k + 1, total);
  }
  writer.finish();

  // What produced the log (for humans and cache checks).
  std::ostringstream s;
  s << "{\n  \"generator\": \"odgs synth\",\n  \"scene\": \"" << options.scene << "\",\n  \"trajectory\": \""
    << (poses_in.empty() ? options.trajectory : std::string("custom")) << "\",\n  \"seed\": " << options.seed
    << ",\n  \"width\": " << options.width << ",\n  \"height\": " << options.width / 2 << ",\n  \"frames\": " << total
    << ",\n  \"fps\": " << options.fps << ",\n  \"samples_per_axis\": " << options.samples_per_axis
    << ",\n  \"depth\": " << (options.depth ? "true" : "false") << ",\n  \"persp_every\": " << options.persp_every
    << ",\n  \"persp_size\": " << options.persp_size << ",\n  \"views\": " << views << "\n}\n";
  write_file_atomic((fs::path(dir) / "synth.json").string(), s.str());
}

}  // namespace odgs::synth
