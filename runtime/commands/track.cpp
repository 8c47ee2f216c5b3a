// `odgs track`: runs the omnidirectional tracker over a 360VO-style log.
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <iostream>
#include <set>
#include <sstream>

#include <opencv2/core.hpp>

#include "command.h"
#include "odgs/capture/replay_source.h"
#include "config.h"
#include "odgs/capture/error.h"
#include "odgs/capture/log_io.h"
#include "odgs/capture/trajectory_io.h"
#include "odgs/slam/tracker.h"

namespace {

using odgs::runtime::ConfigSection;

odgs::slam::TrackerOptions tracker_options(const ConfigSection& slam) {
  slam.check_keys({"features", "min_features", "ransac_px", "search_radius_px", "max_descriptor_distance", "match_ratio",
                   "init_min_matches", "init_min_points", "init_min_parallax_deg", "init_rotation_inlier_ratio",
                   "min_tracked_points", "local_keyframes", "keyframe_max_interval", "keyframe_track_ratio",
                   "keyframe_min_parallax_deg", "triangulation_min_parallax_deg", "triangulation_neighbours",
                   "ba_window", "ba_iterations", "ba_max_time_s", "local_ba", "reloc_min_inliers",
                   "reloc_max_keyframes"});
  odgs::slam::TrackerOptions o;
  if (slam.has("features")) {
    const ConfigSection f = slam.section("features");
    f.check_keys({"detector", "max_features", "fast_threshold", "pyramid_levels", "scale_factor", "grid_cell_px",
                  "max_abs_lat_deg", "mask_top_fraction", "mask_bottom_fraction"});
    o.features.detector = odgs::slam::parse_feature_detector(f.get_string("detector", "erp"));
    o.features.max_features = f.get_int("max_features", o.features.max_features);
    o.features.fast_threshold = f.get_int("fast_threshold", o.features.fast_threshold);
    o.features.pyramid_levels = f.get_int("pyramid_levels", o.features.pyramid_levels);
    o.features.scale_factor = f.get_double("scale_factor", o.features.scale_factor);
    o.features.grid_cell_px = f.get_int("grid_cell_px", o.features.grid_cell_px);
    o.features.max_abs_lat_deg = f.get_double("max_abs_lat_deg", o.features.max_abs_lat_deg);
    o.features.mask_top_fraction = f.get_double("mask_top_fraction", o.features.mask_top_fraction);
    o.features.mask_bottom_fraction = f.get_double("mask_bottom_fraction", o.features.mask_bottom_fraction);
  }
  o.min_features = slam.get_int("min_features", o.min_features);
  o.ransac_px = slam.get_double("ransac_px", o.ransac_px);
  o.search_radius_px = slam.get_double("search_radius_px", o.search_radius_px);
  o.max_descriptor_distance = slam.get_int("max_descriptor_distance", o.max_descriptor_distance);
  o.match_ratio = slam.get_double("match_ratio", o.match_ratio);
  o.init_min_matches = slam.get_int("init_min_matches", o.init_min_matches);
  o.init_min_points = slam.get_int("init_min_points", o.init_min_points);
  o.init_min_parallax_deg = slam.get_double("init_min_parallax_deg", o.init_min_parallax_deg);
  o.init_rotation_inlier_ratio = slam.get_double("init_rotation_inlier_ratio", o.init_rotation_inlier_ratio);
  o.min_tracked_points = slam.get_int("min_tracked_points", o.min_tracked_points);
  o.local_keyframes = slam.get_int("local_keyframes", o.local_keyframes);
  o.keyframe_max_interval = slam.get_int("keyframe_max_interval", o.keyframe_max_interval);
  o.keyframe_track_ratio = slam.get_double("keyframe_track_ratio", o.keyframe_track_ratio);
  o.keyframe_min_parallax_deg = slam.get_double("keyframe_min_parallax_deg", o.keyframe_min_parallax_deg);
  o.triangulation_min_parallax_deg = slam.get_double("triangulation_min_parallax_deg", o.triangulation_min_parallax_deg);
  o.triangulation_neighbours = slam.get_int("triangulation_neighbours", o.triangulation_neighbours);
  o.ba_window = slam.get_int("ba_window", o.ba_window);
  o.ba_iterations = slam.get_int("ba_iterations", o.ba_iterations);
  o.ba_max_time_s = slam.get_double("ba_max_time_s", o.ba_max_time_s);
  o.local_ba = slam.get_bool("local_ba", o.local_ba);
  o.reloc_min_inliers = slam.get_int("reloc_min_inliers", o.reloc_min_inliers);
  o.reloc_max_keyframes = slam.get_int("reloc_max_keyframes", o.reloc_max_keyframes);
  return o;
}

std::string ply_binary(const odgs::slam::Points3d& X, const std::vector<Eigen::Vector3f>& rgb) {
  std::ostringstream h;
  h << "ply\nformat binary_little_endian 1.0\ncomment odgs track: triangulated map points (world frame)\n"
    << "element vertex " << X.size()
    << "\nproperty float x\nproperty float y\nproperty float z\nproperty uchar red\nproperty uchar green\n"
       "property uchar blue\nend_header\n";
  std::string out = h.str();
  for (std::size_t i = 0; i < X.size(); ++i) {
    const float p[3] = {static_cast<float>(X[i].x()), static_cast<float>(X[i].y()), static_cast<float>(X[i].z())};
    unsigned char c[3];
    for (int k = 0; k < 3; ++k) c[k] = static_cast<unsigned char>(std::lround(std::clamp(rgb[i][k], 0.0f, 1.0f) * 255));
    out.append(reinterpret_cast<const char*>(p), sizeof p);
    out.append(reinterpret_cast<const char*>(c), sizeof c);
  }
  return out;
}

double percentile(std::vector<double> v, double q) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, static_cast<std::size_t>(q * (v.size() - 1) + 0.5))];
}

