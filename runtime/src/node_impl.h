#pragma once
// Internal state of the mapping node shared by node.cpp (threads), node_tracking.cpp,
// node_mapping.cpp and node_finish.cpp. Not a public header.
#include <atomic>
#include <chrono>
#include <exception>
#include <map>
#include <mutex>
#include <optional>
#include <utility>
#include <vector>

#include "bounded_queue.h"
#include "json.h"
#include "map_publisher.h"
#include "node.h"
#include "odgs/capture/trajectory_io.h"
#include "odgs/splat/map_checkpoint.h"
#include "odgs/splat/ply.h"

namespace odgs::runtime {

// Tracking -> mapping.
struct MapperMsg {
  enum class Kind { kFrame, kPoses, kScale } kind = Kind::kFrame;
  // Position in the stream of messages the tracking thread makes (deterministic for a replay):
  // a checkpoint records how many the map has consumed, and a resumed run sends the rest.
  std::int64_t seq = -1;
  splat::MapperFrame frame;                              // kFrame
  std::vector<std::pair<std::int64_t, Pose>> poses;      // kPoses: front-end poses by stream index
  double scale = 1.0;                                    // kScale: the front end's total scale (absolute,
                                                         // so that applying it twice changes nothing)
  bool droppable() const { return kind == Kind::kFrame && !frame.keyframe; }
};

// What the node knows of every frame it read (tracking thread; read after join).
struct FrameRecord {
  std::int64_t index = 0;
  double timestamp = 0.0;
  std::string name;
  std::optional<Pose> ground_truth;
  bool held_out = false;
  bool sent_to_mapper = false;
};

// What the front end (or --poses gt) says of one frame: its pose when posed, whether it made
// keyframes, and their points (world frame, colour, first seen by that keyframe).
struct FramePose {
  std::optional<Pose> pose;
  bool keyframe = false;
  std::vector<Eigen::Vector3d> points_w;
  std::vector<Eigen::Vector3f> points_rgb;
  std::vector<std::uint8_t> points_new;
};

struct MetricScaleState {
  bool applied = false;
  double scale = 1.0;        // applied to the front end (new = scale x old)
  std::string reason;        // why not applied, when camera_height is set
  int at_keyframes = 0;
  int updates = 0;           // re-estimates applied after the first
  double camera_height_spread = 0.0;
  std::int64_t carried_points_rescaled = 0;  // points of a held-out keyframe waiting for the next frame when a fix came
};

struct MappingNode::Impl {
  Impl(const NodeOptions& o, const slam::TrackerOptions& t, const splat::MapperOptions& m,
       const splat::TrainerOptions& tr, const std::string& backend);

  void tracking_loop(FrameSource& source, const StopToken& stop);
  void mapping_loop(const StopToken& stop);
  NodeResult finish(FrameSource& source, const StopToken& stop, bool interrupted);

  // tracking helpers (node_tracking.cpp)
  void send(MapperMsg msg);
  bool number_and_check_consumed(MapperMsg& msg);
  void track_frame(Frame frame, std::int64_t index);
  FramePose pose_from_ground_truth(const Frame& frame, std::int64_t index, bool held_out);
  FramePose pose_from_front_end(const Frame& frame);
  void dispatch_frame(Frame frame, std::int64_t index, bool held_out, const std::optional<Pose>& pose);
  void send_posed_pending();
  void send_pose_updates();
  void maybe_fix_scale(bool end_of_stream = false);
  void update_floor();
  void frontend_points_and_keyframes(slam::Points3d* X, std::vector<Pose>* poses) const;
  splat::MapperFrame mapper_frame(const Frame& frame, std::int64_t index, const Pose& T_wc) const;
  // mapping helpers (node_mapping.cpp)
  void handle(MapperMsg& msg, bool fixed_schedule, bool optimise = true);
  void save_checkpoint();
  splat::MapCheckpoint make_checkpoint() const;
  // The node's own state in a checkpoint (its META section): where the message stream stands
  // and the report's history, so that a resumed run continues as the uninterrupted one.
  Json checkpoint_metadata() const;
  void restore_checkpoint_metadata(const std::string& json_text);
  // Render service (NodeOptions::serve_port): a snapshot of the map for its readers, when due.
  void publish_map(bool force, bool final = false);

