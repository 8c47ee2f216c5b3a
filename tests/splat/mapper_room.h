// The procedural room of the mapper tests: a roaming trajectory through odgs synth's room,
// rendered at exact poses, and the front end's points standing in for a sparse map.
#pragma once

#include <map>
#include <memory>
#include <utility>
#include <vector>

#include "odgs/capture/pose.h"
#include "odgs/splat/dataset.h"
#include "odgs/splat/mapper.h"
#include "odgs/synth/synth.h"

namespace odgs::splat::testing {

struct MapperRoom {
  std::unique_ptr<synth::Scene> scene;
  std::vector<Pose> poses;
  std::vector<Eigen::Vector3d> points;
  std::vector<Eigen::Vector3f> colours;
};

// Built once per process for each (ERP width, frame count).
inline const MapperRoom& mapper_room(int width, int frames) {
  static std::map<std::pair<int, int>, MapperRoom> cache;
  auto it = cache.find({width, frames});
  if (it != cache.end()) return it->second;
  synth::SynthOptions o;
  o.width = width;
  o.num_frames = frames;
  o.trajectory = "roam";
  MapperRoom r;
  r.scene = synth::make_scene(o);
  r.poses = synth::make_trajectory(o, *r.scene);
  r.scene->sample_surface(1500, 3, &r.points, &r.colours);
  return cache.emplace(std::make_pair(width, frames), std::move(r)).first->second;
}

// Frame k of the room as the mapper gets it (ERP `width` wide, exact pose; keyframes see
// every point, none new).
inline MapperFrame mapper_room_frame(const MapperRoom& room, int width, int k, bool keyframe) {
  cv::Mat bgr;
  synth::render_erp(*room.scene, room.poses[k], width, 1, 2, &bgr, nullptr);
  MapperFrame f;
  f.name = std::to_string(k) + ".png";
  f.frame_index = k;
  f.timestamp = 0.1 * k;
  f.camera = std::make_shared<Equirectangular>(width, width / 2);
  f.rgb = bgr8_to_rgb(bgr);
  f.T_wc = room.poses[k];
  f.keyframe = keyframe;
  if (keyframe) {
    f.points_w = room.points;
    f.points_rgb = room.colours;
    f.points_new.assign(room.points.size(), 0);
  }
  return f;
}

}  // namespace odgs::splat::testing
