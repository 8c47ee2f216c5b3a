#pragma once
// Monocular omnidirectional tracker (stella_vslam-like, on bearings): feed frames one at a
// time, get a pose and a status per frame; keyframes and map points are exposed for the
// mapper (Gaussian initialisation) and a later loop closer.
//
// Per frame: ORB features -> (initialising) 5-point RANSAC against a reference frame,
// waiting for parallax while following the rotation -> (tracking) constant-velocity
// prediction, projection matching against the local map, Ceres pose-only refinement;
// P3P RANSAC against the reference keyframe when that fails -> (lost) relocalisation
// by P3P against keyframes. Keyframes add triangulated points and trigger a local BA.
// Mapping runs on the caller's thread, after tracking; its time is reported separately.
// Deterministic: same frames + options => same output (RANSAC seeds fixed, one thread).
// ODGS_SLAM_DEBUG=1 in the environment prints initialisation and P3P diagnostics.
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "odgs/capture/frame.h"
#include "odgs/capture/trajectory_io.h"
#include "odgs/slam/bundle_adjustment.h"
#include "odgs/slam/features.h"
#include "odgs/slam/map.h"

namespace odgs::slam {

enum class TrackStatus { kInitialising, kTracking, kLost, kRelocalised };
const char* to_string(TrackStatus s);

struct TrackerOptions {
  FeatureOptions features;
  int min_features = 60;                // fewer features: the frame cannot be posed
  // Error thresholds are in equatorial pixels of the input (keypoint noise is in pixels);
  // the search window is in pixels of a 512-wide ERP and scales with the width (motion
  // is an angle).
  double ransac_px = 1.0;               // RANSAC inlier angle (relative / absolute pose)
  double search_radius_px = 12;         // projection matching window (wraps across the seam)
  int max_descriptor_distance = 64;     // of 256 bits
  double match_ratio = 0.85;            // Lowe ratio for descriptor matching
  // Initialisation.
  int init_min_matches = 80;
  int init_min_points = 60;             // triangulated with enough parallax
  double init_min_parallax_deg = 1.5;   // median parallax of the initial points
  double init_rotation_inlier_ratio = 0.9;  // rotation-only explains this share: wait
  // Tracking.
  int min_tracked_points = 30;          // inliers after pose refinement
  int local_keyframes = 10;             // covisible keyframes whose points form the local map
  // Keyframes.
  int keyframe_max_interval = 8;        // frames
  double keyframe_track_ratio = 0.5;    // fewer tracked points than this share of the reference keyframe's
  double keyframe_min_parallax_deg = 6.0;  // or the median parallax to the last keyframe exceeds this
  double triangulation_min_parallax_deg = 1.0;
  int triangulation_neighbours = 5;
  // Local bundle adjustment.
  int ba_window = 6;                    // free keyframes
  int ba_iterations = 6;                // per pass (two passes)
  double ba_max_time_s = 0;             // 0 = no cap; a cap makes results depend on machine load
  bool local_ba = true;
  // Relocalisation.
  int reloc_min_inliers = 30;
  int reloc_max_keyframes = 40;         // most recent first
  // Metric scale: the camera's height above the floor in metres (a fixed mount), 0 = unknown.
  // The tracker itself does not use it; the mapping node scales the map to metres with it
  // (metric_scale.h, Tracker::apply_scale).
  double camera_height = 0.0;
  void check() const;                   // throws InputError naming the field
};

struct TrackResult {
  std::int64_t frame_index = 0;
  double timestamp = 0.0;
  TrackStatus status = TrackStatus::kInitialising;
  std::optional<Pose> T_wc;  // at tracking time (trajectory() has the BA-refined value)
  bool keyframe = false;
  int num_features = 0;
  int num_tracked = 0;       // map points matched and kept after refinement
  int gap_frames = 0;        // for kRelocalised: frames without a pose before this one
  double extract_ms = 0, track_ms = 0, map_ms = 0;  // wall clock
  double track_cpu_ms = 0;  // CPU time of the calling thread for extraction + tracking
};

class Tracker {
 public:
  explicit Tracker(const TrackerOptions& options = {});
  // Processes one ERP frame. Throws InputError for a non-ERP camera, a wrong image type
  // or size, or a timestamp that does not increase (duplicates are rejected).
  TrackResult track(const Frame& frame);

