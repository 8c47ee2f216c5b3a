#pragma once
// The mapping node: a facade that owns the threads of capture -> tracking -> Gaussian
// mapping (stella_vslam's "system"), with a bounded queue between tracking and mapping.
//
//   tracking thread   pulls the FrameSource (a replay, or a live camera through its
//                     keep-latest mailbox), runs the Tracker, fixes the metric scale from
//                     the camera height, and hands posed frames, keyframes' points and
//                     pose updates (after local BA) to the mapper's queue;
//   mapping thread    runs the IncrementalMapper: a view per frame, insertion on keyframes,
//                     a fixed number of iterations per frame (deterministic) or as many as
//                     fit until the next frame (real time); periodic checkpoints;
//   caller's thread   prints progress, and at the end refines, poses the held-out frames
//                     on the map, evaluates and writes the outputs (node_finish.cpp).
//
// Deterministic mode (replays, the default): tracking waits for room in the queue, every
// frame is used and the mapper runs a fixed schedule, so the same input and seed give the
// same map. Real-time / live: tracking never waits for mapping; when the queue is full the
// oldest non-keyframe frame is dropped (counted), so memory is bounded.
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "odgs/capture/frame_source.h"
#include "odgs/slam/tracker.h"
#include "odgs/splat/map_checkpoint.h"
#include "odgs/splat/mapper.h"
#include "odgs/splat/ply.h"
#include "stop_signal.h"

namespace odgs::runtime {
struct MapSnapshot;  // map_publisher.h
}

namespace odgs::runtime {

struct NodeOptions {
  std::string out_dir = "out/map";
  std::string poses = "track";       // track: the front end | gt: the frames' ground truth (ablation)
  bool realtime = false;             // the source releases frames on their timestamps (or is live)
  int hold_out_every = 8;            // frames 0, N, 2N ... are tracked but never trained on (0 = none)
  // Deterministic schedule: few iterations while the frames arrive, a long final refinement
  // (replay by loss and staleness, decaying position rate): measured on oa-roam-A, 2 / 15 /
  // 1100 gives 30.94 dB where 8 / 30 / 600 gave 29.40 dB, with fewer iterations in all.
  int iterations_per_frame = 2;      // deterministic: mapper iterations after each frame ...
  int iterations_per_keyframe = 15;  // ... and after each keyframe
  int refine_iterations = 1100;      // at the end (deterministic)
  double refine_seconds = 0.0;       // > 0: refine for this long instead
  std::size_t queue_capacity = 6;    // frames between tracking and mapping
  std::size_t max_pending_frames = 32;  // frames kept while the tracker initialises
  std::size_t max_held_out = 512;    // held-out frames kept for evaluation
  double camera_height = 0.0;        // metres above the floor (slam.camera_height); 0 = scale stays arbitrary
  int scale_after_keyframes = 8;     // fix the metric scale once the tracker has this many keyframes (and re-check every N more)
  double scale_update_threshold = 0.01;  // a re-estimate is applied when it differs by more than this
  int checkpoint_every_keyframes = 10;  // 0 = only at the end
  bool write_images = true;          // OUT/test/, OUT/test_persp/
  bool quiet = false;
  double progress_interval_s = 2.0;
  std::int64_t max_frames = 0;       // 0 = the whole source
  splat::PoseRefineOptions pose_refine;  // held-out / dropped frames against the map
  std::string log_dir;               // the 360VO log (for persp/ views), "" for other sources
  // Render service while mapping (render_service.h): -1 = off, 0 = any free port. Requests
  // are answered from a snapshot the mapping thread publishes (a copy of the model) at most
  // every serve_publish_interval_s, after keyframes and in real-time idle training, and once
  // more with the final map; the service stops when the node returns.
  int serve_port = -1;
  std::string serve_bind = "127.0.0.1";
  double serve_publish_interval_s = 1.0;
  int serve_render_threads = 1;      // rasterizer threads per request: leave the cores to mapping
  // Niceness of the threads that answer requests (0..19; RenderServiceOptions::handler_nice):
  // measured on oa-roam-A in real time with 2 clients nonstop, 10 kept tracking's median at
  // 18.1 ms (17.8 without clients) where 0 let it rise to 25.6 ms (README "Render service").
  int serve_nice = 10;
  // Pinhole requests without "via_erp": through an ERP render of serve_via_erp x their pixels
  // per radian (RenderServiceOptions::via_erp; 0 = the Gaussians' pinhole projection).
  float serve_via_erp = 0.0f;
  void check() const;                // throws InputError naming the field
};

struct NodeResult {
  int exit_code = 0;      // 0, or 130 when stopped by a signal (outputs written all the same)
  std::string report_path;
};

class MappingNode {
 public:
  MappingNode(const NodeOptions& options, const slam::TrackerOptions& tracker, const splat::MapperOptions& mapper,
              const splat::TrainerOptions& trainer, const std::string& backend);
  ~MappingNode();
  // Runs the node over `source` until it ends or `stop` is requested, then finishes
  // (refinement, evaluation, outputs). Throws InputError on bad input.
  NodeResult run(FrameSource& source, const StopToken& stop);
  // Continues from a checkpoint: the mapper state is restored, and the first
  // frames_consumed frames of the source only run through the front end (deterministic, so
  // it reaches the state it had) before mapping resumes.
  void resume(const splat::MapCheckpoint& checkpoint);
  // --poses gt: the points the map is seeded from (the log's points3d.ply).
  void set_ground_truth_points(splat::PointCloud points);
  // The port the render service listens on (NodeOptions::serve_port), once run() started
  // it; -1 before or when off.
  int serve_port() const;
  // Every map snapshot the node publishes (those the render service answers from), on the
  // mapping thread; with no service (serve_port -1) the node publishes for the observer alone.
  // Set before run().
  void on_map_published(std::function<void(const std::shared_ptr<const MapSnapshot>&)> observer);

  struct Impl;

 private:
  std::unique_ptr<Impl> impl_;
};

}  // namespace odgs::runtime
