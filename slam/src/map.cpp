#include "odgs/slam/map.h"

#include <algorithm>

namespace odgs::slam {

int Map::add_keyframe(Keyframe kf) {
  kf.id = static_cast<int>(keyframes_.size());
  kf.point_ids.assign(kf.features.size(), -1);
  kf.covisibility.clear();
  keyframes_.push_back(std::move(kf));
  return keyframes_.back().id;
}

int Map::add_point(const Eigen::Vector3d& X_w, const Eigen::Vector3f& rgb, const cv::Mat& descriptor) {
  MapPoint p;
  p.id = static_cast<int>(points_.size());
  p.X_w = X_w;
  p.rgb = rgb;
  p.descriptor = descriptor.clone();
  points_.push_back(std::move(p));
  return points_.back().id;
}

void Map::link(int a, int b, int delta) {
  if (a == b) return;
  auto& ca = keyframes_[a].covisibility;
  auto& cb = keyframes_[b].covisibility;
  if ((ca[b] += delta) <= 0) ca.erase(b);
  if ((cb[a] += delta) <= 0) cb.erase(a);
}

void Map::add_observation(int point, int kf, int kp) {
  MapPoint& p = points_[point];
  if (p.bad || p.observations.count(kf)) return;
  Keyframe& k = keyframes_[kf];
  if (k.point_ids[kp] >= 0) return;  // keypoint already explains another point
  for (const auto& [other, unused] : p.observations) link(kf, other, 1);
  p.observations[kf] = kp;
  k.point_ids[kp] = point;
  if (p.first_keyframe < 0) p.first_keyframe = kf;
}

void Map::erase_observation(int point, int kf) {
  MapPoint& p = points_[point];
  auto it = p.observations.find(kf);
  if (it == p.observations.end()) return;
  keyframes_[kf].point_ids[it->second] = -1;
  p.observations.erase(it);
  for (const auto& [other, unused] : p.observations) link(kf, other, -1);
}

void Map::set_bad(int point) {
  MapPoint& p = points_[point];
  while (!p.observations.empty()) erase_observation(point, p.observations.begin()->first);
  p.bad = true;
}

int Map::num_good_points() const {
  int n = 0;
  for (const auto& p : points_) n += !p.bad;
  return n;
}

std::vector<int> Map::covisible_keyframes(int kf, int max, int min_shared) const {
  std::vector<std::pair<int, int>> v;
  for (const auto& [other, shared] : keyframes_[kf].covisibility)
    if (shared >= min_shared) v.emplace_back(shared, other);
  std::sort(v.begin(), v.end(), [](const auto& a, const auto& b) { return a.first != b.first ? a.first > b.first : a.second > b.second; });
  std::vector<int> out;
  for (const auto& [shared, id] : v) {
    if (static_cast<int>(out.size()) >= max) break;
    out.push_back(id);
  }
  return out;
}

}  // namespace odgs::slam
