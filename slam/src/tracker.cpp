// Tracker: per-frame logic (initialisation, tracking, relocalisation). Mapping is in
// tracker_mapping.cpp.
#include <algorithm>
#include <chrono>
#include <ctime>
#include <cstdio>
#include <cstdlib>
#include <cmath>
#include <unordered_set>

#include "odgs/capture/conventions.h"
#include "odgs/capture/error.h"
#include "odgs/slam/geometry.h"
#include "tracker_internal.h"

namespace odgs::slam {
namespace {

double thread_cpu_ms() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return ts.tv_sec * 1e3 + ts.tv_nsec * 1e-6;
}

double ms_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
}

double median(std::vector<double> v) {
  if (v.empty()) return 0;
  std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
  return v[v.size() / 2];
}

}  // namespace

const char* to_string(TrackStatus s) {
  switch (s) {
    case TrackStatus::kInitialising: return "initialising";
    case TrackStatus::kTracking: return "tracking";
    case TrackStatus::kLost: return "lost";
    case TrackStatus::kRelocalised: return "relocalised";
  }
  return "?";
}

void TrackerOptions::check() const {
  features.check();
  auto bad = [](const std::string& field, const std::string& why) { throw InputError("slam", 0, field + " " + why); };
  if (min_features < 8) bad("min_features", "must be >= 8");
  if (!(camera_height >= 0) || !std::isfinite(camera_height)) bad("camera_height", "must be >= 0 metres (0 = unknown)");
  if (!(ransac_px > 0)) bad("ransac_px", "must be > 0");
  if (!(search_radius_px > 0)) bad("search_radius_px", "must be > 0");
  if (max_descriptor_distance < 1 || max_descriptor_distance > 256) bad("max_descriptor_distance", "must be in [1, 256]");
  if (!(match_ratio > 0 && match_ratio <= 1)) bad("match_ratio", "must be in (0, 1]");
  if (init_min_matches < 8) bad("init_min_matches", "must be >= 8");
  if (init_min_points < 8) bad("init_min_points", "must be >= 8");
  if (!(init_min_parallax_deg > 0)) bad("init_min_parallax_deg", "must be > 0");
  if (!(init_rotation_inlier_ratio > 0 && init_rotation_inlier_ratio <= 1)) bad("init_rotation_inlier_ratio", "must be in (0, 1]");
  if (min_tracked_points < 6) bad("min_tracked_points", "must be >= 6");
  if (local_keyframes < 1) bad("local_keyframes", "must be >= 1");
  if (keyframe_max_interval < 1) bad("keyframe_max_interval", "must be >= 1");
  if (!(keyframe_track_ratio > 0 && keyframe_track_ratio <= 1)) bad("keyframe_track_ratio", "must be in (0, 1]");
  if (!(keyframe_min_parallax_deg > 0)) bad("keyframe_min_parallax_deg", "must be > 0");
  if (!(triangulation_min_parallax_deg >= 0)) bad("triangulation_min_parallax_deg", "must be >= 0");
  if (triangulation_neighbours < 1) bad("triangulation_neighbours", "must be >= 1");
  if (ba_window < 1) bad("ba_window", "must be >= 1");
  if (ba_iterations < 1) bad("ba_iterations", "must be >= 1");
  if (!(ba_max_time_s >= 0)) bad("ba_max_time_s", "must be >= 0 (0 = no cap)");
  if (reloc_min_inliers < 6) bad("reloc_min_inliers", "must be >= 6");
  if (reloc_max_keyframes < 1) bad("reloc_max_keyframes", "must be >= 1");
}

Tracker::Tracker(const TrackerOptions& options) : options_(options) { options_.check(); }

