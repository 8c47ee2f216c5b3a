// Mapping node, tracking thread: source -> Tracker -> metric scale -> mapper queue.
#include <chrono>
#include <cmath>

#include "node_impl.h"
#include "odgs/capture/error.h"
#include "odgs/slam/metric_scale.h"
#include "odgs/splat/dataset.h"

namespace odgs::runtime {

namespace {
double ms_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
}
}  // namespace

// Gives `msg` its place in the message stream; true when the checkpoint resumed from has
// consumed it already (the front end replays the frames before it, the mapper skips them).
bool MappingNode::Impl::number_and_check_consumed(MapperMsg& msg) {
  msg.seq = messages_made++;
  if (resume_messages >= 0) return msg.seq < resume_messages;
  return current_index < fast_forward_until;
}

void MappingNode::Impl::send(MapperMsg msg) {
  if (number_and_check_consumed(msg)) return;  // resume: the mapper has these already
  if (opt.realtime) {
    const bool poses = msg.kind == MapperMsg::Kind::kPoses;
    queue.push_drop_oldest(
        std::move(msg), [](const MapperMsg& m) { return m.droppable(); },
        [poses](const MapperMsg& m) { return poses && m.kind == MapperMsg::Kind::kPoses; },
        [](const MapperMsg& m) { return m.kind == MapperMsg::Kind::kFrame; });
  } else {
    queue.push_wait(std::move(msg));
  }
}

splat::MapperFrame MappingNode::Impl::mapper_frame(const Frame& frame, std::int64_t index, const Pose& T_wc) const {
  splat::View v = splat::view_from_frame(frame, T_wc);
  splat::MapperFrame f;
  f.name = v.name;
  f.frame_index = index;
  f.timestamp = frame.timestamp;
  f.camera = v.camera;
  f.rgb = std::move(v.rgb);
  f.T_wc = T_wc;
  return f;
}

// Frames tracked before initialisation get their poses from the trajectory afterwards.
void MappingNode::Impl::send_posed_pending() {
  if (pending.empty() || !tracker || !tracker->initialised()) return;
  const auto traj = tracker->trajectory();
  std::map<double, Pose> by_time;
  for (const auto& p : traj) by_time.emplace(p.timestamp, p.T_wc);
  for (auto& [frame, index] : pending) {
    const auto it = by_time.find(frame.timestamp);
    if (it == by_time.end() || !it->second.is_finite()) {
      ++unposed_dropped;
      continue;
    }
    MapperMsg m;
    m.frame = mapper_frame(frame, index, it->second);
    frames[index].sent_to_mapper = true;
    ++n_posed;
    send(std::move(m));
  }
  pending.clear();
}

void MappingNode::Impl::send_pose_updates() {
  if (!tracker) return;
  MapperMsg m;
  m.kind = MapperMsg::Kind::kPoses;
  for (const auto& p : tracker->trajectory()) {
    const auto it = index_of_timestamp.find(p.timestamp);
    if (it != index_of_timestamp.end() && frames[it->second].sent_to_mapper && p.T_wc.is_finite())
      m.poses.emplace_back(it->second, p.T_wc);
  }
  if (!m.poses.empty()) send(std::move(m));
}

// The front end's map points and keyframe poses (what the floor and scale fits read).
void MappingNode::Impl::frontend_points_and_keyframes(slam::Points3d* X, std::vector<Pose>* poses) const {
  std::vector<Eigen::Vector3f> rgb;
  tracker->map_points(X, &rgb);
  for (const auto& kf : tracker->map().keyframes()) poses->push_back(kf.T_wc);
}

