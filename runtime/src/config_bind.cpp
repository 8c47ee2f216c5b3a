#include "config_bind.h"
#include "config_bind_node.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <limits>
#include <string>
#include <type_traits>
#include <vector>

namespace odgs::runtime {

// --- ConfigReader / ConfigWriter ---------------------------------------------------------------

static_assert(std::is_same_v<std::size_t, std::uint64_t>, "ConfigReader reads size_t fields as uint64_t");

bool ConfigReader::take(const char* key) {
  allowed_.insert(key);
  return section_.has(key);
}

void ConfigReader::finish() const { section_.check_keys(allowed_); }

void ConfigReader::bad_choice(const char* key, const std::string& got, std::initializer_list<const char*> names) const {
  std::string list;
  for (const char* n : names) list += (list.empty() ? "" : ", ") + std::string(n);
  throw odgs::InputError(section_.file(), section_.line(key),
                         section_.where(key) + " must be one of: " + list + " (got '" + got + "')");
}

void ConfigReader::operator()(const char* key, bool& value) {
  if (take(key)) value = section_.get_bool(key);
}

void ConfigReader::operator()(const char* key, int& value) {
  if (take(key)) value = section_.get_int(key);
}

void ConfigReader::operator()(const char* key, long long& value) {
  if (take(key)) value = section_.get_int64(key);
}

void ConfigReader::operator()(const char* key, std::uint64_t& value) {
  if (!take(key)) return;
  const long long v = section_.get_int64(key);
  if (v < 0) throw odgs::InputError(section_.file(), section_.line(key), section_.where(key) + " must be >= 0");
  value = static_cast<std::uint64_t>(v);
}

// A finite number beyond float's range would become inf in the options struct, and no
// check() that tests "> 0" would see it.
float ConfigReader::to_float(const char* key, double v) const {
  if (std::isfinite(v) && std::abs(v) > std::numeric_limits<float>::max()) {
    char text[32];
    std::snprintf(text, sizeof text, "%g", v);
    throw odgs::InputError(section_.file(), section_.line(key),
                           section_.where(key) + " is out of range (" + text + "; at most 3.4e38)");
  }
  return static_cast<float>(v);
}

void ConfigReader::operator()(const char* key, float& value) {
  if (take(key)) value = to_float(key, section_.get_double(key));
}

void ConfigReader::operator()(const char* key, double& value) {
  if (take(key)) value = section_.get_double(key);
}

void ConfigReader::operator()(const char* key, std::string& value) {
  if (take(key)) value = section_.get_string(key);
}

void ConfigReader::operator()(const char* key, std::array<float, 3>& value) {
  if (!take(key)) return;
  const std::vector<double> v = section_.get_doubles(key, value.size());
  for (std::size_t k = 0; k < value.size(); ++k) value[k] = to_float(key, v[k]);
}

namespace {

// The shortest decimal that reads back as `v` (as a double, so JSON shows what the file said).
double shortest_decimal(float v) {
  if (!std::isfinite(v)) return v;
  char buf[32];
  const auto r = std::to_chars(buf, buf + sizeof buf - 1, v);
  *r.ptr = '\0';
  return std::strtod(buf, nullptr);
}

}  // namespace

void ConfigWriter::operator()(const char* key, float value) { json_[key] = shortest_decimal(value); }

void ConfigWriter::operator()(const char* key, const std::array<float, 3>& value) {
  Json a = Json::array();
  for (float v : value) a.push_back(shortest_decimal(v));
  json_[key] = a;
}

// --- Field lists (config/default.yaml documents each key) --------------------------------------
// O is the options struct, const for ConfigWriter.

namespace {

template <class V, class O>
void log_fields(V& v, O& o) {
  v.choice("quat_order", o.quat_order, odgs::parse_quat_order, {"xyzw", "wxyz"});
  v("fps_without_gt", o.fps_without_gt);
}

template <class V, class O>
void lr_fields(V& v, O& o) {
  v("mean", o.lr.mean);
  v("mean_final", o.mean_lr_final);
  v("mean_delay_mult", o.mean_lr_delay_mult);
  v("mean_delay_steps", o.mean_lr_delay_steps);
  v("mean_max_steps", o.mean_lr_max_steps);
  v("mean_per_range", o.mean_lr_per_range);
  v("sh_dc", o.lr.sh_dc);
  v("sh_rest", o.lr.sh_rest);
  v("opacity", o.lr.opacity);
  v("log_scale", o.lr.log_scale);
  v("quat", o.lr.quat);
  v("adam_beta1", o.adam.beta1);
  v("adam_beta2", o.adam.beta2);
  v("adam_eps", o.adam.eps);
}

template <class V, class O>
void loss_fields(V& v, O& o) {
  v("ssim_lambda", o.ssim_lambda);
  v("cos_latitude_weighting", o.cos_latitude_weighting);
  v("mask_top_fraction", o.mask_top_fraction);
  v("mask_bottom_fraction", o.mask_bottom_fraction);
  v("depth_weight", o.depth_weight);
  v("depth_min_alpha", o.depth_min_alpha);
  v("depth_per_layer", o.depth_per_layer);
  v("depth_densifies", o.depth_densifies);
  v("depth_hidden_margin", o.depth_hidden_margin);
  v("opacity_weight", o.opacity_weight);
  v("distortion_weight", o.distortion_weight);
}

template <class V, class C>
void render_fields(V& v, C& c) {
  v("backend", c.render_backend);
  v("near", c.trainer.render.near);
  v("background", c.trainer.render.background);
  v("threads", c.trainer.render.threads);
  v("deterministic_backward", c.trainer.render.deterministic_backward);
  v.choice("eval_dilation", c.trainer.eval_dilation, splat::parse_eval_dilation, {"plain", "centre", "per_gaussian"});
  v("pinhole_via_erp", c.trainer.pinhole_via_erp);
}

template <class V, class C>
void init_fields(V& v, C& c) {
  v("knn", c.init.knn);
  v("opacity", c.init.initial_opacity);
  v("min_scale", c.init.min_scale);
  v("max_scale", c.init.max_scale);
  v("random_points", c.random_points);
  v("random_padding", c.random_padding);
}

template <class V, class O>
void densify_fields(V& v, O& o) {
  v("start_iteration", o.densify.start_iteration);
  v("stop_iteration", o.densify.stop_iteration);
  v("interval", o.densify.interval);
  v("min_interval", o.min_densify_interval);
  v("opacity_reset_interval", o.densify.opacity_reset_interval);
  v("min_opacity_reset_interval", o.min_opacity_reset_interval);
  v("reset_opacity", o.densify.reset_opacity);
  v("grad_threshold_min", o.densify.grad_threshold_min);
  v("grad_threshold_max", o.densify.grad_threshold_max);
  v("grad_threshold_pinhole", o.densify.grad_threshold_pinhole);
  v("percent_dense", o.densify.percent_dense);
  v("split_count", o.densify.split_count);
  v("prune_min_opacity", o.densify.min_opacity);
  v("big_prune_after", o.densify.big_prune_after);
  v("prune_max_screen_radius", o.densify.max_screen_radius);
  v("split_screen_large", o.densify.screen_split);
  v("screen_rule_with_budget", o.densify.screen_rule_with_budget);
  v("screen_radius_from_budget", o.densify.screen_radius_from_budget);
  v("screen_error_ratio", o.densify.screen_error_ratio);
  v("prune_max_world_size", o.densify.max_world_size);
  v("size_bound", o.densify.size_bound);
  v("max_gaussians", o.densify.max_gaussians);
  v("growth_fraction", o.densify.growth_fraction);
  v("growth_stop_gain", o.densify.growth_stop_gain);
  v("split_by_exchange", o.densify.split_by_exchange);
  v("growth_stop_rounds", o.densify.growth_stop_rounds);
  v("explained_l1", o.densify.explained_l1);
  v("weight_prune_interval", o.weight_prune_interval);
  v("weight_prune_views", o.weight_prune_views);
  v("min_blend_weight", o.min_blend_weight);
}

template <class V, class C>
void floor_fields(V& v, C& c) {
  v("fit", c.fit_floor);
  v("tolerance", c.trainer.floor_tolerance);
  v("reach", c.trainer.floor_reach);
}

template <class V, class O>
void exposure_fields(V& v, O& e) {
  v("optimise", e.optimise);
  v("min_alpha", e.min_alpha);
  v("fit_step", e.fit_step);
  v("start_iteration", e.start_iteration);
}

template <class V, class C>
void range_sample_fields(V& v, C& c) {
  v("surfel_scale", c.trainer.range_samples.surfel_scale);
  v("max_surfel_deg", c.trainer.range_samples.max_surfel_deg);
  v("occlusion_margin", c.trainer.range_samples.occlusion_margin);
  v("map_margin", c.trainer.range_samples.map_margin);
  v("min_range", c.trainer.range_samples.min_range);
  v("map_check_iteration", c.trainer.range_samples.map_check_iteration);
}

template <class V, class C>
void train_fields(V& v, C& c) {
  v("iterations", c.iterations);
  v("reference_iterations", c.trainer.reference_iterations);
  v("budget_slowdown", c.budget_slowdown);
  v("hold_out_every", c.dataset.hold_out_every);
  v("downscale", c.dataset.downscale);
  v.choice("camera_model", c.dataset.camera_mode, splat::parse_camera_mode, {"erp", "cubemap"});
  v("cubemap_face_size", c.dataset.cubemap_face_size);
  v("trajectory_max_dt", c.dataset.trajectory_max_dt);
  v("seed", c.trainer.seed);
  v("sh_degree", c.trainer.sh_degree);
  v("sh_increase_interval", c.trainer.sh_increase_interval);
  v("extent_floor", c.trainer.extent_floor);
  v("extent_from_points", c.extent_from_points);
  v("progress_every", c.progress_every);
  v("csv_every", c.csv_every);
  v.section("lr", [&](auto& s) { lr_fields(s, c.trainer); });
  v.section("loss", [&](auto& s) { loss_fields(s, c.trainer.loss); });
  v.section("render", [&](auto& s) { render_fields(s, c); });
  v.section("init", [&](auto& s) { init_fields(s, c); });
  v.section("densify", [&](auto& s) { densify_fields(s, c.trainer); });
  v.section("floor", [&](auto& s) { floor_fields(s, c); });
  v.section("range_samples", [&](auto& s) { range_sample_fields(s, c); });
  v.section("exposure", [&](auto& s) { exposure_fields(s, c.trainer.exposure); });
}

template <class V, class O>
void feature_fields(V& v, O& f) {
  v.choice("detector", f.detector, slam::parse_feature_detector, {"erp", "cube"});
  v("max_features", f.max_features);
  v("fast_threshold", f.fast_threshold);
  v("pyramid_levels", f.pyramid_levels);
  v("scale_factor", f.scale_factor);
  v("grid_cell_px", f.grid_cell_px);
  v("max_abs_lat_deg", f.max_abs_lat_deg);
  v("mask_top_fraction", f.mask_top_fraction);
  v("mask_bottom_fraction", f.mask_bottom_fraction);
}

template <class V, class O>
void tracker_fields(V& v, O& o) {
  v.section("features", [&](auto& s) { feature_fields(s, o.features); });
  v("camera_height", o.camera_height);
  v("min_features", o.min_features);
  v("ransac_px", o.ransac_px);
  v("search_radius_px", o.search_radius_px);
  v("max_descriptor_distance", o.max_descriptor_distance);
  v("match_ratio", o.match_ratio);
  v("init_min_matches", o.init_min_matches);
  v("init_min_points", o.init_min_points);
  v("init_min_parallax_deg", o.init_min_parallax_deg);
  v("init_rotation_inlier_ratio", o.init_rotation_inlier_ratio);
  v("min_tracked_points", o.min_tracked_points);
  v("local_keyframes", o.local_keyframes);
  v("keyframe_max_interval", o.keyframe_max_interval);
  v("keyframe_track_ratio", o.keyframe_track_ratio);
  v("keyframe_min_parallax_deg", o.keyframe_min_parallax_deg);
  v("triangulation_min_parallax_deg", o.triangulation_min_parallax_deg);
  v("triangulation_neighbours", o.triangulation_neighbours);
  v("ba_window", o.ba_window);
  v("ba_iterations", o.ba_iterations);
  v("ba_max_time_s", o.ba_max_time_s);
  v("local_ba", o.local_ba);
  v("reloc_min_inliers", o.reloc_min_inliers);
  v("reloc_max_keyframes", o.reloc_max_keyframes);
}

template <class V, class O>
void capture_fields(V& v, O& o) {
  v("device", o.device);
  v("pixel_format", o.pixel_format);
  v("width", o.width);
  v("height", o.height);
  v("fps", o.fps);
  v("buffers", o.buffers);
  v("poll_timeout_s", o.poll_timeout_s);
  v("timeouts_before_restart", o.timeouts_before_restart);
  v("restarts_before_reopen", o.restarts_before_reopen);
  v("eio_before_restart", o.eio_before_restart);
  v("backoff_initial_s", o.backoff_initial_s);
  v("backoff_max_s", o.backoff_max_s);
  v("reconnect_timeout_s", o.reconnect_timeout_s);
  v("reject_stale", o.reject_stale);
}

// Binds section `name` of `root` into `options` (struct defaults for what the file omits).
template <class O, class Fields>
void read_section(const ConfigSection& root, const char* name, O& options, Fields fields) {
  ConfigReader r(root.optional_section(name));
  fields(r, options);
  r.finish();
}

template <class O, class Fields>
Json section_values(const O& options, Fields fields) {
  ConfigWriter w;
  fields(w, options);
  return w.json();
}

}  // namespace

// A backend name make_rasterizer() takes: "auto" or one built into this binary.
static void check_backend_name(const std::string& name) {
  const std::vector<std::string> built = splat::rasterizer_backends();
  if (name == "auto" || std::find(built.begin(), built.end(), name) != built.end()) return;
  std::string list = "auto";
  for (const auto& b : built) list += ", " + b;
  throw odgs::InputError("train.render.backend '" + name + "' is not one of: " + list);
}

// --- Binders -----------------------------------------------------------------------------------

void TrainConfig::check() const {
  if (iterations < 1) throw odgs::InputError("train.iterations must be >= 1");
  if (!(budget_slowdown >= 1.0)) throw odgs::InputError("train.budget_slowdown must be >= 1");
  if (progress_every < 1 || csv_every < 1) throw odgs::InputError("train.progress_every and train.csv_every must be >= 1");
  if (random_points < 1) throw odgs::InputError("train.init.random_points must be >= 1");
  if (!(random_padding >= 0) || !std::isfinite(random_padding))
    throw odgs::InputError("train.init.random_padding must be a finite number >= 0");
  check_backend_name(render_backend);
  if (trainer.exposure.optimise && dataset.camera_mode == splat::CameraMode::kCubemap)
    throw odgs::InputError("train.exposure.optimise needs train.camera_model erp (a cube face is not a frame: the six "
                           "faces of one frame would get six exposures)");
  trainer.check();
  dataset.check();
  init.check();
}

odgs::LogReadOptions bind_log(const ConfigSection& root) {
  odgs::LogReadOptions o;
  read_section(root, "log", o, [](auto& v, auto& x) { log_fields(v, x); });
  check_in_file(root.optional_section("log"), o);
  return o;
}

TrainConfig bind_train(const ConfigSection& root) {
  TrainConfig c;
  read_section(root, "train", c, [](auto& v, auto& x) { train_fields(v, x); });
  c.dataset.quat_order = bind_log(root).quat_order;
  c.init.max_sh_degree = c.trainer.sh_degree;
  check_in_file(root.optional_section("train"), c);
  return c;
}

slam::TrackerOptions bind_tracker(const ConfigSection& root) {
  slam::TrackerOptions o;
  read_section(root, "slam", o, [](auto& v, auto& x) { tracker_fields(v, x); });
  check_in_file(root.optional_section("slam"), o);
  return o;
}

odgs::V4l2Options bind_capture(const ConfigSection& root) {
  odgs::V4l2Options o;
  read_section(root, "capture", o, [](auto& v, auto& x) { capture_fields(v, x); });
  check_in_file(root.optional_section("capture"), o);
  return o;
}

ConfigSection load_checked_config(const std::string& path) {
  ConfigSection root = load_config(path);
  bind_log(root);
  bind_train(root);
  bind_tracker(root);
  bind_capture(root);
  bind_mapper(root);
  bind_node(root);
  return root;
}

Json log_values(const odgs::LogReadOptions& o) {
  return section_values(o, [](auto& v, auto& x) { log_fields(v, x); });
}
Json train_values(const TrainConfig& c) {
  return section_values(c, [](auto& v, auto& x) { train_fields(v, x); });
}
Json tracker_values(const slam::TrackerOptions& o) {
  return section_values(o, [](auto& v, auto& x) { tracker_fields(v, x); });
}
Json capture_values(const odgs::V4l2Options& o) {
  return section_values(o, [](auto& v, auto& x) { capture_fields(v, x); });
}

}  // namespace odgs::runtime