  NodeOptions opt;
  slam::TrackerOptions tracker_opt;
  splat::MapperOptions mapper_opt;
  splat::TrainerOptions trainer_opt;
  std::string backend;
  std::unique_ptr<slam::Tracker> tracker;          // track mode
  std::unique_ptr<splat::IncrementalMapper> mapper;
  BoundedQueue<MapperMsg> queue;

  // Tracking thread state (read by others only after it joined, or through atomics).
  std::vector<FrameRecord> frames;
  std::map<double, std::int64_t> index_of_timestamp;
  std::vector<std::pair<Frame, std::int64_t>> pending;  // not yet posed (initialising)
  std::vector<std::pair<Frame, std::int64_t>> held_out;
  std::size_t held_out_skipped = 0;
  int keyframes_seen = 0;
  std::vector<double> track_ms;
  MetricScaleState scale;
  // The front end's floor plane (n, d), refitted at every keyframe; handed to the mapper
  // with each frame (its floor bound on insertion).
  std::optional<Eigen::Vector4d> floor_w;
  int floor_fits = 0, floor_failures = 0;
  double floor_ms = 0.0;
  splat::PointCloud gt_points;  // --poses gt: the log's points3d.ply
  std::size_t unposed_dropped = 0;
  std::int64_t current_index = 0;       // stream index of the frame being tracked
  std::int64_t fast_forward_until = 0;  // resume: frames below this are not sent to the mapper
  std::int64_t messages_made = 0;       // every message the stream has made so far (sent or not)
  std::int64_t resume_messages = -1;    // resume: the checkpoint consumed this many (-1: an older
                                        // checkpoint without the count: fall back to fast_forward_until)
  std::size_t resumed_views = 0;
  double resumed_scale = 0.0;           // metric scale of the checkpoint resumed from
  bool gt_seeded = false;
  splat::MapperFrame carry;             // points of keyframes not sent yet
  std::atomic<std::int64_t> source_drops{0};
  std::atomic<bool> error_set{false};
  void rescale_after_resume();

  // Mapping thread state.
  std::vector<double> frame_map_ms, keyframe_map_ms;
  std::vector<int> iterations_per_keyframe;
  std::vector<std::pair<std::int64_t, std::size_t>> gaussians_over_time;  // (frame index, count)
  long long iterations_since_keyframe = 0;
  int mapped_keyframes = 0;
  std::int64_t messages_consumed = 0;   // the prefix of the message stream the map has consumed
  std::int64_t last_mapped_index = -1;
  double mapper_scale = 1.0;
  bool mapper_scale_metric = false;
  std::string source_description;
  int checkpoints = 0;
  int checkpoint_failures = 0;
  double checkpoint_ms = 0;

  std::shared_ptr<MapPublisher> publisher;     // null when the service is off
  std::chrono::steady_clock::time_point last_publish{};
  std::atomic<int> service_port{-1};

  std::chrono::steady_clock::time_point run_start;
  double online_seconds = 0.0;

  // Shared counters for the progress line.
  std::atomic<std::int64_t> n_frames{0}, n_posed{0}, n_mapped{0};
  std::atomic<int> n_keyframes{0};
  std::atomic<int> track_state{0};
  std::atomic<std::size_t> n_gaussians{0};
  std::atomic<long long> n_iterations{0};
  std::atomic<bool> tracking_done{false}, mapping_done{false};
  std::mutex error_mutex;
  std::exception_ptr error;
  void fail(std::exception_ptr e) {
    std::lock_guard<std::mutex> lock(error_mutex);
    if (!error) error = e;
    error_set = true;
  }
};

}  // namespace odgs::runtime
