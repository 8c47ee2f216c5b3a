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

NodeResult MappingNode::Impl::finish(FrameSource& source, const StopToken& stop, bool interrupted) {
  NodeReport rep;
  const fs::path out(opt.out_dir);
  fs::create_directories(out);
  // 1. Refinement (skipped after a stop request: save what there is, quickly).
  const auto t_refine = std::chrono::steady_clock::now();
  if (!interrupted && mapper->num_views() > 0 && !mapper->model().empty()) {
    if (opt.refine_seconds > 0) {
      const int est = 100000;
      int done = 0;
      while (seconds_since(t_refine) < opt.refine_seconds && !stop.stop_requested()) {
        // The schedule's length is unknown for a time budget: decay over the estimated total.
        const double per_it = done > 0 ? seconds_since(t_refine) / done : 0.1;
        const int total = std::max(done + 1, static_cast<int>(opt.refine_seconds / std::max(1e-3, per_it)));
        mapper->refine(10, done, std::min(total, est));
        done += 10;
        publish_map(false);
      }
      rep.refine_iterations = done;
    } else {
      // In chunks, so that a stop request (Ctrl-C, SIGTERM) ends it early.
      int done = 0;
      while (done < opt.refine_iterations && !stop.stop_requested() && !mapper->model().empty()) {
        const int n = std::min(50, opt.refine_iterations - done);
        mapper->refine(n, done, opt.refine_iterations);
        done += n;
        publish_map(false);
      }
      rep.refine_iterations = done;
    }
  }
  rep.refine_seconds = seconds_since(t_refine);
  interrupted = interrupted || stop.stop_requested();
  // The map and a checkpoint first: an evaluation that fails must not lose them.
  if (!mapper->model().empty()) mapper->trainer().save((out / "map.ply").string());
  publish_map(true, /*final=*/true);
  if (mapper->num_views() > 0) save_checkpoint();

  // 2. Final poses: training views (front end x photometric correction), held-out frames
  //    refined against the map, the rest at their front-end pose.
  const auto t_pose = std::chrono::steady_clock::now();
  std::map<std::int64_t, Pose> frontend, final_pose;
  if (tracker) {
    for (const auto& p : tracker->trajectory()) {
      const auto it = index_of_timestamp.find(p.timestamp);
      if (it != index_of_timestamp.end() && p.T_wc.is_finite()) frontend[it->second] = p.T_wc;
    }
  } else {
    for (const auto& f : frames)
      if (f.ground_truth) frontend[f.index] = *f.ground_truth;
  }
  final_pose = frontend;
  for (std::size_t i = 0; i < mapper->num_views(); ++i) final_pose[mapper->view_state(i).frame_index] = mapper->view_pose(i);
  std::vector<splat::View> test;
  std::vector<const Frame*> test_frames;
  std::vector<Pose> test_frontend;
  for (const auto& [frame, index] : held_out) {
    const auto it = frontend.find(index);
    if (it == frontend.end()) continue;  // never posed: counted in the report
    splat::PoseRefineResult pr;
    if (stop.stop_requested()) interrupted = true;
    const Pose refined = (tracker && !mapper->model().empty() && !interrupted)
                             ? mapper->refine_pose(*frame.camera, splat::bgr8_to_rgb(frame.image), it->second,
                                                   opt.pose_refine, &pr)
                             : it->second;
    rep.held_out_refined += pr.accepted;
    final_pose[index] = refined;
    test.push_back(splat::view_from_frame(frame, refined));
    test_frames.push_back(&frame);
    test_frontend.push_back(it->second);
  }
  rep.pose_refine_seconds = seconds_since(t_pose);

  // 3. Trajectories and their accuracy.
  std::vector<StampedPose> traj, traj_frontend, gt;
  for (const auto& f : frames) {
    if (final_pose.count(f.index)) traj.push_back({f.timestamp, final_pose[f.index]});
    if (frontend.count(f.index)) traj_frontend.push_back({f.timestamp, frontend[f.index]});
    if (f.ground_truth) gt.push_back({f.timestamp, *f.ground_truth});
  }
  rep.frames_posed = traj.size();
  if (!traj.empty()) write_tum((out / "trajectory.tum").string(), traj);
  double align_scale = 1.0;  // map units -> metres (from the gt alignment, else the metric scale)
  if (gt.size() >= 3 && traj.size() >= 3 && traj_frontend.size() >= 3) {
    try {
      slam::EvalOptions eo;
      rep.ate = slam::evaluate_trajectory(traj, gt, eo);
      rep.ate_frontend = slam::evaluate_trajectory(traj_frontend, gt, eo);
      rep.has_ate = true;
      align_scale = rep.ate->alignment.scale;
    } catch (const std::exception& e) {
      std::fprintf(stderr, "[node] no trajectory accuracy: %s\n", e.what());
    }
  }

  // 4. Evaluation: held-out frames at their final poses (and at the front end's, to show
  //    what refinement did), the log's perspective views, the map's depth.
  const auto t_eval = std::chrono::steady_clock::now();
  splat::Trainer& tr = mapper->trainer();
  if (!tr.model().empty() && !test.empty()) {
    if (opt.write_images) fs::create_directories(out / "test");
    const splat::EvalSink sink = [&](const splat::View& v, const std::vector<float>& rgb) {
      if (opt.write_images) write_png(out / "test" / png_name(v.name), rgb, v.width(), v.height());
    };
    rep.test = tr.evaluate(test, splat::CameraMode::kErp, 0, sink);
    std::vector<splat::View> at_frontend = test;
    for (std::size_t i = 0; i < at_frontend.size(); ++i) at_frontend[i].T_wc = test_frontend[i];
    rep.test_frontend = tr.evaluate(at_frontend, splat::CameraMode::kErp, 0);
    splat::DepthErrorAccumulators depth;
    for (std::size_t i = 0; i < test.size(); ++i) {
      const Frame& f = *test_frames[i];
      if (f.depth.empty()) continue;
      splat::RenderOptions ro = tr.options().render;
      splat::request_depth(splat::DepthStatistic::kMedian, &ro);
      splat::RenderOutput r;
      tr.rasterizer().forward(tr.model(), *f.camera, test[i].T_wc, ro, &r);
      depth.add(r, f.depth, align_scale, test[i].name);
    }
    if (depth.frames() > 0) rep.depth = depth.report();
  }
  if (!tr.model().empty() && !opt.log_dir.empty()) try {
    const Log360 log = read_log(opt.log_dir);
    std::map<std::string, std::int64_t> index_of_name;
    for (const auto& f : frames) index_of_name[f.name] = f.index;
    std::vector<splat::View> persp;
    for (const PerspectiveView& pv : log.views) {
      const LogFrame* lf = nullptr;
      for (const auto& f : log.frames)
        if (f.frame_id == pv.frame_id) lf = &f;
      if (!lf || !lf->T_wc || !index_of_name.count(lf->name) || !final_pose.count(index_of_name[lf->name])) continue;
      Pose rel = lf->T_wc->inverse() * pv.T_wc;  // the view in its ERP frame's camera (metres)
      rel.t /= align_scale;
      splat::View v;
      v.name = pv.name;
      v.camera = std::make_shared<Pinhole>(pv.camera);
      v.T_wc = final_pose[index_of_name[lf->name]] * rel;
      v.rgb = splat::bgr8_to_rgb(read_image_checked(pv.image_path, pv.camera.width(), pv.camera.height()));
      persp.push_back(std::move(v));
    }
    if (opt.write_images && !persp.empty()) fs::create_directories(out / "test_persp");
    const splat::EvalSink sink = [&](const splat::View& v, const std::vector<float>& rgb) {
      if (opt.write_images) write_png(out / "test_persp" / png_name(v.name), rgb, v.width(), v.height());
    };
    rep.persp = tr.evaluate(persp, splat::CameraMode::kErp, 0, sink);
  } catch (const InputError& e) {
    std::fprintf(stderr, "[node] perspective views not evaluated: %s\n", e.what());
  }
  rep.eval_seconds = seconds_since(t_eval);

  // 5. The map, the keyframes, a last checkpoint, the report.
  const auto t_save = std::chrono::steady_clock::now();
  fs::create_directories(out / "keyframes");
  std::vector<StampedPose> kf_poses;
  for (std::size_t i = 0; i < mapper->num_views(); ++i) {
    const splat::MapperViewState& s = mapper->view_state(i);
    if (!s.keyframe) continue;
    kf_poses.push_back({s.timestamp, mapper->view_pose(i)});
    const splat::View& v = tr.views()[i];
    write_png(out / "keyframes" / png_name(v.name), v.rgb, v.width(), v.height());
  }
  if (!kf_poses.empty()) write_tum((out / "keyframes" / "keyframes.tum").string(), kf_poses);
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