// Rejects what the tracker cannot take (the error names the frame) and fixes the image size
// at the first frame.
void Tracker::check_frame(const Frame& frame) {
  const std::string where = frame.name.empty() ? "frame " + std::to_string(frame.sequence) : frame.name;
  if (!frame.camera || frame.camera->type() != CameraType::kEquirectangular)
    throw InputError(where, 0, "the tracker needs an equirectangular camera model");
  if (frame.image.empty() || frame.image.type() != CV_8UC3)
    throw InputError(where, 0, "image must be a non-empty CV_8UC3 (BGR) image");
  if (frame.image.cols != frame.camera->width() || frame.image.rows != frame.camera->height())
    throw InputError(where, 0, "image size differs from its camera model");
  if (!std::isfinite(frame.timestamp)) throw InputError(where, 0, "timestamp is not finite");
  if (last_timestamp_ && !(frame.timestamp > *last_timestamp_))
    throw InputError(where, 0,
                     "timestamp " + std::to_string(frame.timestamp) + " does not increase (previous frame " +
                         std::to_string(*last_timestamp_) + "): duplicate or out-of-order frame rejected");
  if (width_ == 0) {
    width_ = frame.image.cols;
    height_ = frame.image.rows;
    ppr_ = width_ / (2 * kPi<double>);
    px_scale_ = width_ / 512.0;
  } else if (frame.image.cols != width_ || frame.image.rows != height_) {
    throw InputError(where, 0, "image size changed during the sequence");
  }
}

// Initialisation, tracking (motion model, then reference keyframe) or relocalisation.
TrackStatus Tracker::locate(bool gap_before, double timestamp, FrameState* s) {
  // The source dropped frames: the constant-velocity prediction is meaningless.
  if (gap_before) prev_T_wc_.reset();
  const bool enough = static_cast<int>(s->f.size()) >= options_.min_features;
  if (!initialised_) {
    if (enough && try_initialise(s->f, s, timestamp)) {
      initialised_ = true;
      return TrackStatus::kTracking;
    }
    return TrackStatus::kInitialising;
  }
  if (!enough) return TrackStatus::kLost;
  if (lost_) return relocalise(s) ? TrackStatus::kRelocalised : TrackStatus::kLost;
  return track_motion_model(s) || track_reference(s) ? TrackStatus::kTracking : TrackStatus::kLost;
}

// A posed frame: point statistics, a keyframe when needed, the motion model and its anchor.
void Tracker::commit_pose(FrameState* s, TrackResult* r) {
  if (r->status == TrackStatus::kRelocalised) {
    r->gap_frames = static_cast<int>(r->frame_index - last_posed_index_ - 1);
    prev_T_wc_.reset();  // no velocity across a gap
  } else if (last_posed_index_ != r->frame_index - 1) {
    prev_T_wc_.reset();
  }
  lost_ = false;
  r->num_tracked = s->num_tracked;
  // Statistics for culling: matched points were found.
  for (int pid : s->point_of_kp)
    if (pid >= 0) map_.point(pid).found++;
  const auto t1 = std::chrono::steady_clock::now();
  if (!s->keyframe && need_keyframe(*s)) {
    create_keyframe(*s);
    s->keyframe = true;
  }
  r->map_ms = ms_since(t1);
  if (!s->keyframe) reference_kf_ = best_reference(*s);
  prev_T_wc_ = last_T_wc_;
  last_T_wc_ = s->T_wc;
  last_point_ids_.clear();
  for (int pid : s->point_of_kp)
    if (pid >= 0) last_point_ids_.push_back(pid);
  last_posed_index_ = static_cast<int>(r->frame_index);
  r->T_wc = s->T_wc;
  r->keyframe = s->keyframe;
  anchors_.push_back({r->frame_index, reference_kf_, map_.keyframe(reference_kf_).T_wc.inverse() * s->T_wc});
}

