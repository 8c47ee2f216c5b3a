// Tracker: keyframe insertion, triangulation, local bundle adjustment, culling, outputs.
#include <algorithm>
#include <cmath>
#include <set>
#include <string>
#include <unordered_map>
#include <unordered_set>

#include "odgs/capture/conventions.h"
#include "odgs/capture/error.h"
#include "odgs/slam/geometry.h"
#include "tracker_internal.h"

namespace odgs::slam {

int Tracker::best_reference(const FrameState& s) const {
  std::unordered_map<int, int> votes;
  for (int pid : s.point_of_kp)
    if (pid >= 0)
      for (const auto& [kf, unused] : map_.point(pid).observations) votes[kf]++;
  int best = reference_kf_, n = -1;
  for (const auto& [kf, c] : votes)
    if (c > n || (c == n && kf > best)) {
      best = kf;
      n = c;
    }
  return best;
}

bool Tracker::need_keyframe(const FrameState& s) const {
  const int since = static_cast<int>(s.index) - last_kf_frame_;
  if (since < 1) return false;
  if (since >= options_.keyframe_max_interval) return true;
  const Keyframe& ref = map_.keyframe(reference_kf_);
  int ref_tracked = 0;
  for (int pid : ref.point_ids)
    if (pid >= 0 && map_.point(pid).observations.size() >= 2) ++ref_tracked;
  if (s.num_tracked < options_.keyframe_track_ratio * ref_tracked) return true;
  // Parallax: baseline to the last keyframe against the median point distance.
  const Keyframe& last = map_.keyframe(map_.num_keyframes() - 1);
  std::vector<double> dist;
  for (int pid : s.point_of_kp)
    if (pid >= 0) dist.push_back((map_.point(pid).X_w - s.T_wc.t).norm());
  if (dist.empty()) return true;
  std::nth_element(dist.begin(), dist.begin() + dist.size() / 2, dist.end());
  const double baseline = (last.T_wc.t - s.T_wc.t).norm();
  return std::atan2(baseline, dist[dist.size() / 2]) * 180.0 / kPi<double> > options_.keyframe_min_parallax_deg;
}

int Tracker::create_keyframe(const FrameState& s) {
  Keyframe kf;
  kf.frame_index = s.index;
  kf.timestamp = s.timestamp;
  kf.T_wc = s.T_wc;
  kf.features = s.f;
  const int id = map_.add_keyframe(std::move(kf));
  for (std::size_t kp = 0; kp < s.point_of_kp.size(); ++kp) {
    const int pid = s.point_of_kp[kp];
    if (pid < 0) continue;
    map_.add_observation(pid, id, static_cast<int>(kp));
    // Keep the most recent appearance: ORB is not invariant to the ERP warp.
    map_.point(pid).descriptor = s.f.descriptors.row(static_cast<int>(kp)).clone();
  }
  triangulate_new_points(id);
  if (options_.local_ba) run_local_ba(id);
  cull_points(id);
  reference_kf_ = id;
  last_kf_frame_ = static_cast<int>(s.index);
  return id;
}

void Tracker::triangulate_new_points(int kf) {
  std::vector<int> neighbours = map_.covisible_keyframes(kf, options_.triangulation_neighbours);
  if (neighbours.empty() && kf > 0) neighbours.push_back(kf - 1);
  const double unit = kPi<double> / 180.0;
  const double thr_rad = options_.ransac_px / ppr_;
  TriangulationOptions to;
  to.min_parallax_deg = options_.triangulation_min_parallax_deg;
  to.max_error_deg = 2 * thr_rad / unit;
  for (int n : neighbours) {
    const Keyframe& K = map_.keyframe(kf);
    const Keyframe& N = map_.keyframe(n);
    if ((K.T_wc.t - N.T_wc.t).norm() < 1e-9) continue;
    std::vector<bool> ma(K.features.size()), mb(N.features.size());
    for (std::size_t i = 0; i < ma.size(); ++i) ma[i] = K.point_ids[i] < 0;
    for (std::size_t j = 0; j < mb.size(); ++j) mb[j] = N.point_ids[j] < 0;
    const auto matches = match_descriptors(K.features.descriptors, N.features.descriptors,
                                           options_.max_descriptor_distance, options_.match_ratio, true, ma, mb);
    const Pose T_NK = N.T_wc.inverse() * K.T_wc;
    for (const auto& m : matches) {
      const Eigen::Vector3d& fk = K.features.bearings[m.a];
      const Eigen::Vector3d& fn = N.features.bearings[m.b];
      // Epipolar gate before triangulating.
      if (relative_pose_residuals({fn}, {fk}, T_NK)[0] > 2 * thr_rad) continue;
      Eigen::Vector3d X;
      if (!triangulate_point(K.T_wc, fk, N.T_wc, fn, to, &X)) continue;
      const int pid = map_.add_point(X, K.features.rgb[m.a], K.features.descriptors.row(m.a));
      map_.add_observation(pid, kf, m.a);
      map_.add_observation(pid, n, m.b);
    }
  }
}

void Tracker::run_local_ba(int kf) {
  std::vector<int> window = map_.covisible_keyframes(kf, options_.ba_window - 1);
  window.push_back(kf);
  std::sort(window.begin(), window.end());
  std::set<int> in_window(window.begin(), window.end());
  std::vector<int> pts;
  std::unordered_set<int> seen;
  for (int k : window)
    for (int pid : map_.keyframe(k).point_ids)
      if (pid >= 0 && !map_.point(pid).bad && seen.insert(pid).second) pts.push_back(pid);
  std::set<int> fixed;
  for (int pid : pts)
    for (const auto& [k, unused] : map_.point(pid).observations)
      if (!in_window.count(k)) fixed.insert(k);
  // Monocular gauge: at least two fixed keyframes (position, rotation and scale).
  while (fixed.size() < 2 && window.size() > 1) {
    fixed.insert(window.front());
    in_window.erase(window.front());
    window.erase(window.begin());
  }
  if (fixed.empty() && window.size() == 1 && window[0] != 0) return;
  std::vector<int> cams(window.begin(), window.end());
  cams.insert(cams.end(), fixed.begin(), fixed.end());
  std::unordered_map<int, int> cam_index;
  BundleProblem p;
  for (std::size_t c = 0; c < cams.size(); ++c) {
    cam_index[cams[c]] = static_cast<int>(c);
    p.T_wc.push_back(map_.keyframe(cams[c]).T_wc);
    p.camera_fixed.push_back(!in_window.count(cams[c]) || cams[c] == 0);
  }
  std::vector<std::pair<int, int>> obs_ref;  // (point, keyframe)
  for (std::size_t j = 0; j < pts.size(); ++j) {
    p.points.push_back(map_.point(pts[j]).X_w);
    for (const auto& [k, kp] : map_.point(pts[j]).observations) {
      const auto it = cam_index.find(k);
      if (it == cam_index.end()) continue;
      p.observations.push_back({it->second, static_cast<int>(j), map_.keyframe(k).features.bearings[kp]});
      obs_ref.emplace_back(pts[j], k);
    }
  }
  BundleOptions o;
  o.pixels_per_radian = ppr_;
  o.max_iterations = options_.ba_iterations;
  if (options_.ba_max_time_s > 0) o.max_solver_time_s = options_.ba_max_time_s;
  const BundleSummary sum = solve_bundle(&p, o);
  if (!sum.solved) return;
  for (std::size_t c = 0; c < cams.size(); ++c)
    if (!p.camera_fixed[c]) map_.keyframe(cams[c]).T_wc = p.T_wc[c];
  for (std::size_t j = 0; j < pts.size(); ++j) map_.point(pts[j]).X_w = p.points[j];
  for (std::size_t i = 0; i < obs_ref.size(); ++i)
    if (!sum.inlier[i]) map_.erase_observation(obs_ref[i].first, obs_ref[i].second);
  for (int pid : pts)
    if (map_.point(pid).observations.size() < 2) map_.set_bad(pid);
}

void Tracker::cull_points(int kf) {
  for (int pid : map_.keyframe(kf).point_ids) {
    if (pid < 0) continue;
    MapPoint& p = map_.point(pid);
    if (p.bad) continue;
    // Often in view but rarely matched: a bad (repetitive or wrongly triangulated) point.
    if (p.visible >= 8 && p.found < 0.2 * p.visible) map_.set_bad(pid);
  }
}

std::vector<StampedPose> Tracker::trajectory() const {
  std::vector<std::pair<std::int64_t, Pose>> posed;
  for (const auto& a : anchors_) posed.emplace_back(a.result_index, map_.keyframe(a.keyframe).T_wc * a.T_kc);
  std::sort(posed.begin(), posed.end(), [](const auto& x, const auto& y) { return x.first < y.first; });
  std::vector<StampedPose> out;
  for (const auto& [i, T] : posed) {
    if (!out.empty() && results_[i].timestamp == out.back().timestamp) continue;
    out.push_back({results_[i].timestamp, T});
  }
  return out;
}

void Tracker::apply_scale(double s) {
  if (!(std::isfinite(s) && s > 0))
    throw InputError("Tracker::apply_scale", 0, "scale must be a finite number > 0, got " + std::to_string(s));
  auto scale = [s](Pose* T) { T->t *= s; };
  for (int k = 0; k < map_.num_keyframes(); ++k) scale(&map_.keyframe(k).T_wc);
  for (int p = 0; p < static_cast<int>(map_.points().size()); ++p) map_.point(p).X_w *= s;
  for (auto& a : anchors_) scale(&a.T_kc);
  for (auto& r : results_)
    if (r.T_wc) scale(&*r.T_wc);
  if (last_T_wc_) scale(&*last_T_wc_);
  if (prev_T_wc_) scale(&*prev_T_wc_);
}

void Tracker::map_points(Points3d* X, std::vector<Eigen::Vector3f>* rgb, int min_observations) const {
  X->clear();
  rgb->clear();
  for (const auto& p : map_.points()) {
    if (p.bad || static_cast<int>(p.observations.size()) < min_observations) continue;
    X->push_back(p.X_w);
    rgb->push_back(p.rgb);
  }
}

}  // namespace odgs::slam
