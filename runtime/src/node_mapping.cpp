// Mapping node, mapping thread: the IncrementalMapper fed from the queue; checkpoints.
#include <chrono>
#include <cstdio>
#include <filesystem>

#include "odgs/capture/error.h"

#include "json.h"
#include "node_impl.h"
#include "odgs/splat/map_checkpoint.h"

namespace odgs::runtime {

namespace {
double ms_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
}
}  // namespace

void MappingNode::Impl::handle(MapperMsg& msg, bool fixed_schedule, bool optimise) {
  if (msg.seq >= 0) messages_consumed = msg.seq + 1;  // before a checkpoint this message may trigger
  switch (msg.kind) {
    case MapperMsg::Kind::kScale:
      // The front end's total scale: the map follows by the ratio (a repeat changes nothing).
      if (msg.scale != mapper_scale) mapper->apply_scale(msg.scale / mapper_scale);
      mapper_scale = msg.scale;
      mapper_scale_metric = true;
      return;
    case MapperMsg::Kind::kPoses:
      for (const auto& [index, pose] : msg.poses) mapper->update_frontend_pose(index, pose);
      return;
    case MapperMsg::Kind::kFrame: break;
  }
  const auto t0 = std::chrono::steady_clock::now();
  const bool keyframe = msg.frame.keyframe;
  const std::int64_t index = msg.frame.frame_index;
  if (keyframe && mapped_keyframes > 0) iterations_per_keyframe.push_back(static_cast<int>(iterations_since_keyframe));
  if (keyframe) iterations_since_keyframe = 0, ++mapped_keyframes;
  mapper->add_frame(std::move(msg.frame));
  const long long before = mapper->iterations();
  if (fixed_schedule && optimise) mapper->optimise(keyframe ? opt.iterations_per_keyframe : opt.iterations_per_frame);
  iterations_since_keyframe += mapper->iterations() - before;
  (keyframe ? keyframe_map_ms : frame_map_ms).push_back(ms_since(t0));
  last_mapped_index = index;
  ++n_mapped;
  n_gaussians = mapper->model().size();
  n_iterations = mapper->iterations();
  gaussians_over_time.emplace_back(index, mapper->model().size());
  if (keyframe && opt.checkpoint_every_keyframes > 0 && mapped_keyframes % opt.checkpoint_every_keyframes == 0)
    save_checkpoint();
  publish_map(false);
}

void MappingNode::Impl::publish_map(bool force, bool final) {
  if (!publisher || mapper->model().empty()) return;
  const auto now = std::chrono::steady_clock::now();
  if (!force && publisher->revision() > 0 &&
      std::chrono::duration<double>(now - last_publish).count() < opt.serve_publish_interval_s)
    return;
  const MapScale scale = opt.poses == "gt" || mapper_scale_metric ? MapScale::kMetric : MapScale::kArbitrary;
  CameraPath path;
  for (std::size_t i = 0; i < mapper->num_views(); ++i) {
    const Eigen::Vector3d c = mapper->view_pose(i).t;
    path.frames.push_back(c);
    if (mapper->view_state(i).keyframe) path.keyframes.push_back(c);
  }
  publisher->publish(mapper->model(), scale, source_description, mapper->iterations(), final, std::move(path));
  last_publish = now;
}

void MappingNode::Impl::mapping_loop(const StopToken& stop) {
  try {
    const bool fixed = !opt.realtime;
    while (!stop.stop_requested()) {
      // Real time: train on what is there until the next frame arrives.
      const bool can_train = !fixed && mapper->num_views() > 0 && !mapper->model().empty();
      std::optional<MapperMsg> msg = queue.pop(can_train ? 0.0 : 0.2);
      if (msg) {
        handle(*msg, fixed);
      } else if (queue.finished()) {
        break;
      } else if (can_train) {
        mapper->optimise(1);
        ++iterations_since_keyframe;
        n_iterations = mapper->iterations();
        n_gaussians = mapper->model().size();
        publish_map(false);
      }
    }
    // Stopped: what is still queued goes into the map in order, without iterations, so that the
    // map and the front end agree in what is saved (scale, pose updates) and a checkpoint
    // holds a whole prefix of the message stream (a resume sends exactly the rest).
    while (std::optional<MapperMsg> rest = queue.pop(0.0)) handle(*rest, fixed, /*optimise=*/false);
  } catch (...) {
    fail(std::current_exception());
    queue.close();
  }
  mapping_done = true;
}

splat::MapCheckpoint MappingNode::Impl::make_checkpoint() const {
  splat::MapCheckpoint c = mapper->checkpoint();
  c.frames_consumed = last_mapped_index + 1;
  c.mapper_iterations = mapper->iterations();
  c.metric_scale = mapper_scale;
  c.scale_is_metric = mapper_scale_metric;
  c.source = source_description;
  c.metadata_json = checkpoint_metadata().dump();
  return c;
}

Json MappingNode::Impl::checkpoint_metadata() const {
  Json over_time = Json::array();
  for (const auto& [index, count] : gaussians_over_time) over_time.push_back(Json::array({index, count}));
  return Json{{"messages_consumed", messages_consumed},
              {"mapped_keyframes", mapped_keyframes},
              {"iterations_since_keyframe", iterations_since_keyframe},
              {"iterations_per_keyframe", iterations_per_keyframe},
              {"gaussians_over_time", over_time}};
}

void MappingNode::Impl::restore_checkpoint_metadata(const std::string& text) {
  if (text.empty()) return;  // a checkpoint written without node state
  try {
    const Json j = Json::parse(text);
    if (!j.is_object()) throw InputError("checkpoint: the node's metadata is not a JSON object");
    const std::int64_t consumed = j.value("messages_consumed", std::int64_t{-1});
    if (consumed < -1) throw InputError("checkpoint: messages_consumed must be >= 0");
    resume_messages = consumed;
    messages_consumed = std::max<std::int64_t>(consumed, 0);
    mapped_keyframes = j.value("mapped_keyframes", 0);
    iterations_since_keyframe = j.value("iterations_since_keyframe", 0LL);
    iterations_per_keyframe = j.value("iterations_per_keyframe", std::vector<int>());
    gaussians_over_time.clear();
    for (const Json& p : j.value("gaussians_over_time", Json::array()))
      gaussians_over_time.emplace_back(p.at(0).get<std::int64_t>(), p.at(1).get<std::size_t>());
    if (mapped_keyframes < 0 || iterations_since_keyframe < 0)
      throw InputError("checkpoint: the node's metadata has negative counters");
  } catch (const Json::exception& e) {
    throw InputError(std::string("checkpoint: the node's metadata is malformed: ") + e.what());
  }
}

void MappingNode::Impl::save_checkpoint() {
  const auto t0 = std::chrono::steady_clock::now();
  try {
    splat::save_checkpoint((std::filesystem::path(opt.out_dir) / "checkpoint.odgs").string(), make_checkpoint());
  } catch (const InputError& e) {  // e.g. disk full: mapping goes on, the previous checkpoint stays
    std::fprintf(stderr, "[node] checkpoint not written: %s\n", e.what());
    ++checkpoint_failures;
    return;
  }
  ++checkpoints;
  checkpoint_ms += ms_since(t0);
}

}  // namespace odgs::runtime