TrackResult Tracker::track(const Frame& frame) {
  check_frame(frame);
  last_timestamp_ = frame.timestamp;
  const auto& camera = static_cast<const Equirectangular&>(*frame.camera);

  TrackResult r;
  r.frame_index = frame_counter_++;
  r.timestamp = frame.timestamp;
  auto t0 = std::chrono::steady_clock::now();
  const double cpu0 = thread_cpu_ms();
  FrameState s;
  s.index = r.frame_index;
  s.timestamp = frame.timestamp;
  s.f = extract_features(frame.image, camera, options_.features);
  r.extract_ms = ms_since(t0);
  r.num_features = static_cast<int>(s.f.size());
  s.point_of_kp.assign(s.f.size(), -1);
  s.match_dist.assign(s.f.size(), 1 << 20);
  s.grid = std::make_unique<KeypointGrid>(s.f, std::max(4, static_cast<int>(16 * px_scale_)));
  t0 = std::chrono::steady_clock::now();
  r.status = locate(frame.gap_before, frame.timestamp, &s);
  r.track_ms = ms_since(t0);
  r.track_cpu_ms = thread_cpu_ms() - cpu0;

  if (r.status == TrackStatus::kTracking || r.status == TrackStatus::kRelocalised) {
    commit_pose(&s, &r);
  } else if (r.status == TrackStatus::kLost) {
    lost_ = true;
  } else if (s.has_pose) {
    r.T_wc = s.T_wc;  // initialising: rotation only, position of the reference frame
  }
  results_.push_back(r);
  if (initialised_ && !pending_.empty()) pose_pending_frames();
  return results_.back();
}

namespace {

// The two-view map of initialisation: inliers of the relative pose triangulated in the
// reference frame (T_w1 = I, T_w2 = rel, |t| = 1), and the median ray angles that tell
// parallax from pure rotation.
struct InitialPoints {
  std::vector<std::pair<int, Eigen::Vector3d>> good;  // (match index, X in the reference frame)
  std::vector<double> distance;                       // |X| of each good point
  double median_parallax_deg = 0.0, median_parallax_rotation_deg = 0.0;
};

InitialPoints triangulate_initial_points(const Bearings& f1, const Bearings& f2, const PoseEstimate& rel,
                                         const PoseEstimate& rot, const TriangulationOptions& to) {
  InitialPoints out;
  const Pose I;
  std::vector<double> parallax, parallax_rot;
  for (int i : rel.inliers) {
    // Ray angle of every inlier: pure rotation gives ~0 here whatever t the 5-point
    // solver returned (triangulated points alone would pass the parallax gate by noise).
    parallax.push_back(angle_between(f1[i], rel.pose.q * f2[i]) * 180.0 / kPi<double>);
    // Same against the rotation-only model: under pure rotation the 5-point rotation can
    // be a wrong decomposition, the rotation-only fit cannot.
    parallax_rot.push_back(angle_between(f1[i], rot.pose.q * f2[i]) * 180.0 / kPi<double>);
    Eigen::Vector3d X;
    if (!triangulate_point(I, f1[i], rel.pose, f2[i], to, &X)) continue;
    out.good.emplace_back(i, X);
    out.distance.push_back(X.norm());
  }
  out.median_parallax_deg = median(parallax);
  out.median_parallax_rotation_deg = median(parallax_rot);
  return out;
}

}  // namespace