int run_track(odgs::runtime::Args& a) {
  const std::string log_dir = a.require("log");
  const std::string out_dir = a.require("out");
  const std::string config_path = a.get("config", odgs::runtime::default_config_path());
  const long long max_frames = a.get_int("max-frames", 0);
  const bool quiet = a.flag("quiet");
  // Overrides for quick trade-off studies (tools/bench_track.sh).
  const long long features = a.get_int("features", 0);
  const long long window = a.get_int("ba-window", 0);
  const std::string detector = a.get("detector", "");
  const bool no_ba = a.flag("no-ba");
  const long long threads = a.get_int("threads", 1);
  a.finish();
  // Tracking is single-threaded by design (the other core is for mapping / training):
  // OpenCV's pool is off unless asked, so timings are per-core figures.
  cv::setNumThreads(static_cast<int>(threads));

  const ConfigSection root = odgs::runtime::load_config(config_path);
  odgs::slam::TrackerOptions options = root.has("slam") ? tracker_options(root.section("slam")) : odgs::slam::TrackerOptions{};
  if (features > 0) options.features.max_features = static_cast<int>(features);
  if (window > 0) options.ba_window = static_cast<int>(window);
  if (!detector.empty()) options.features.detector = odgs::slam::parse_feature_detector(detector);
  if (no_ba) options.local_ba = false;
  odgs::LogReadOptions lo;
  if (root.has("log")) {
    const ConfigSection l = root.section("log");
    if (l.has("quat_order")) lo.quat_order = odgs::parse_quat_order(l.get_string("quat_order"));
    lo.fps_without_gt = l.get_double("fps_without_gt", lo.fps_without_gt);
  }
  // Any replay source: a 360VO log, a EuRoC folder (what `odgs record` writes), a folder
  // with timestamps.txt, or an ERP video.
  odgs::ReplayOptions replay;
  replay.verbose = !quiet;
  const std::unique_ptr<odgs::FrameSource> source = odgs::open_replay(log_dir, replay, lo);
  std::filesystem::create_directories(out_dir);
  odgs::slam::Tracker tracker(options);
  const auto t_start = std::chrono::steady_clock::now();
  std::size_t i = 0;
  for (; max_frames <= 0 || i < static_cast<std::size_t>(max_frames); ++i) {
    const std::optional<odgs::Frame> frame = source->next();
    if (!frame) break;
    const odgs::slam::TrackResult r = tracker.track(*frame);
    if (!quiet && (r.status == odgs::slam::TrackStatus::kLost || r.status == odgs::slam::TrackStatus::kRelocalised ||
                   i % 20 == 0))
      std::fprintf(stderr, "[track] frame %zu %s: %s, %d features, %d tracked%s, %.1f+%.1f ms (+%.1f ms mapping)\n",
                   i + 1, frame->name.c_str(), odgs::slam::to_string(r.status), r.num_features, r.num_tracked,
                   r.status == odgs::slam::TrackStatus::kRelocalised
                       ? (", after a gap of " + std::to_string(r.gap_frames) + " frames").c_str()
                       : "",
                   r.extract_ms, r.track_ms, r.map_ms);
  }
  if (i == 0) throw odgs::InputError(log_dir, 0, "no frames to track (" + source->describe() + ")");
  const odgs::SourceStats source_stats = source->stats();
  if (source_stats.corrupt > 0)
    std::fprintf(stderr, "[track] %lld corrupt frames were skipped\n", static_cast<long long>(source_stats.corrupt));
  const double wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t_start).count();

  const auto traj = tracker.trajectory();
  odgs::write_tum(out_dir + "/trajectory.tum", traj);
  odgs::slam::Points3d X;
  std::vector<Eigen::Vector3f> rgb;
  tracker.map_points(&X, &rgb);
  odgs::write_file_atomic(out_dir + "/points3d.ply", ply_binary(X, rgb));

  // track.json: per-frame status and timings, summary figures.
  const auto& results = tracker.results();
  std::set<double> in_trajectory;
  for (const auto& p : traj) in_trajectory.insert(p.timestamp);
  std::vector<double> track_ms, frame_ms, map_ms, cpu_ms;
  int posed = 0, after_init = 0, tracked_after_init = 0, lost = 0, reloc = 0;
  bool seen_init = false;
  std::ostringstream frames;
  for (std::size_t i = 0; i < results.size(); ++i) {
    const auto& r = results[i];
    // "Posed" means a row in trajectory.tum (rotation-only guesses made while waiting
    // for parallax are not rows unless initialisation later gave them a full pose).
    const bool has_pose = in_trajectory.count(r.timestamp) > 0;
    posed += has_pose;
    if (r.status != odgs::slam::TrackStatus::kInitialising) seen_init = true;
    if (seen_init) {
      ++after_init;
      tracked_after_init += r.status == odgs::slam::TrackStatus::kTracking || r.status == odgs::slam::TrackStatus::kRelocalised;
      lost += r.status == odgs::slam::TrackStatus::kLost;
      reloc += r.status == odgs::slam::TrackStatus::kRelocalised;
    }
    track_ms.push_back(r.extract_ms + r.track_ms);
    cpu_ms.push_back(r.track_cpu_ms);
    map_ms.push_back(r.map_ms);
    frame_ms.push_back(r.extract_ms + r.track_ms + r.map_ms);
    char buf[512];
    std::snprintf(buf, sizeof buf,
                  "    {\"index\": %lld, \"timestamp\": %.6f, \"status\": \"%s\", \"has_pose\": %s, \"keyframe\": %s, "
                  "\"features\": %d, \"tracked\": %d, \"gap_frames\": %d, \"extract_ms\": %.3f, \"track_ms\": %.3f, "
                  "\"map_ms\": %.3f, \"track_cpu_ms\": %.3f}%s\n",
                  static_cast<long long>(r.frame_index), r.timestamp, odgs::slam::to_string(r.status),
                  has_pose ? "true" : "false", r.keyframe ? "true" : "false", r.num_features, r.num_tracked,
                  r.gap_frames, r.extract_ms, r.track_ms, r.map_ms, r.track_cpu_ms, i + 1 < results.size() ? "," : "");
    frames << buf;
  }
  double sum_track = 0, sum_frame = 0;
  for (double v : track_ms) sum_track += v;
  for (double v : frame_ms) sum_frame += v;
  const double tracking_fps = sum_track > 0 ? 1000.0 * results.size() / sum_track : 0;
  const double total_fps = sum_frame > 0 ? 1000.0 * results.size() / sum_frame : 0;
  const double frac_after = after_init ? static_cast<double>(tracked_after_init) / after_init : 0;
  char head[2048];
  std::snprintf(head, sizeof head,
                "{\n  \"log\": \"%s\",\n  \"frames\": %zu,\n  \"posed_frames\": %d,\n  \"trajectory_rows\": %zu,\n"
                "  \"tracked_fraction\": %.6f,\n  \"tracked_fraction_after_init\": %.6f,\n  \"lost_frames\": %d,\n"
                "  \"relocalisations\": %d,\n  \"keyframes\": %d,\n  \"map_points\": %zu,\n"
                "  \"tracking_ms_median\": %.3f,\n  \"tracking_ms_p90\": %.3f,\n  \"tracking_fps\": %.3f,\n"
                "  \"tracking_fps_median\": %.3f,\n  \"tracking_cpu_ms_median\": %.3f,\n  \"tracking_fps_cpu_median\": %.3f,\n"
                "  \"mapping_ms_median\": %.3f,\n  \"mapping_ms_max\": %.3f,\n  \"fps_including_mapping\": %.3f,\n"
                "  \"wall_s\": %.3f,\n  \"settings\": {\"detector\": \"%s\", \"max_features\": %d, \"ba_window\": %d, "
                "\"local_ba\": %s},\n  \"per_frame\": [\n",
                log_dir.c_str(), results.size(), posed, traj.size(), results.empty() ? 0.0 : double(posed) / results.size(),
                frac_after, lost, reloc, tracker.map().num_keyframes(), X.size(), percentile(track_ms, 0.5),
                percentile(track_ms, 0.9), tracking_fps, 1000.0 / std::max(1e-9, percentile(track_ms, 0.5)),
                percentile(cpu_ms, 0.5), 1000.0 / std::max(1e-9, percentile(cpu_ms, 0.5)), percentile(map_ms, 0.5), percentile(map_ms, 1.0), total_fps,
                wall_s, odgs::slam::to_string(options.features.detector), options.features.max_features,
                options.ba_window, options.local_ba ? "true" : "false");
  odgs::write_file_atomic(out_dir + "/track.json", std::string(head) + frames.str() + "  ]\n}\n");
  std::printf("track: %zu frames, %d posed (%.1f %%), %.1f %% tracked after initialisation, %d lost, %d relocalisations\n",
              results.size(), posed, 100.0 * posed / std::max<std::size_t>(1, results.size()), 100.0 * frac_after, lost,
              reloc);
  std::printf("track: %d keyframes, %zu map points; tracking %.1f FPS (mean; median %.1f ms wall, %.1f ms CPU), "
              "mapping median %.1f ms / max %.1f ms, %.1f FPS with mapping\n",
              tracker.map().num_keyframes(), X.size(), tracking_fps, percentile(track_ms, 0.5), percentile(cpu_ms, 0.5),
              percentile(map_ms, 0.5), percentile(map_ms, 1.0), total_fps);
  std::printf("track: wrote %s/trajectory.tum, points3d.ply, track.json\n", out_dir.c_str());
  return 0;
}

}  // namespace

ODGS_COMMAND(odgs::runtime::Command{
    "track", "track a 360-degree log: trajectory.tum, points3d.ply, track.json",
    "odgs track --log DIR --out DIR [--config FILE] [--max-frames N] [--quiet]\n"
    "           [--features N] [--ba-window N] [--detector erp|cube] [--no-ba] [--threads N]\n"
    "  Runs the monocular ERP tracker (slam: section of the config) over the log's frames.\n"
    "  Writes OUT/trajectory.tum (T_wc per posed frame, the input timestamps), OUT/points3d.ply\n"
    "  (map points, x y z float + red green blue uchar; usable as `odgs train --init`) and\n"
    "  OUT/track.json (per-frame status and timings, tracked fraction, FPS). Tracking FPS\n"
    "  counts feature extraction + pose estimation; mapping (keyframes, triangulation, local BA)\n"
    "  is timed separately. --threads sets OpenCV's thread count (default 1).",
    run_track});
