// `odgs track`: runs the omnidirectional tracker over a 360VO-style log.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <iostream>
#include <numeric>
#include <set>
#include <sstream>

#include <opencv2/core.hpp>

#include "command.h"
#include "output_dir.h"
#include "odgs/capture/replay_source.h"
#include "config.h"
#include "config_bind.h"
#include "json.h"
#include "odgs/capture/error.h"
#include "odgs/capture/log_io.h"
#include "odgs/capture/trajectory_io.h"
#include "odgs/slam/tracker.h"

namespace {

using odgs::runtime::ConfigSection;
using odgs::runtime::Json;
using odgs::runtime::number_or_null;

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

// What track.json and the closing lines report, from the tracker's per-frame results.
struct TrackStats {
  std::vector<double> track_ms, frame_ms, map_ms, cpu_ms;
  int posed = 0, after_init = 0, tracked_after_init = 0, lost = 0, reloc = 0;
  Json per_frame = Json::array();
  static double sum(const std::vector<double>& v) { return std::accumulate(v.begin(), v.end(), 0.0); }
  double tracking_fps() const { return sum(track_ms) > 0 ? 1000.0 * track_ms.size() / sum(track_ms) : 0; }
  double total_fps() const { return sum(frame_ms) > 0 ? 1000.0 * frame_ms.size() / sum(frame_ms) : 0; }
  double fraction_after_init() const { return after_init ? static_cast<double>(tracked_after_init) / after_init : 0; }
};

Json frame_json(const odgs::slam::TrackResult& r, bool has_pose) {
  Json f;
  f["index"] = r.frame_index;
  f["timestamp"] = number_or_null(r.timestamp);
  f["status"] = odgs::slam::to_string(r.status);
  f["has_pose"] = has_pose;
  f["keyframe"] = r.keyframe;
  f["features"] = r.num_features;
  f["tracked"] = r.num_tracked;
  f["gap_frames"] = r.gap_frames;
  f["extract_ms"] = number_or_null(r.extract_ms);
  f["track_ms"] = number_or_null(r.track_ms);
  f["map_ms"] = number_or_null(r.map_ms);
  f["track_cpu_ms"] = number_or_null(r.track_cpu_ms);
  return f;
}

TrackStats track_stats(const std::vector<odgs::slam::TrackResult>& results, const std::vector<odgs::StampedPose>& traj) {
  using odgs::slam::TrackStatus;
  std::set<double> in_trajectory;
  for (const auto& p : traj) in_trajectory.insert(p.timestamp);
  TrackStats st;
  bool seen_init = false;
  for (const auto& r : results) {
    // "Posed" means a row in trajectory.tum (rotation-only guesses made while waiting
    // for parallax are not rows unless initialisation later gave them a full pose).
    const bool has_pose = in_trajectory.count(r.timestamp) > 0;
    st.posed += has_pose;
    if (r.status != TrackStatus::kInitialising) seen_init = true;
    if (seen_init) {
      ++st.after_init;
      st.tracked_after_init += r.status == TrackStatus::kTracking || r.status == TrackStatus::kRelocalised;
      st.lost += r.status == TrackStatus::kLost;
      st.reloc += r.status == TrackStatus::kRelocalised;
    }
    st.track_ms.push_back(r.extract_ms + r.track_ms);
    st.cpu_ms.push_back(r.track_cpu_ms);
    st.map_ms.push_back(r.map_ms);
    st.frame_ms.push_back(r.extract_ms + r.track_ms + r.map_ms);
    st.per_frame.push_back(frame_json(r, has_pose));
  }
  return st;
}

Json track_json(const std::string& log_dir, const TrackStats& st, const odgs::slam::Tracker& tracker,
                std::size_t trajectory_rows, std::size_t map_points, double wall_s,
                const odgs::slam::TrackerOptions& options) {
  const std::size_t frames = st.track_ms.size();
  Json j;
  j["log"] = log_dir;
  j["frames"] = frames;
  j["posed_frames"] = st.posed;
  j["trajectory_rows"] = trajectory_rows;
  j["tracked_fraction"] = frames ? static_cast<double>(st.posed) / frames : 0.0;
  j["tracked_fraction_after_init"] = st.fraction_after_init();
  j["lost_frames"] = st.lost;
  j["relocalisations"] = st.reloc;
  j["keyframes"] = tracker.map().num_keyframes();
  j["map_points"] = map_points;
  j["tracking_ms_median"] = percentile(st.track_ms, 0.5);
  j["tracking_ms_p90"] = percentile(st.track_ms, 0.9);
  j["tracking_fps"] = st.tracking_fps();
  j["tracking_fps_median"] = 1000.0 / std::max(1e-9, percentile(st.track_ms, 0.5));
  j["tracking_cpu_ms_median"] = percentile(st.cpu_ms, 0.5);
  j["tracking_fps_cpu_median"] = 1000.0 / std::max(1e-9, percentile(st.cpu_ms, 0.5));
  j["mapping_ms_median"] = percentile(st.map_ms, 0.5);
  j["mapping_ms_max"] = percentile(st.map_ms, 1.0);
  j["fps_including_mapping"] = st.total_fps();
  j["wall_s"] = number_or_null(wall_s);
  Json settings;
  settings["detector"] = odgs::slam::to_string(options.features.detector);
  settings["max_features"] = options.features.max_features;
  settings["ba_window"] = options.ba_window;
  settings["local_ba"] = options.local_ba;
  j["settings"] = settings;
  j["per_frame"] = st.per_frame;
  return j;
}

void print_track_summary(const TrackStats& st, const odgs::slam::Tracker& tracker, std::size_t map_points) {
  const std::size_t frames = st.track_ms.size();
  std::printf("track: %zu frames, %d posed (%.1f %%), %.1f %% tracked after initialisation, %d lost, %d relocalisations\n",
              frames, st.posed, 100.0 * st.posed / std::max<std::size_t>(1, frames), 100.0 * st.fraction_after_init(),
              st.lost, st.reloc);
  std::printf("track: %d keyframes, %zu map points; tracking %.1f FPS (mean; median %.1f ms wall, %.1f ms CPU), "
              "mapping median %.1f ms / max %.1f ms, %.1f FPS with mapping\n",
              tracker.map().num_keyframes(), map_points, st.tracking_fps(), percentile(st.track_ms, 0.5),
              percentile(st.cpu_ms, 0.5), percentile(st.map_ms, 0.5), percentile(st.map_ms, 1.0), st.total_fps());
}

int run_track(odgs::runtime::Args& a) {
  const std::string log_dir = a.require("log");
  const std::string out_dir = a.require("out");
  const std::string config_path = a.get("config", odgs::runtime::default_config_path());
  const long long max_frames = a.get_int("max-frames", 0, 0, 1000000000);
  const bool quiet = a.flag("quiet");
  // Overrides for quick trade-off studies (`odgs bench --only track`).
  const long long features = a.get_int("features", 0, 0, 1000000);
  const long long window = a.get_int("ba-window", 0, 0, 1000);
  const std::string detector = a.get("detector", "");
  const bool no_ba = a.flag("no-ba");
  const long long threads = a.get_int("threads", 1, 0, 1024);
  a.finish();
  // Tracking is single-threaded by design (the other core is for mapping / training):
  // OpenCV's pool is off unless asked, so timings are per-core figures.
  cv::setNumThreads(static_cast<int>(threads));

  const ConfigSection root = odgs::runtime::load_checked_config(config_path);
  odgs::slam::TrackerOptions options = odgs::runtime::bind_tracker(root);
  if (features > 0) options.features.max_features = static_cast<int>(features);
  if (window > 0) options.ba_window = static_cast<int>(window);
  if (!detector.empty()) options.features.detector = odgs::slam::parse_feature_detector(detector);
  if (no_ba) options.local_ba = false;
  const odgs::LogReadOptions lo = odgs::runtime::bind_log(root);
  // Any replay source: a 360VO log, a EuRoC folder (what `odgs record` writes), a folder
  // with timestamps.txt, or an ERP video.
  odgs::ReplayOptions replay;
  replay.verbose = !quiet;
  const std::unique_ptr<odgs::FrameSource> source = odgs::open_replay(log_dir, replay, lo);
  odgs::runtime::prepare_output_dir(out_dir);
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

  const TrackStats st = track_stats(tracker.results(), traj);
  odgs::runtime::write_json_atomic(out_dir + "/track.json",
                                   track_json(log_dir, st, tracker, traj.size(), X.size(), wall_s, options));
  print_track_summary(st, tracker, X.size());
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