bool Tracker::try_initialise(const FrameFeatures& f, FrameState* s, double timestamp) {
  (void)timestamp;
  const double thr_deg = options_.ransac_px / ppr_ * 180.0 / kPi<double>;
  if (!init_ref_) {
    init_ref_ = f;
    init_ref_result_ = s->index;
    pending_.emplace_back(s->index, f);
    s->has_pose = true;
    s->T_wc = Pose(init_ref_q_, Eigen::Vector3d::Zero());
    return false;
  }
  const FrameFeatures& ref = *init_ref_;
  const auto matches = match_descriptors(ref.descriptors, f.descriptors, options_.max_descriptor_distance,
                                         options_.match_ratio, true);
  Bearings f1, f2;
  for (const auto& m : matches) {
    f1.push_back(ref.bearings[m.a]);
    f2.push_back(f.bearings[m.b]);
  }
  RansacOptions ro;
  ro.max_error_deg = thr_deg;
  ro.max_iterations = 300;
  const PoseEstimate rot = estimate_rotation(f1, f2, ro);
  if (static_cast<int>(matches.size()) < options_.init_min_matches || !rot.success) {
    // The reference no longer overlaps: start again from this frame (keeping the rotation).
    if (rot.success) init_ref_q_ = init_ref_q_ * rot.pose.q;
    pending_.emplace_back(s->index, f);
    init_ref_ = f;
    init_ref_result_ = s->index;
    return false;
  }
  s->has_pose = true;
  s->T_wc = Pose(init_ref_q_ * rot.pose.q, Eigen::Vector3d::Zero());
  RelativePoseOptions rpo;
  rpo.ransac.max_error_deg = thr_deg;
  rpo.ransac.max_iterations = 300;
  const PoseEstimate rel = estimate_relative_pose(f1, f2, rpo);
  // Keep the reference while it still overlaps, so parallax can build up (a 360-degree
  // view keeps overlapping under any rotation; the reference moves on only when the
  // matches run out, above).
  auto wait = [&] {
    pending_.emplace_back(s->index, f);
    return false;
  };
  if (std::getenv("ODGS_SLAM_DEBUG"))
    std::fprintf(stderr, "[init] frame %lld: %zu matches, rot %zu, rel %zu inliers\n", static_cast<long long>(s->index),
                 matches.size(), rot.inliers.size(), rel.inliers.size());
  if (!rel.success || static_cast<int>(rel.inliers.size()) < options_.init_min_points) return wait();
  if (rot.inliers.size() >= options_.init_rotation_inlier_ratio * rel.inliers.size()) return wait();
  TriangulationOptions to;
  to.min_parallax_deg = options_.triangulation_min_parallax_deg;
  to.max_error_deg = 2 * thr_deg;
  const InitialPoints points = triangulate_initial_points(f1, f2, rel, rot, to);
  if (std::getenv("ODGS_SLAM_DEBUG"))
    std::fprintf(stderr, "[init] frame %lld: %zu matches, rot %zu, rel %zu inliers, %zu points, median parallax %.2f (%.2f)\n",
                 static_cast<long long>(s->index), matches.size(), rot.inliers.size(), rel.inliers.size(),
                 points.good.size(), points.median_parallax_deg, points.median_parallax_rotation_deg);
  if (static_cast<int>(points.good.size()) < options_.init_min_points ||
      points.median_parallax_deg < options_.init_min_parallax_deg ||
      points.median_parallax_rotation_deg < options_.init_min_parallax_deg)
    return wait();
  build_initial_map(ref, f, matches, rel.pose, points.good, 1.0 / std::max(1e-9, median(points.distance)), s);
  return true;
}

// The map of two keyframes: world = the reference camera rotated by the followed rotation,
// median point distance 1 (`scale`); the current frame becomes keyframe 1 and the reference
// keyframe of tracking.
void Tracker::build_initial_map(const FrameFeatures& ref, const FrameFeatures& f,
                                const std::vector<DescriptorMatch>& matches, const Pose& rel,
                                const std::vector<std::pair<int, Eigen::Vector3d>>& good, double scale,
                                FrameState* s) {
  const Pose T_w0(init_ref_q_, Eigen::Vector3d::Zero());
  const Pose T_w1 = T_w0 * Pose(rel.q, rel.t * scale);
  Keyframe k0, k1;
  k0.frame_index = init_ref_result_;
  k0.timestamp = results_[init_ref_result_].timestamp;
  k0.T_wc = T_w0;
  k0.features = ref;
  k1.frame_index = s->index;
  k1.timestamp = s->timestamp;
  k1.T_wc = T_w1;
  k1.features = f;
  const int id0 = map_.add_keyframe(std::move(k0));
  const int id1 = map_.add_keyframe(std::move(k1));
  for (const auto& [i, X] : good) {
    const auto& m = matches[i];
    const int pid = map_.add_point(T_w0 * (X * scale), f.rgb[m.b], f.descriptors.row(m.b));
    map_.add_observation(pid, id0, m.a);
    map_.add_observation(pid, id1, m.b);
  }
  run_local_ba(id1);
  s->T_wc = map_.keyframe(id1).T_wc;
  s->has_pose = true;
  s->keyframe = true;
  for (std::size_t kp = 0; kp < map_.keyframe(id1).point_ids.size(); ++kp) {
    s->point_of_kp[kp] = map_.keyframe(id1).point_ids[kp];
  }
  s->num_tracked = 0;
  for (int pid : s->point_of_kp) s->num_tracked += pid >= 0;
  // The reference frame is keyframe 0.
  TrackResult& r0 = results_[init_ref_result_];
  r0.T_wc = map_.keyframe(id0).T_wc;
  r0.keyframe = true;
  anchors_.push_back({init_ref_result_, id0, Pose()});
  pending_.erase(std::remove_if(pending_.begin(), pending_.end(),
                                [&](const auto& p) { return p.first == init_ref_result_; }),
                 pending_.end());
  reference_kf_ = id1;
  last_kf_frame_ = static_cast<int>(s->index);
  init_ref_.reset();
}

