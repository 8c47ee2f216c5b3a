// Options, the scene factory and the log writer of the synthetic generator.
#include <cstdio>
#include <filesystem>
#include <sstream>

#include "odgs/capture/error.h"
#include "odgs/capture/log_io.h"
#include "odgs/synth/synth.h"

#include <nlohmann/json.hpp>
#include "option_error.h"
#include "procedural_scene.h"

namespace odgs::synth {
namespace fs = std::filesystem;

namespace {

// Splitmix64: a fixed, platform-independent stream (std:: distributions are not).
struct PointRng {
  std::uint64_t state;
  std::uint64_t next() {
    std::uint64_t z = (state += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
  }
  double uniform() { return (next() >> 11) * (1.0 / 9007199254740992.0); }  // [0, 1)
};

struct SparsePoint {
  float xyz[3];
  unsigned char rgb[3];
};

// Back-projects `count` random pixels with a hit of one frame (range in metres, BGR image).
void sample_frame_points(const cv::Mat& bgr, const cv::Mat& range, const Pose& T_wc, int count, PointRng* rng,
                         std::vector<SparsePoint>* out) {
  const Equirectangular erp(bgr.cols, bgr.rows);
  for (int tries = 0, made = 0; made < count && tries < 20 * count; ++tries) {
    const int i = static_cast<int>(rng->next() % static_cast<std::uint64_t>(bgr.cols));
    const int j = static_cast<int>(rng->next() % static_cast<std::uint64_t>(bgr.rows));
    const float r = range.at<float>(j, i);
    if (!(r > 0.0f)) continue;
    const Eigen::Vector3d p = T_wc * (erp.unproject({i + 0.5, j + 0.5}) * static_cast<double>(r));
    SparsePoint sp;
    for (int k = 0; k < 3; ++k) sp.xyz[k] = static_cast<float>(p[k] + 0.02 * (rng->uniform() - 0.5));
    const cv::Vec3b c = bgr.at<cv::Vec3b>(j, i);
    sp.rgb[0] = c[2], sp.rgb[1] = c[1], sp.rgb[2] = c[0];
    out->push_back(sp);
    ++made;
  }
}

// Binary little-endian PLY: x y z float, red green blue uchar.
std::string sparse_points_ply(const std::vector<SparsePoint>& points) {
  std::ostringstream s;
  s << "ply\nformat binary_little_endian 1.0\ncomment odgs synth: back-projected training-frame pixels, +-1 cm noise\n"
    << "element vertex " << points.size()
    << "\nproperty float x\nproperty float y\nproperty float z\nproperty uchar red\nproperty uchar green\n"
       "property uchar blue\nend_header\n";
  for (const SparsePoint& p : points) {
    s.write(reinterpret_cast<const char*>(p.xyz), sizeof p.xyz);
    s.write(reinterpret_cast<const char*>(p.rgb), sizeof p.rgb);
  }
  return s.str();
}

}  // namespace

void SynthOptions::check() const {
  if (width < 8 || width % 2 != 0 || width > 16384)
    bad_option("width", "must be an even number in [8, 16384] (height = width / 2), got " + std::to_string(width));
  if (num_frames < 1 || num_frames > 1000000) bad_option("frames", "must be in [1, 1000000], got " + std::to_string(num_frames));
  if (!(fps > 0.0) || !std::isfinite(fps) || fps > 10000.0) bad_option("fps", "must be a positive number <= 10000, got " + std::to_string(fps));
  if (scene != "room" && scene != "corridor") bad_option("scene", "must be 'room' or 'corridor', got '" + scene + "'");
  if (trajectory != "roam" && trajectory != "ego" && trajectory != "rotation")
    bad_option("trajectory", "must be 'roam', 'ego' or 'rotation', got '" + trajectory + "'");
  if (threads < 0 || threads > 1024) bad_option("threads", "must be in [0, 1024] (0 = all cores), got " + std::to_string(threads));
  if (samples_per_axis < 1 || samples_per_axis > 8)
    bad_option("samples", "must be in [1, 8] (rays per pixel = samples^2), got " + std::to_string(samples_per_axis));
  if (persp_every < 0) bad_option("persp-every", "must be >= 0 (0 = no perspective views), got " + std::to_string(persp_every));
  if (persp_size < 8 || persp_size > 8192) bad_option("persp-size", "must be in [8, 8192], got " + std::to_string(persp_size));
  if (sparse_points < 0) bad_option("points", "must be >= 0 (0 = no points3d.ply), got " + std::to_string(sparse_points));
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
  const bool want_points = options.sparse_points > 0;
  const int training_frames = total - (total + 7) / 8;
  const int points_per_frame = training_frames > 0 ? (options.sparse_points + training_frames - 1) / training_frames : 0;
  PointRng rng{options.seed ^ 0x5EEDull};
  std::vector<SparsePoint> points;
  for (int k = 0; k < total; ++k) {
    render_erp(*scene, poses[k], options.width, options.samples_per_axis, options.threads, &bgr,
               options.depth || want_points ? &range : nullptr);
    if (want_points && k % 8 != 0) sample_frame_points(bgr, range, poses[k], points_per_frame, &rng, &points);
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
  if (want_points && !points.empty()) {
    if (points.size() > static_cast<std::size_t>(options.sparse_points)) points.resize(options.sparse_points);
    write_file_atomic((fs::path(dir) / "points3d.ply").string(), sparse_points_ply(points));
  }

  // What produced the log (for humans and cache checks).
  nlohmann::ordered_json s;
  s["generator"] = "odgs synth";
  s["scene"] = options.scene;
  s["trajectory"] = poses_in.empty() ? options.trajectory : std::string("custom");
  s["seed"] = options.seed;
  s["width"] = options.width;
  s["height"] = options.width / 2;
  s["frames"] = total;
  s["fps"] = options.fps;
  s["samples_per_axis"] = options.samples_per_axis;
  s["depth"] = options.depth;
  s["persp_every"] = options.persp_every;
  s["persp_size"] = options.persp_size;
  s["views"] = views;
  s["sparse_points"] = want_points ? points.size() : 0;
  write_file_atomic((fs::path(dir) / "synth.json").string(), s.dump(2) + "\n");
}

}  // namespace odgs::synth