// Once the tracker has enough keyframes: scale the front end (and the mapper, through the
// queue, in order) to metres from the camera height above the floor.
void MappingNode::Impl::maybe_fix_scale(bool end_of_stream) {
  if (!tracker || opt.camera_height <= 0 || !tracker->initialised()) return;
  const int kfs = tracker->map().num_keyframes();
  if (kfs < opt.scale_after_keyframes || kfs == scale.at_keyframes) return;
  // After the first fix, re-estimate every scale_after_keyframes keyframes and once more at
  // the end of the stream: the floor gains points as the robot moves and the early estimate
  // is the least certain.
  if (scale.applied && !end_of_stream && kfs - scale.at_keyframes < opt.scale_after_keyframes) return;
  scale.at_keyframes = kfs;
  slam::Points3d X;
  std::vector<Pose> poses;
  frontend_points_and_keyframes(&X, &poses);
  const slam::MetricScaleEstimate e = slam::estimate_metric_scale(X, poses, opt.camera_height);
  if (!e.ok) {
    if (!scale.applied) scale.reason = e.reason;  // retried at the next keyframe
    return;
  }
  // Re-estimates change the map only when they disagree by more than the estimator's noise.
  if (scale.applied && std::abs(e.scale - 1.0) < opt.scale_update_threshold) return;
  tracker->apply_scale(e.scale);
  // The floor plane handed to the mapper with every frame is in the front end's units too:
  // left unscaled, the frames until the next keyframe's refit would set the mapper's floor
  // bound at 1/scale of the floor's distance (on oa-ego-A, x2.36: a phantom floor 0.59 m
  // under a camera 1.4 m high, held-out PSNR -1.8 dB).
  if (floor_w) floor_w->w() *= e.scale;
  // Likewise the points of a keyframe whose own frame was not sent (held out): they travel
  // with the next frame, which the mapper reads after the scale message.
  for (Eigen::Vector3d& p : carry.points_w) p *= e.scale;
  scale.carried_points_rescaled += static_cast<std::int64_t>(carry.points_w.size());
  scale.scale *= e.scale;
  scale.updates += scale.applied ? 1 : 0;
  scale.applied = true;
  scale.reason.clear();
  scale.camera_height_spread = e.height_spread;
  if (!opt.quiet)
    std::fprintf(stderr, "[node] metric scale x%.4f (total %.4f) from camera height %.3f m (%d keyframes, %d floor points)\n",
                 e.scale, scale.scale, opt.camera_height, kfs, e.num_inliers);
  MapperMsg m;
  m.kind = MapperMsg::Kind::kScale;
  m.scale = scale.scale;
  if (!number_and_check_consumed(m)) queue.push_wait(std::move(m));  // never dropped: the mapper must follow the front end's scale
}

// The floor under the keyframes, fitted to the front end's points (slam::estimate_ground_plane,
// which needs no camera height). A failed fit keeps the last plane.
void MappingNode::Impl::update_floor() {
  if (!tracker || !tracker->initialised() || !mapper_opt.floor_bound) return;
  const auto t0 = std::chrono::steady_clock::now();
  slam::Points3d X;
  std::vector<Pose> poses;
  frontend_points_and_keyframes(&X, &poses);
  const slam::GroundPlaneEstimate g = slam::estimate_ground_plane(X, poses, slam::GroundPlaneOptions());
  if (g.ok) {
    floor_w = Eigen::Vector4d(g.plane.normal.x(), g.plane.normal.y(), g.plane.normal.z(), g.plane.offset);
    ++floor_fits;
  } else {
    ++floor_failures;
  }
  floor_ms += ms_since(t0);
}

// --poses gt: the frame's ground-truth pose; every 4th frame a keyframe, the first trained one
// seeding the map with the log's points3d.ply.
FramePose MappingNode::Impl::pose_from_ground_truth(const Frame& frame, std::int64_t index, bool held_out) {
  if (!frame.ground_truth) throw InputError(frame.name + ": --poses gt needs a ground-truth pose for every frame");
  FramePose p;
  p.pose = frame.ground_truth;
  p.keyframe = index % 4 == 0 || !gt_seeded;
  if (!gt_seeded && !held_out) {
    gt_seeded = true;
    for (std::size_t k = 0; k < gt_points.xyz.size(); ++k) {
      p.points_w.push_back(gt_points.xyz[k].cast<double>());
      p.points_rgb.push_back(gt_points.has_color() ? gt_points.rgb[k] : Eigen::Vector3f(0.5f, 0.5f, 0.5f));
      p.points_new.push_back(1);
    }
  } else {
    for (const auto& x : gt_points.xyz) p.points_w.push_back(x.cast<double>());
  }
  if (p.keyframe) ++keyframes_seen;
  track_state = 1;
  return p;
}

// The front end's pose of the frame and, when it made keyframes, their points.
FramePose MappingNode::Impl::pose_from_front_end(const Frame& frame) {
  FramePose p;
  const slam::TrackResult r = tracker->track(frame);
  track_state = static_cast<int>(r.status);
  // While initialising the tracker returns a rotation-only guess: such frames wait in
  // `pending` for their pose from the trajectory once initialisation succeeded.
  if (r.status == slam::TrackStatus::kTracking || r.status == slam::TrackStatus::kRelocalised) p.pose = r.T_wc;
  const int kfs = tracker->map().num_keyframes();
  if (kfs > keyframes_seen) {
    // Points of every keyframe created since the last frame (initialisation makes two).
    p.keyframe = true;
    for (int k = keyframes_seen; k < kfs; ++k)
      for (const int id : tracker->map().keyframe(k).point_ids) {
        if (id < 0) continue;
        const slam::MapPoint& mp = tracker->map().point(id);
        if (mp.bad) continue;
        p.points_w.push_back(mp.X_w);
        p.points_rgb.push_back(mp.rgb);
        p.points_new.push_back(mp.first_keyframe == k ? 1 : 0);
      }
    keyframes_seen = kfs;
  }
  return p;
}