std::vector<int> Tracker::local_points(int ref_kf) const {
  std::vector<int> kfs = map_.covisible_keyframes(ref_kf, options_.local_keyframes - 1);
  kfs.push_back(ref_kf);
  std::unordered_set<int> seen;
  std::vector<int> out;
  for (int k : kfs)
    for (int pid : map_.keyframe(k).point_ids)
      if (pid >= 0 && !map_.point(pid).bad && seen.insert(pid).second) out.push_back(pid);
  for (int pid : last_point_ids_)
    if (!map_.point(pid).bad && seen.insert(pid).second) out.push_back(pid);
  return out;
}

int Tracker::search_by_projection(FrameState* s, const std::vector<int>& point_ids, double radius_px) {
  const Pose T_cw = s->T_wc.inverse();
  std::unordered_set<int> already;
  for (int pid : s->point_of_kp)
    if (pid >= 0) already.insert(pid);
  std::vector<int> cand;
  const double radius = radius_px * px_scale_;
  int added = 0;
  for (int pid : point_ids) {
    const MapPoint& p = map_.point(pid);
    if (p.bad || already.count(pid)) continue;
    const Eigen::Vector3d Xc = T_cw * p.X_w;
    if (Xc.norm() < 1e-9) continue;
    double lon, lat, u, v;
    bearing_to_lonlat(Xc.x(), Xc.y(), Xc.z(), &lon, &lat);
    lonlat_to_erp_pixel(lon, lat, width_, height_, &u, &v);
    s->grid->query(u, v, radius, &cand);
    int best = 1 << 20, second = 1 << 20, best_kp = -1;
    const std::uint8_t* d = p.descriptor.ptr<std::uint8_t>(0);
    for (int c : cand) {
      const int dist = hamming32(d, s->f.descriptors.ptr<std::uint8_t>(c));
      if (dist < best) {
        second = best;
        best = dist;
        best_kp = c;
      } else if (dist < second) {
        second = dist;
      }
    }
    if (best_kp < 0 || best > options_.max_descriptor_distance || best >= options_.match_ratio * second) continue;
    if (s->point_of_kp[best_kp] >= 0 && s->match_dist[best_kp] <= best) continue;
    if (s->point_of_kp[best_kp] < 0) ++added;
    s->point_of_kp[best_kp] = pid;
    s->match_dist[best_kp] = best;
  }
  return added;
}

int Tracker::refine_current(FrameState* s) {
  Points3d X;
  Bearings b;
  std::vector<int> kps;
  for (std::size_t i = 0; i < s->point_of_kp.size(); ++i)
    if (s->point_of_kp[i] >= 0) {
      X.push_back(map_.point(s->point_of_kp[i]).X_w);
      b.push_back(s->f.bearings[i]);
      kps.push_back(static_cast<int>(i));
    }
  if (static_cast<int>(X.size()) < options_.min_tracked_points) return 0;
  BundleOptions o;
  o.pixels_per_radian = ppr_;  // residuals in the input's equatorial pixels
  o.max_iterations = 10;
  Pose T = s->T_wc;
  const BundleSummary sum = refine_pose(&T, X, b, o);
  if (!sum.solved || !T.is_finite()) return 0;
  s->T_wc = T;
  int n = 0;
  for (std::size_t k = 0; k < kps.size(); ++k) {
    if (sum.inlier[k]) ++n;
    else {
      s->point_of_kp[kps[k]] = -1;
      s->match_dist[kps[k]] = 1 << 20;
    }
  }
  s->num_tracked = n;
  return n;
}

