#pragma once
// `odgs eval depth` as library code: a map's rendered range against a log's ray-cast depth/
// at its frames (every Nth, the held-out convention), at the log's ground-truth poses or at
// the poses of a TUM trajectory (a mapping node's trajectory.tum).
#include <opencv2/core.hpp>

#include <optional>
#include <string>

#include "odgs/splat/depth_eval.h"
#include "odgs/splat/gaussian_model.h"

namespace odgs::runtime {

struct MapDepthEvalOptions {
  int every = 8;               // frames i with i % every == 0 (train.hold_out_every); 0 = all
  std::string poses_tum;       // "" = the log's gt.txt
  double max_dt = 0.005;       // TUM association tolerance, seconds
  double scale = 1.0;          // map units -> metres (1: a metric map)
  float min_alpha = 0.5f;      // rays the map leaves below this alpha are empty (counted apart)
  int threads = 0;             // rasterizer threads
  bool progress = true;        // one line per frame on stderr
  // "" = none; else DIR/<frame>.depth_error.png per frame: the navigation statistic's signed
  // relative error (r - r_gt) / r_gt, colour-mapped (jet) from -error_image_max (dark blue:
  // the map is too near) through 0 (green) to +error_image_max (dark red: too far), saturating
  // beyond; black where the log has no hit, grey where the map left the ray empty.
  std::string error_image_dir;
  double error_image_max = 0.3;
  void check() const;          // throws InputError naming the flag
};

// Throws InputError naming the file and frame: a log without depth/, a frame without a
// pose, a trajectory that misses a frame.
// The error image described at MapDepthEvalOptions::error_image_dir (CV_8UC3 BGR).
cv::Mat depth_error_image(const std::vector<float>& range, const cv::Mat& gt_range_m, double scale, double max_error);

splat::DepthErrorReports evaluate_map_depth(const splat::GaussianModel& model, const std::string& log_dir,
                                           const MapDepthEvalOptions& options);

// The trainer's figure (`odgs train` metrics.json "depth"): the map at the held-out frames of a
// 360VO log (every `every`-th, at gt.txt's poses or `poses_tum`'s, metric: scale 1), or
// nullopt when the log has no depth/ images (a log without ray-cast depth, or every == 0).
std::optional<splat::DepthErrorReports> held_out_depth(const splat::GaussianModel& model, const std::string& log_dir,
                                                       int every, const std::string& poses_tum, int threads);

}  // namespace odgs::runtime
