#pragma once
// The incremental mapper's checkpoint: everything needed to resume mapping (the Gaussian
// model, the training views with their images and poses, and the stream position) in ONE
// versioned file, written atomically so that a crash (kill -9, power cut) at any moment leaves
// the previous checkpoint loadable.
//
// File layout (version 1; all integers little endian):
//   offset 0   char[8]  "ODGSCKPT"
//          8   u32      version (1)
//         12   u64      total file size in bytes (truncation is told apart from corruption)
//         20   u64      FNV-1a 64 of bytes [0, 20) (a damaged size field reads as corrupt)
//         28   u32      section count, then per section: char[4] tag, u64 length, bytes:
//                "HEAD"  text header, one "key value" per line (see map_checkpoint.cpp):
//                        scalar fields, source, and one "view" line per CheckpointView;
//                        numbers are shortest round-trip decimals, so doubles are exact
//                "META"  metadata_json, verbatim
//                "GAUS"  u64 N, i32 active_sh_degree, i32 max_sh_degree, then the raw float32
//                        arrays mean[3N] log_scale[3N] quat[4N] opacity[N] sh[48N]
//                "IMG "  one per view, in view order: the image as PNG (0 bytes: no image)
//                "DPTS"  optional (absent in older files = none): per view in view order, u32 M
//                        then float32 xyz[3M], its camera-frame range samples
//                "TRST"  optional (absent in older files: resume restarts the optimiser): u64 N
//                        (= GAUS count), i64 Adam steps, per Param in enum order the float32
//                        Adam first then second moments [N * width], the densification
//                        statistics grad_accum denom max_radius threshold error_accum
//                        (float32 [N] each), then two strings (u32 length, bytes): the
//                        trainer's and the mapper's std::mt19937_64 state as operator<< writes it
//                "VSTA"  optional: u32 view count, then per view f64 pose Adam m[6] v[6],
//                        i32 t, f64 last_loss, i64 last_fitted, i32 iterations
//                "EXPO"  optional (absent: every view's exposure is the identity): u32 view
//                        count, then per view f32 log_gain[3] (the exposure used), f32
//                        log_gain[3] (its fit against the map), u8 fitted
//                        (MapperOptions::optimise_exposure)
//   last 8 bytes  u64   FNV-1a 64 of every byte before it
// Readers skip sections with unknown tags, so a version-1 writer may add sections later.
#include <opencv2/core.hpp>
#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "odgs/capture/pose.h"
#include "odgs/splat/densify.h"
#include "odgs/splat/exposure.h"
#include "odgs/splat/gaussian_model.h"

namespace odgs::splat {

// A view's optimisation state (its photometric pose correction's Adam and replay statistics).
struct CheckpointViewState {
  std::array<double, 6> pose_adam_m{}, pose_adam_v{};
  int pose_adam_t = 0;
  double last_loss = 1.0;
  long long last_fitted = -1;
  int iterations = 0;
};

// A view's exposure (MapperOptions::optimise_exposure).
struct CheckpointExposure {
  Exposure exposure;         // the view's exposure (its fit relative to the views' mean fit)
  Exposure fit;              // its latest fit against the map
  bool initialised = false;  // fitted against the map yet
};

// The optimiser's state, so that a resumed run continues where the checkpoint was taken
// instead of restarting Adam (whose first steps after a restart are large) and the
// densification statistics.
struct TrainingState {
  long long adam_steps = 0;
  std::array<std::vector<float>, kNumParams> adam_m, adam_v;  // [model.size() * kParamWidth[p]]
  DensifyStats densify;                                        // [model.size()] each
  std::string trainer_rng, mapper_rng;  // std::mt19937_64 state as its operator<< writes it
};

// One training view of the incremental mapper.
struct CheckpointView {
  std::string name;                // input image file name
  std::int64_t frame_index = 0;    // index in the input stream
  double timestamp = 0;
  int width = 0, height = 0;       // ERP (the camera is Equirectangular(width, height))
  odgs::Pose T_wc_frontend;        // pose from the front end
  odgs::Pose T_correction;         // photometric correction: T_wc = T_wc_frontend * T_correction
  bool keyframe = false;
  cv::Mat image_bgr;               // CV_8UC3 width x height, or empty; stored as PNG (lossless)
  std::vector<Eigen::Vector3f> depth_points;  // camera-frame range samples (View::depth_points)
  std::optional<CheckpointViewState> state;   // absent in older files
  std::optional<CheckpointExposure> exposure; // absent: the identity (all views have one or none)
};

struct MapCheckpoint {
  static constexpr int kVersion = 1;
  GaussianModel model;
  std::vector<CheckpointView> views;
  std::int64_t frames_consumed = 0;   // frames of the source read so far (resume skips them)
  long long mapper_iterations = 0;
  double metric_scale = 1.0;          // scale applied to the front end (1 = none)
  bool scale_is_metric = false;
  std::string source;                 // the log / device it was built from
  std::string metadata_json;          // free-form JSON text the node adds; stored verbatim
  std::optional<TrainingState> training;  // absent in older files
};

// Writes `ckpt` to `path` atomically (temp file in the same directory, fsync, rename, fsync
// of the directory). Also removes temp files that an earlier, killed save of the same path
// left behind. Throws std::invalid_argument for a checkpoint that could not be loaded back
// (inconsistent model, image of the wrong type or size, non-finite pose or scale, W != 2H)
// and InputError when the file cannot be written.
void save_checkpoint(const std::string& path, const MapCheckpoint& ckpt);

// Reads a checkpoint. Throws odgs::InputError naming the file and what is wrong: "not an
// odgs checkpoint", "checkpoint version V is newer than this build reads (1)", "truncated",
// "corrupt" (checksum mismatch or malformed content). Never trusts a length in the file.
MapCheckpoint load_checkpoint(const std::string& path);

}  // namespace odgs::splat