bool Tracker::track_motion_model(FrameState* s) {
  if (!last_T_wc_) return false;
  const bool have_velocity = prev_T_wc_.has_value() && last_posed_index_ == s->index - 1;
  s->T_wc = have_velocity ? *last_T_wc_ * (prev_T_wc_->inverse() * *last_T_wc_) : *last_T_wc_;
  const std::vector<int> pts = local_points(reference_kf_);
  int n = search_by_projection(s, pts, options_.search_radius_px);
  if (n < 2 * options_.min_tracked_points) n += search_by_projection(s, pts, 2.5 * options_.search_radius_px);
  if (n < options_.min_tracked_points) return false;
  if (refine_current(s) < options_.min_tracked_points) return false;
  // Second round with the refined pose and a tight window finds more of the local map.
  search_by_projection(s, pts, 0.4 * options_.search_radius_px);
  for (int pid : pts) map_.point(pid).visible++;  // approximate: the local map is "visible"
  s->has_pose = refine_current(s) >= options_.min_tracked_points;
  return s->has_pose;
}

namespace {
struct P3PResult {
  int inliers = 0;
  Pose T_wc;
  std::vector<std::pair<int, int>> kp_point;  // (frame keypoint, map point)
};
}  // namespace

// Descriptor matching of the frame against the map points seen by a keyframe and its
// covisible neighbours (their latest descriptors), then P3P RANSAC.
static P3PResult p3p_against(const Map& map, int kf_id, const FrameFeatures& f, const TrackerOptions& o,
                             double thr_deg) {
  P3PResult out;
  std::vector<int> kfs = map.covisible_keyframes(kf_id, 5);
  kfs.push_back(kf_id);
  std::vector<int> pids;
  std::unordered_set<int> seen;
  for (int k : kfs)
    for (int pid : map.keyframe(k).point_ids)
      if (pid >= 0 && !map.point(pid).bad && seen.insert(pid).second) pids.push_back(pid);
  if (static_cast<int>(pids.size()) < o.reloc_min_inliers) return out;
  cv::Mat desc(static_cast<int>(pids.size()), 32, CV_8U);
  for (std::size_t i = 0; i < pids.size(); ++i) map.point(pids[i]).descriptor.copyTo(desc.row(static_cast<int>(i)));
  const auto matches = match_descriptors(desc, f.descriptors, o.max_descriptor_distance, o.match_ratio, false);
  if (std::getenv("ODGS_SLAM_DEBUG"))
    std::fprintf(stderr, "[p3p] keyframe %d: %zu points, %zu matches\n", kf_id, pids.size(), matches.size());
  if (static_cast<int>(matches.size()) < o.reloc_min_inliers) return out;
  Bearings b;
  Points3d X;
  for (const auto& m : matches) {
    b.push_back(f.bearings[m.b]);
    X.push_back(map.point(pids[m.a]).X_w);
  }
  RansacOptions ro;
  ro.max_error_deg = thr_deg;
  ro.max_iterations = 300;
  ro.min_inliers = o.reloc_min_inliers / 2;
  const PoseEstimate e = estimate_absolute_pose(b, X, ro);
  if (!e.success) return out;
  out.T_wc = e.pose;
  out.inliers = static_cast<int>(e.inliers.size());
  for (int i : e.inliers) out.kp_point.emplace_back(matches[i].b, pids[matches[i].a]);
  return out;
}