// A posed training frame goes to the mapper with the points carried for it; one not posed yet
// waits while the front end initialises; held-out frames are only counted.
void MappingNode::Impl::dispatch_frame(Frame frame, std::int64_t index, bool held_out, const std::optional<Pose>& pose) {
  if (held_out) {
    if (pose) ++n_posed;
  } else if (pose && pose->is_finite()) {
    MapperMsg m;
    m.frame = mapper_frame(frame, index, *pose);
    m.frame.keyframe = carry.keyframe;
    m.frame.points_w = std::move(carry.points_w);
    m.frame.points_rgb = std::move(carry.points_rgb);
    m.frame.points_new = std::move(carry.points_new);
    m.frame.floor_w = floor_w;
    carry = splat::MapperFrame();
    frames.back().sent_to_mapper = true;
    ++n_posed;
    send(std::move(m));
  } else if (tracker && !tracker->initialised() && pending.size() < opt.max_pending_frames) {
    pending.emplace_back(std::move(frame), index);
  } else {
    ++unposed_dropped;
  }
}

void MappingNode::Impl::track_frame(Frame frame, std::int64_t index) {
  FrameRecord rec;
  rec.index = index;
  rec.timestamp = frame.timestamp;
  rec.name = frame.name;
  rec.ground_truth = frame.ground_truth;
  rec.held_out = splat::is_held_out(static_cast<std::size_t>(index), opt.hold_out_every);
  frames.push_back(rec);
  index_of_timestamp[frame.timestamp] = index;
  if (rec.held_out) {
    if (held_out.size() < opt.max_held_out) held_out.emplace_back(frame, index);
    else ++held_out_skipped;
  }

  const auto t0 = std::chrono::steady_clock::now();
  FramePose p = tracker ? pose_from_front_end(frame) : pose_from_ground_truth(frame, index, rec.held_out);
  track_ms.push_back(ms_since(t0));
  if (p.keyframe) update_floor();
  n_keyframes = keyframes_seen;
  if (!tracker || tracker->initialised()) send_posed_pending();
  // A keyframe whose own frame is not sent (held out, not posed yet) hands its points to
  // the next frame that is.
  if (p.keyframe) {
    carry.keyframe = true;
    carry.points_w.insert(carry.points_w.end(), p.points_w.begin(), p.points_w.end());
    carry.points_rgb.insert(carry.points_rgb.end(), p.points_rgb.begin(), p.points_rgb.end());
    carry.points_new.insert(carry.points_new.end(), p.points_new.begin(), p.points_new.end());
  }
  dispatch_frame(std::move(frame), index, rec.held_out, p.pose);
  if (p.keyframe && tracker) {
    maybe_fix_scale();
    send_pose_updates();
  }
}

// Resume from a checkpoint without a message count (older files): the front end's metric
// scale may have been re-estimated after the checkpoint was taken (messages queued behind it
// were lost with the process): bring the map along. Outside the numbered stream.
void MappingNode::Impl::rescale_after_resume() {
  if (resume_messages >= 0 || !scale.applied || !(resumed_scale > 0) || std::abs(scale.scale / resumed_scale - 1.0) < 1e-12) return;
  MapperMsg m;
  m.kind = MapperMsg::Kind::kScale;
  m.scale = scale.scale;
  queue.push_wait(std::move(m));
}

void MappingNode::Impl::tracking_loop(FrameSource& source, const StopToken& stop) {
  try {
    std::int64_t index = 0;
    while (!stop.stop_requested() && (opt.max_frames <= 0 || index < opt.max_frames)) {
      if (queue.finished() || error_set) break;  // mapping failed or the node is stopping
      std::optional<Frame> frame = source.next();
      const SourceStats st = source.stats();  // read on this thread only (sources lock or not)
      source_drops = st.mailbox_overwrites + st.driver_drops;
      if (!frame) break;
      ++n_frames;
      if (index == fast_forward_until && fast_forward_until > 0) rescale_after_resume();
      current_index = index;
      track_frame(std::move(*frame), index++);
    }
    if (!stop.stop_requested()) maybe_fix_scale(true);
    send_pose_updates();  // the final front-end poses
  } catch (...) {
    fail(std::current_exception());
  }
  tracking_done = true;
  queue.close();
}

}  // namespace odgs::runtime
