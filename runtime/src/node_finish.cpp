// Mapping node, the end: refinement, every pose on the map, evaluation, outputs.
#include <opencv2/imgcodecs.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>

#include "node_impl.h"
#include "node_report.h"
#include "odgs/capture/error.h"
#include "odgs/capture/log_io.h"
#include "odgs/slam/trajectory_eval.h"
#include "odgs/splat/dataset.h"
#include "odgs/splat/depth_eval.h"
#include "odgs/splat/metrics.h"

namespace fs = std::filesystem;

namespace odgs::runtime {

namespace {

double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

void write_png(const fs::path& path, const std::vector<float>& rgb, int w, int h) {
  std::vector<uchar> buf;
  if (!cv::imencode(".png", splat::rgb_to_bgr8(rgb.data(), w, h), buf)) throw std::runtime_error("cannot encode " + path.string());
  write_file_atomic(path.string(), std::string(buf.begin(), buf.end()));
}

std::string png_name(const std::string& name) { return fs::path(name).stem().string() + ".png"; }

}  // namespace

namespace {

// Step 1: refinement after the last frame, in chunks, so that a stop request (Ctrl-C,
// SIGTERM) ends it early; by time (refine_seconds) or by iterations.
void refine_map(MappingNode::Impl& n, const StopToken& stop, NodeReport* rep) {
  const auto t_refine = std::chrono::steady_clock::now();
  int done = 0;
  if (n.opt.refine_seconds > 0) {
    const int est = 100000;
    while (seconds_since(t_refine) < n.opt.refine_seconds && !stop.stop_requested()) {
      // The schedule's length is unknown for a time budget: decay over the estimated total.
      const double per_it = done > 0 ? seconds_since(t_refine) / done : 0.1;
      const int total = std::max(done + 1, static_cast<int>(n.opt.refine_seconds / std::max(1e-3, per_it)));
      n.mapper->refine(10, done, std::min(total, est));
      done += 10;
      n.publish_map(false);
    }
  } else {
    while (done < n.opt.refine_iterations && !stop.stop_requested() && !n.mapper->model().empty()) {
      const int k = std::min(50, n.opt.refine_iterations - done);
      n.mapper->refine(k, done, n.opt.refine_iterations);
      done += k;
      n.publish_map(false);
    }
  }
  rep->refine_iterations = done;
}

// Step 2's result: every frame's pose and the held-out views to evaluate.
struct FinalPoses {
  std::map<std::int64_t, Pose> frontend, final_pose;
  std::vector<splat::View> test;       // held-out frames at their refined poses
  std::vector<const Frame*> test_frames;
  std::vector<Pose> test_frontend;     // the same at the front end's poses
  std::map<std::int64_t, splat::Exposure> exposure;  // mapper.optimise_exposure: trained and held-out frames'
};

// Training views at the front end's pose times the photometric correction, held-out frames
// refined against the map, the rest at their front-end pose.
FinalPoses final_poses(MappingNode::Impl& n, const StopToken& stop, bool* interrupted, NodeReport* rep) {
  const auto t_pose = std::chrono::steady_clock::now();
  FinalPoses p;
  if (n.tracker) {
    for (const auto& tp : n.tracker->trajectory()) {
      const auto it = n.index_of_timestamp.find(tp.timestamp);
      if (it != n.index_of_timestamp.end() && tp.T_wc.is_finite()) p.frontend[it->second] = tp.T_wc;
    }
  } else {
    for (const auto& f : n.frames)
      if (f.ground_truth) p.frontend[f.index] = *f.ground_truth;
  }
  p.final_pose = p.frontend;
  const bool exposure = n.mapper->options().optimise_exposure;
  for (std::size_t i = 0; i < n.mapper->num_views(); ++i) {
    const splat::MapperViewState& s = n.mapper->view_state(i);
    p.final_pose[s.frame_index] = n.mapper->view_pose(i);
    if (exposure) p.exposure[s.frame_index] = n.mapper->trainer().views()[i].exposure;
  }
  for (const auto& [frame, index] : n.held_out) {
    const auto it = p.frontend.find(index);
    if (it == p.frontend.end()) continue;  // never posed: counted in the report
    splat::PoseRefineResult pr;
    if (stop.stop_requested()) *interrupted = true;
    splat::Exposure e;  // a held-out frame's exposure is unknown: fitted against the map like its pose
    Pose refined = it->second;
    if (n.tracker && !n.mapper->model().empty() && !*interrupted)
      refined = n.mapper->refine_pose(*frame.camera, splat::bgr8_to_rgb(frame.image), it->second, n.opt.pose_refine,
                                      &pr, &e);
    else if (exposure && !*interrupted)
      e = n.mapper->fit_exposure_at(*frame.camera, splat::bgr8_to_rgb(frame.image), refined);
    rep->held_out_refined += pr.accepted;
    p.final_pose[index] = refined;
    if (exposure) p.exposure[index] = e;
    p.test.push_back(splat::view_from_frame(frame, refined));
    p.test.back().exposure = e;
    p.test_frames.push_back(&frame);
    p.test_frontend.push_back(it->second);
  }
  rep->pose_refine_seconds = seconds_since(t_pose);
  return p;
}

// Step 3: the trajectory file and its accuracy against ground truth. Returns the scale from
// map units to metres (the gt alignment's; 1 without ground truth).
double write_trajectory(const MappingNode::Impl& n, FinalPoses& p, const fs::path& out, NodeReport* rep) {
  std::vector<StampedPose> traj, traj_frontend, gt;
  for (const auto& f : n.frames) {
    if (p.final_pose.count(f.index)) traj.push_back({f.timestamp, p.final_pose[f.index]});
    if (p.frontend.count(f.index)) traj_frontend.push_back({f.timestamp, p.frontend[f.index]});
    if (f.ground_truth) gt.push_back({f.timestamp, *f.ground_truth});
  }
  rep->frames_posed = traj.size();
  if (!traj.empty()) write_tum((out / "trajectory.tum").string(), traj);
  double align_scale = 1.0;
  if (gt.size() >= 3 && traj.size() >= 3 && traj_frontend.size() >= 3) {
    try {
      slam::EvalOptions eo;
      rep->ate = slam::evaluate_trajectory(traj, gt, eo);
      rep->ate_frontend = slam::evaluate_trajectory(traj_frontend, gt, eo);
      rep->has_ate = true;
      align_scale = rep->ate->alignment.scale;
    } catch (const std::exception& e) {
      std::fprintf(stderr, "[node] no trajectory accuracy: %s\n", e.what());
    }
  }
  return align_scale;
}

// Step 4a: held-out frames at their final poses (and at the front end's, to show what
// refinement did) and the map's depth there.
void evaluate_held_out(MappingNode::Impl& n, const FinalPoses& p, double align_scale, const fs::path& out,
                       NodeReport* rep) {
  splat::Trainer& tr = n.mapper->trainer();
  if (tr.model().empty() || p.test.empty()) return;
  if (n.opt.write_images) fs::create_directories(out / "test");
  const splat::EvalSink sink = [&](const splat::View& v, const std::vector<float>& rgb) {
    if (n.opt.write_images) write_png(out / "test" / png_name(v.name), rgb, v.width(), v.height());
  };
  rep->test = tr.evaluate(p.test, splat::CameraMode::kErp, 0, sink);
  std::vector<splat::View> at_frontend = p.test;
  for (std::size_t i = 0; i < at_frontend.size(); ++i) at_frontend[i].T_wc = p.test_frontend[i];
  rep->test_frontend = tr.evaluate(at_frontend, splat::CameraMode::kErp, 0);
  splat::DepthErrorAccumulators depth;
  for (std::size_t i = 0; i < p.test.size(); ++i) {
    const Frame& f = *p.test_frames[i];
    if (f.depth.empty()) continue;
    splat::RenderOptions ro = tr.options().render;
    splat::request_depth(splat::DepthStatistic::kMedian, &ro);
    splat::RenderOutput r;
    tr.rasterizer().forward(tr.model(), *f.camera, p.test[i].T_wc, ro, &r);
    depth.add(r, f.depth, align_scale, p.test[i].name);
  }
  if (depth.frames() > 0) rep->depth = depth.report();
}

// Step 4b: the log's perspective views, placed relative to their ERP frame's final pose.
void evaluate_perspective(MappingNode::Impl& n, FinalPoses& p, double align_scale, const fs::path& out,
                          NodeReport* rep) {
  splat::Trainer& tr = n.mapper->trainer();
  if (tr.model().empty() || n.opt.log_dir.empty()) return;
  try {
    const Log360 log = read_log(n.opt.log_dir);
    std::map<std::string, std::int64_t> index_of_name;
    for (const auto& f : n.frames) index_of_name[f.name] = f.index;
    std::vector<splat::View> persp;
    for (const PerspectiveView& pv : log.views) {
      const LogFrame* lf = nullptr;
      for (const auto& f : log.frames)
        if (f.frame_id == pv.frame_id) lf = &f;
      if (!lf || !lf->T_wc || !index_of_name.count(lf->name) || !p.final_pose.count(index_of_name[lf->name])) continue;
      Pose rel = lf->T_wc->inverse() * pv.T_wc;  // the view in its ERP frame's camera (metres)
      rel.t /= align_scale;
      splat::View v;
      v.name = pv.name;
      v.camera = std::make_shared<Pinhole>(pv.camera);
      v.T_wc = p.final_pose[index_of_name[lf->name]] * rel;
      if (const auto e = p.exposure.find(index_of_name[lf->name]); e != p.exposure.end()) v.exposure = e->second;
      v.rgb = splat::bgr8_to_rgb(read_image_checked(pv.image_path, pv.camera.width(), pv.camera.height()));
      persp.push_back(std::move(v));
    }
    if (n.opt.write_images && !persp.empty()) fs::create_directories(out / "test_persp");
    const splat::EvalSink sink = [&](const splat::View& v, const std::vector<float>& rgb) {
      if (n.opt.write_images) write_png(out / "test_persp" / png_name(v.name), rgb, v.width(), v.height());
    };
    rep->persp = tr.evaluate(persp, splat::CameraMode::kErp, 0, sink);
  } catch (const InputError& e) {
    std::fprintf(stderr, "[node] perspective views not evaluated: %s\n", e.what());
  }
}

// Step 5: the keyframes' images and poses.
void save_keyframes(MappingNode::Impl& n, const fs::path& out) {
  fs::create_directories(out / "keyframes");
  std::vector<StampedPose> kf_poses;
  const splat::Trainer& tr = n.mapper->trainer();
  for (std::size_t i = 0; i < n.mapper->num_views(); ++i) {
    const splat::MapperViewState& s = n.mapper->view_state(i);
    if (!s.keyframe) continue;
    kf_poses.push_back({s.timestamp, n.mapper->view_pose(i)});
    const splat::View& v = tr.views()[i];
    write_png(out / "keyframes" / png_name(v.name), v.rgb, v.width(), v.height());
  }
  if (!kf_poses.empty()) write_tum((out / "keyframes" / "keyframes.tum").string(), kf_poses);
}

}  // namespace

NodeResult MappingNode::Impl::finish(FrameSource& source, const StopToken& stop, bool interrupted) {
  NodeReport rep;
  const fs::path out(opt.out_dir);
  fs::create_directories(out);
  // 1. Refinement (skipped after a stop request: save what there is, quickly).
  const auto t_refine = std::chrono::steady_clock::now();
  if (!interrupted && mapper->num_views() > 0 && !mapper->model().empty()) refine_map(*this, stop, &rep);
  rep.refine_seconds = seconds_since(t_refine);
  interrupted = interrupted || stop.stop_requested();
  // The map and a checkpoint first: an evaluation that fails must not lose them.
  if (!mapper->model().empty()) mapper->trainer().save((out / "map.ply").string());
  publish_map(true, /*final=*/true);
  if (mapper->num_views() > 0) save_checkpoint();
  // 2.-3. Every pose, the trajectory and its accuracy.
  FinalPoses poses = final_poses(*this, stop, &interrupted, &rep);
  const double align_scale = write_trajectory(*this, poses, out, &rep);  // map units -> metres
  // 4. Evaluation.
  const auto t_eval = std::chrono::steady_clock::now();
  evaluate_held_out(*this, poses, align_scale, out, &rep);
  evaluate_perspective(*this, poses, align_scale, out, &rep);
  rep.eval_seconds = seconds_since(t_eval);
  // 5. The keyframes, the report.
  const auto t_save = std::chrono::steady_clock::now();
  save_keyframes(*this, out);
  rep.save_seconds = seconds_since(t_save);
  rep.total_seconds = seconds_since(run_start);
  rep.interrupted = interrupted;
  fill_report(*this, source, &rep);
  write_report(rep, out, !opt.quiet);
  NodeResult r;
  r.exit_code = interrupted ? 130 : 0;
  r.report_path = (out / "report.json").string();
  return r;
}

}  // namespace odgs::runtime