bool Tracker::track_reference(FrameState* s) {
  const double thr_deg = 2 * options_.ransac_px / ppr_ * 180.0 / kPi<double>;
  for (int kf : {reference_kf_, map_.num_keyframes() - 1}) {
    std::fill(s->point_of_kp.begin(), s->point_of_kp.end(), -1);
    std::fill(s->match_dist.begin(), s->match_dist.end(), 1 << 20);
    const P3PResult r = p3p_against(map_, kf, s->f, options_, thr_deg);
    if (r.inliers < options_.min_tracked_points) continue;
    s->T_wc = r.T_wc;
    for (const auto& [kp, pid] : r.kp_point) {
      s->point_of_kp[kp] = pid;
      s->match_dist[kp] = 0;
    }
    if (refine_current(s) < options_.min_tracked_points) continue;
    search_by_projection(s, local_points(kf), 0.5 * options_.search_radius_px);
    if (refine_current(s) >= options_.min_tracked_points) {
      s->has_pose = true;
      return true;
    }
  }
  return false;
}

bool Tracker::relocalise(FrameState* s) {
  const double thr_deg = 2 * options_.ransac_px / ppr_ * 180.0 / kPi<double>;
  // Short gaps: the camera is still near its last pose; match the local map with a wide
  // window around that prediction.
  if (last_T_wc_) {
    s->T_wc = *last_T_wc_;
    const std::vector<int> pts = local_points(reference_kf_);
    if (search_by_projection(s, pts, 4 * options_.search_radius_px) >= options_.min_tracked_points &&
        refine_current(s) >= options_.min_tracked_points) {
      search_by_projection(s, pts, 0.5 * options_.search_radius_px);
      if (refine_current(s) >= options_.reloc_min_inliers) {
        s->has_pose = true;
        return true;
      }
    }
    std::fill(s->point_of_kp.begin(), s->point_of_kp.end(), -1);
    std::fill(s->match_dist.begin(), s->match_dist.end(), 1 << 20);
  }
  P3PResult best;
  int best_kf = -1;
  const int n = map_.num_keyframes();
  for (int k = n - 1; k >= std::max(0, n - options_.reloc_max_keyframes); --k) {
    P3PResult r = p3p_against(map_, k, s->f, options_, thr_deg);
    if (r.inliers > best.inliers) {
      best = std::move(r);
      best_kf = k;
    }
  }
  if (best_kf < 0 || best.inliers < options_.reloc_min_inliers) return false;
  s->T_wc = best.T_wc;
  std::fill(s->point_of_kp.begin(), s->point_of_kp.end(), -1);
  for (const auto& [kp, pid] : best.kp_point) {
    s->point_of_kp[kp] = pid;
    s->match_dist[kp] = 0;
  }
  if (refine_current(s) < options_.min_tracked_points) return false;
  search_by_projection(s, local_points(best_kf), 0.5 * options_.search_radius_px);
  if (refine_current(s) < options_.reloc_min_inliers) return false;
  reference_kf_ = best_kf;
  s->has_pose = true;
  return true;
}

void Tracker::pose_pending_frames() {
  const double thr_deg = 2 * options_.ransac_px / ppr_ * 180.0 / kPi<double>;
  for (const auto& [index, f] : pending_) {
    P3PResult best;
    int best_kf = -1;
    for (int k = 0; k < std::min(2, map_.num_keyframes()); ++k) {
      P3PResult r = p3p_against(map_, k, f, options_, thr_deg);
      if (r.inliers > best.inliers) {
        best = std::move(r);
        best_kf = k;
      }
    }
    if (best_kf < 0 || best.inliers < options_.min_tracked_points) {
      results_[index].T_wc.reset();  // its rotation-only guess is not in the map's frame
      continue;
    }
    Points3d X;
    Bearings b;
    for (const auto& [kp, pid] : best.kp_point) {
      X.push_back(map_.point(pid).X_w);
      b.push_back(f.bearings[kp]);
    }
    BundleOptions o;
    o.pixels_per_radian = ppr_;
    Pose T = best.T_wc;
    refine_pose(&T, X, b, o);
    results_[index].T_wc = T;
    results_[index].num_tracked = best.inliers;
    anchors_.push_back({index, best_kf, map_.keyframe(best_kf).T_wc.inverse() * T});
  }
  pending_.clear();
}

}  // namespace odgs::slam