  const Map& map() const { return map_; }
  const std::vector<TrackResult>& results() const { return results_; }
  bool initialised() const { return initialised_; }
  // Final poses of all posed frames: each frame's pose relative to its reference
  // keyframe, composed with that keyframe's latest (bundle-adjusted) pose.
  std::vector<StampedPose> trajectory() const;
  // Good map points and their colours (for points3d.ply).
  void map_points(Points3d* X, std::vector<Eigen::Vector3f>* rgb, int min_observations = 2) const;
  // Multiplies every length of the map and of the tracking state by `s` (finite, > 0;
  // InputError otherwise), a similarity about the world origin = the first keyframe's
  // centre (BA keeps keyframe 0 fixed): keyframe centres, map points, the motion model,
  // the anchors of trajectory() and the poses in results(). Everything else (residuals,
  // gates, parallax tests) is angular, so tracking and local BA go on in the new units.
  // Use: metric scale from estimate_metric_scale (metric_scale.h). Before initialisation
  // there is nothing to scale and it is a no-op.
  void apply_scale(double s);

 private:
  struct FrameState;
  // Parts of track().
  void check_frame(const Frame& frame);
  TrackStatus locate(bool gap_before, double timestamp, FrameState* s);
  void commit_pose(FrameState* s, TrackResult* r);
  bool try_initialise(const FrameFeatures& f, FrameState* s, double timestamp);
  void build_initial_map(const FrameFeatures& ref, const FrameFeatures& f, const std::vector<DescriptorMatch>& matches,
                         const Pose& rel, const std::vector<std::pair<int, Eigen::Vector3d>>& good, double scale,
                         FrameState* s);
  bool track_motion_model(FrameState* s);
  bool track_reference(FrameState* s);
  bool relocalise(FrameState* s);
  int search_by_projection(FrameState* s, const std::vector<int>& point_ids, double radius_px);
  int refine_current(FrameState* s);
  std::vector<int> local_points(int ref_kf) const;
  bool need_keyframe(const FrameState& s) const;
  int create_keyframe(const FrameState& s);
  void triangulate_new_points(int kf);
  void run_local_ba(int kf);
  void cull_points(int kf);
  void pose_pending_frames();
  int best_reference(const FrameState& s) const;

  TrackerOptions options_;
  Map map_;
  std::vector<TrackResult> results_;
  // Pose of each posed frame relative to its reference keyframe (for trajectory()).
  struct Anchor {
    std::int64_t result_index;
    int keyframe;
    Pose T_kc;
  };
  std::vector<Anchor> anchors_;
  bool initialised_ = false;
  bool lost_ = false;
  std::optional<double> last_timestamp_;
  int width_ = 0, height_ = 0;
  double ppr_ = 0;  // equatorial pixels per radian
  double px_scale_ = 1;  // width / 512
  // Motion model.
  std::optional<Pose> last_T_wc_, prev_T_wc_;
  std::vector<int> last_point_ids_;  // map points matched in the last frame
  int reference_kf_ = -1;
  int last_kf_frame_ = 0;
  std::int64_t frame_counter_ = 0;
  int last_posed_index_ = -1;
  // Initialisation state.
  std::optional<FrameFeatures> init_ref_;
  std::int64_t init_ref_result_ = -1;
  Eigen::Quaterniond init_ref_q_ = Eigen::Quaterniond::Identity();  // world rotation of the reference
  std::vector<std::pair<std::int64_t, FrameFeatures>> pending_;  // pre-init frames to pose after init
};

}  // namespace odgs::slam
