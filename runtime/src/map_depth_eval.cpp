#include "map_depth_eval.h"

#include <chrono>
#include <cmath>
#include <cstdio>

#include "odgs/capture/error.h"
#include "odgs/capture/log_io.h"
#include "odgs/capture/trajectory_io.h"
#include "odgs/splat/rasterizer.h"

namespace odgs::runtime {

void MapDepthEvalOptions::check() const {
  if (every < 0) throw InputError("odgs eval depth", 0, "--every must be >= 0");
  if (!(max_dt > 0)) throw InputError("odgs eval depth", 0, "--max-dt must be > 0");
  if (!(scale > 0) || !std::isfinite(scale)) throw InputError("odgs eval depth", 0, "--scale must be finite and > 0");
  if (!(min_alpha > 0 && min_alpha <= 1)) throw InputError("odgs eval depth", 0, "--min-alpha must be in (0, 1]");
}

splat::DepthErrorReport evaluate_map_depth(const splat::GaussianModel& model, const std::string& log_dir,
                                           const MapDepthEvalOptions& o) {
  o.check();
  if (model.empty()) throw InputError("odgs eval depth", 0, "the map has no Gaussians");
  const Log360 log = read_log(log_dir);
  const std::vector<StampedPose> traj = o.poses_tum.empty() ? std::vector<StampedPose>() : read_tum(o.poses_tum);
  auto raster = splat::make_rasterizer("auto");
  splat::RenderOptions ro;
  ro.threads = o.threads;
  ro.render_depth = true;
  splat::DepthErrorAccumulator acc(o.min_alpha);
  std::size_t frames = 0;
  for (std::size_t i = 0; i < log.frames.size(); ++i) {
    if (o.every > 0 && i % static_cast<std::size_t>(o.every) != 0) continue;
    const LogFrame& lf = log.frames[i];
    if (lf.depth_path.empty()) throw InputError(log_dir, 0, "frame " + lf.name + " has no depth/ image");
    Pose T_wc;
    if (o.poses_tum.empty()) {
      if (!lf.T_wc) throw InputError(log_dir + "/gt.txt", 0, "no ground-truth pose for frame " + lf.name);
      T_wc = *lf.T_wc;
    } else {
      const StampedPose* p = nearest_pose(traj, lf.timestamp, o.max_dt);
      if (!p)
        throw InputError(o.poses_tum, 0, "no pose within " + std::to_string(o.max_dt) + " s of frame " + lf.name +
                                             " (t = " + std::to_string(lf.timestamp) + ")");
      T_wc = p->T_wc;
    }
    const Frame f = log.load_frame(i, true);
    splat::RenderOutput out;
    raster->forward(model, *log.camera(), T_wc, ro, &out);
    acc.add(out, f.depth, o.scale);
    ++frames;
    if (o.progress) std::fprintf(stderr, "[eval depth] frame %s (%zu)\n", lf.name.c_str(), frames);
  }
  if (frames == 0) throw InputError(log_dir, 0, "no frame selected (--every " + std::to_string(o.every) + ")");
  return acc.report();
}

}  // namespace odgs::runtime
