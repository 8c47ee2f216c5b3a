#include "config_bind_node.h"

namespace odgs::runtime {

namespace {

template <class V, class O>
void mapper_fields(V& v, O& o) {
  v("insert_spacing_deg", o.insert_spacing_deg);
  v("insert_max_alpha", o.insert_max_alpha);
  v("insert_min_error", o.insert_min_error);
  v("insert_opacity", o.insert_opacity);
  v("insert_size_factor", o.insert_size_factor);
  v("confident_alpha", o.confident_alpha);
  v("point_depth_max_angle_deg", o.point_depth_max_angle_deg);
  v("point_depth_neighbours", o.point_depth_neighbours);
  v("coarse_depth_max_angle_deg", o.coarse_depth_max_angle_deg);
  v("extrapolated_opacity", o.extrapolated_opacity);
  v("floor_bound", o.floor_bound);
  v("floor_min_depression_deg", o.floor_min_depression_deg);
  v("floor_tolerance", o.floor_tolerance);
  v("floor_reach", o.floor_reach);
  v("max_insert_per_keyframe", o.max_insert_per_keyframe);
  v("recent_views", o.recent_views);
  v("recent_share", o.recent_share);
  v("staleness_iterations", o.staleness_iterations);
  v("mean_lr_factor", o.mean_lr_factor);
  v("mean_lr_per_range", o.mean_lr_per_range);
  v("densify_interval", o.densify_interval);
  v("densify_start", o.densify_start);
  v("sh_increase_interval", o.sh_increase_interval);
  v("optimise_poses", o.optimise_poses);
  v("pose_lr_rotation", o.pose_lr_rotation);
  v("pose_lr_translation", o.pose_lr_translation);
  v("pose_warmup_iterations", o.pose_warmup_iterations);
  v("optimise_exposure", o.optimise_exposure);
  v("max_views", o.max_views);
  v("max_gaussians", o.max_gaussians);
  v("seed", o.seed);
}

template <class V, class O>
void node_fields(V& v, O& o) {
  v("iterations_per_frame", o.iterations_per_frame);
  v("iterations_per_keyframe", o.iterations_per_keyframe);
  v("refine_iterations", o.refine_iterations);
  v("refine_seconds", o.refine_seconds);
  v("queue_capacity", o.queue_capacity);
  v("max_pending_frames", o.max_pending_frames);
  v("max_held_out", o.max_held_out);
  v("scale_after_keyframes", o.scale_after_keyframes);
  v("scale_update_threshold", o.scale_update_threshold);
  v("checkpoint_every_keyframes", o.checkpoint_every_keyframes);
  v("progress_interval_s", o.progress_interval_s);
  v("serve_port", o.serve_port);
  v("serve_bind", o.serve_bind);
  v("serve_publish_interval_s", o.serve_publish_interval_s);
  v("serve_render_threads", o.serve_render_threads);
  v("serve_nice", o.serve_nice);
  v("serve_via_erp", o.serve_via_erp);
  v.section("pose_refine", [&](auto& s) {
    s("iterations", o.pose_refine.iterations);
    s("lr_rotation", o.pose_refine.lr_rotation);
    s("lr_translation", o.pose_refine.lr_translation);
    s("downscale", o.pose_refine.downscale);
  });
}

}  // namespace

splat::MapperOptions bind_mapper(const ConfigSection& root) {
  splat::MapperOptions o;
  ConfigReader r(root.optional_section("mapper"));
  mapper_fields(r, o);
  r.finish();
  check_in_file(r.section(), o);
  return o;
}

NodeOptions bind_node(const ConfigSection& root) {
  NodeOptions o;
  ConfigReader r(root.optional_section("node"));
  node_fields(r, o);
  r.finish();
  check_in_file(r.section(), o);
  return o;
}

Json mapper_values(const splat::MapperOptions& options) {
  ConfigWriter w;
  mapper_fields(w, const_cast<splat::MapperOptions&>(options));
  return w.json();
}

Json node_values(const NodeOptions& options) {
  ConfigWriter w;
  node_fields(w, const_cast<NodeOptions&>(options));
  return w.json();
}

}  // namespace odgs::runtime
