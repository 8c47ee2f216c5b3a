#include "persp_ceiling.h"

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <cmath>
#include <functional>
#include <limits>
#include <map>
#include <memory>

#include "odgs/capture/error.h"
#include "odgs/capture/log_io.h"
#include "odgs/capture/resample.h"
#include "odgs/capture/trajectory_io.h"
#include "odgs/splat/dataset.h"
#include "odgs/splat/metrics.h"

namespace odgs::runtime {

namespace {

// Float RGB (H*W*3) of a CV_32FC3 RGB image.
std::vector<float> mat32_to_rgb(const cv::Mat& rgb) {
  const cv::Mat c = rgb.isContinuous() ? rgb : rgb.clone();
  const float* p = c.ptr<float>(0);
  return std::vector<float>(p, p + static_cast<std::size_t>(c.rows) * c.cols * 3);
}

double mean_or_nan(double sum, std::size_t n) {
  return n > 0 ? sum / static_cast<double>(n) : std::numeric_limits<double>::quiet_NaN();
}

// A view's RGB (H*W*3 in [0, 1]) from the view and its frame (by index in the log).
using ViewRgb = std::function<std::vector<float>(const PerspectiveView& view, std::size_t frame_index, const LogFrame& frame)>;

// The ERP image (CV_32FC3 RGB in [0, 1]) a view is resampled from: its frame's, by index.
using ErpOfFrame = std::function<cv::Mat(std::size_t frame_index, const LogFrame& frame)>;

// Views resampled from their frame's ERP image (each made once).
ViewRgb resampled_from(const ErpOfFrame& erp_of_frame) {
  auto cache = std::make_shared<std::map<std::size_t, cv::Mat>>();
  return [cache, erp_of_frame](const PerspectiveView& pv, std::size_t fi, const LogFrame& f) {
    cv::Mat& erp = (*cache)[fi];
    if (erp.empty()) erp = erp_of_frame(fi, f);
    // A view direction d_v is R_wf^T R_wv d_v in the frame's camera.
    const Eigen::Matrix3d R_frame_view = f.T_wc->rotation().transpose() * pv.T_wc.rotation();
    return mat32_to_rgb(erp_to_camera(erp, pv.camera, R_frame_view));
  };
}

PerspCeiling score_views(const Log360& log, const std::string& log_dir, int hold_out_every, const ViewRgb& view_rgb) {
  const std::string views_txt = log_dir + "/persp/views.txt";
  if (log.views.empty()) throw InputError(views_txt, 0, "the log has no perspective views");
  std::map<std::int64_t, std::size_t> frame_of_id;
  for (std::size_t i = 0; i < log.frames.size(); ++i) frame_of_id[log.frames[i].frame_id] = i;
  PerspCeiling out;
  double sum_psnr = 0.0, sum_ssim = 0.0, sum_held = 0.0, sum_trained = 0.0;
  for (const PerspectiveView& pv : log.views) {
    const auto it = frame_of_id.find(pv.frame_id);
    if (it == frame_of_id.end())
      throw InputError(views_txt, 0, "view " + pv.name + " names frame " + std::to_string(pv.frame_id) +
                                         ", which is not a frame of the log");
    const std::size_t fi = it->second;
    const LogFrame& f = log.frames[fi];
    const Pose& T_wf = *f.T_wc;
    const std::vector<float> resampled = view_rgb(pv, fi, f);
    const std::vector<float> truth =
        splat::bgr8_to_rgb(read_image_checked(pv.image_path, pv.camera.width(), pv.camera.height()));
  PerspCeilingView v;
    v.name = pv.name;
    v.frame = f.name;
    v.frame_held_out = splat::is_held_out(fi, hold_out_every);
    v.psnr = splat::psnr(resampled.data(), truth.data(), pv.camera.width(), pv.camera.height());
    v.ssim = splat::ssim_metric(resampled.data(), truth.data(), pv.camera.width(), pv.camera.height());
    v.centre_offset_m = (pv.T_wc.t - T_wf.t).norm();
    v.pixels_per_degree_ratio = pv.camera.fx() * (M_PI / 180.0) / (log.width / 360.0);
    sum_psnr += v.psnr;
    sum_ssim += v.ssim;
    (v.frame_held_out ? sum_held : sum_trained) += v.psnr;
    ++(v.frame_held_out ? out.held_out : out.trained);
    out.views.push_back(std::move(v));
  }
  out.mean_psnr = sum_psnr / static_cast<double>(out.views.size());
  out.mean_ssim = sum_ssim / static_cast<double>(out.views.size());
  out.mean_psnr_held_out = mean_or_nan(sum_held, out.held_out);
  out.mean_psnr_trained = mean_or_nan(sum_trained, out.trained);
  return out;
}

Log360 read_posed_log(const std::string& log_dir) {
  LogReadOptions ro;
  ro.require_poses = true;
  return read_log(log_dir, ro);
}

// The log's frames that have views, and their views, moved onto the trajectory (MapPoses).
void place_on_trajectory(Log360* log, const MapPoses& mp) {
  if (mp.tum.empty()) return;
  mp.check();
  const std::vector<StampedPose> traj = read_tum(mp.tum);
  std::map<std::int64_t, LogFrame*> frame_of_id;
  for (LogFrame& f : log->frames) frame_of_id[f.frame_id] = &f;
  std::map<std::int64_t, Pose> gt_of_id;  // before any frame moves
  for (const LogFrame& f : log->frames) gt_of_id[f.frame_id] = *f.T_wc;
  std::map<std::int64_t, Pose> on_map;
  for (PerspectiveView& pv : log->views) {
    const auto it = frame_of_id.find(pv.frame_id);
    if (it == frame_of_id.end()) continue;  // score_views names the view
    const LogFrame& f = *it->second;
    const StampedPose* p = nearest_pose(traj, f.timestamp, mp.max_dt);
    if (!p)
      throw InputError(mp.tum, 0, "no pose within " + std::to_string(mp.max_dt) + " s of frame " + f.name +
                                      " (t = " + std::to_string(f.timestamp) + "), which view " + pv.name + " needs");
    Pose rel = gt_of_id[pv.frame_id].inverse() * pv.T_wc;  // the view in its frame's camera, metres
    rel.t /= mp.scale;
    pv.T_wc = p->T_wc * rel;
    on_map[pv.frame_id] = p->T_wc;
  }
  for (const auto& [id, T] : on_map) frame_of_id[id]->T_wc = T;
}

}  // namespace

void MapPoses::check() const {
  if (!(max_dt > 0) || !std::isfinite(max_dt)) throw InputError("--max-dt must be a finite number > 0");
  if (!(scale > 0) || !std::isfinite(scale)) throw InputError("--scale must be a finite number > 0 (metres per map unit)");
}

PerspCeiling erp_resampling_ceiling(const std::string& log_dir, int hold_out_every) {
  const Log360 log = read_posed_log(log_dir);
  return score_views(log, log_dir, hold_out_every, resampled_from([&](std::size_t, const LogFrame& f) {
    cv::Mat erp;  // in float, so the resampling adds no 8-bit rounding
    read_image_checked(f.image_path, log.width, log.height).convertTo(erp, CV_32FC3, 1.0 / 255.0);
    cv::cvtColor(erp, erp, cv::COLOR_BGR2RGB);
    return erp;
  }));
}

PerspCeiling map_erp_resampling(const std::string& log_dir, int hold_out_every, const splat::GaussianModel& model,
                                splat::Rasterizer& rasterizer, int erp_width, int threads, int* width_used,
                                const MapPoses& poses) {
  if (erp_width < 0 || erp_width % 2 != 0) throw InputError("--erp-width must be an even number (0: the frames' width)");
  Log360 log = read_posed_log(log_dir);
  place_on_trajectory(&log, poses);
  const int width = erp_width > 0 ? erp_width : log.width;
  if (width_used) *width_used = width;
  const Equirectangular trained(log.width, log.height), render_camera(width, width / 2);
  splat::RenderOptions ro;
  ro.threads = threads;
  ro.dilation = splat::matched_dilation(trained, render_camera);
  splat::RenderOutput out;
  return score_views(log, log_dir, hold_out_every, resampled_from([&](std::size_t, const LogFrame& f) {
    rasterizer.forward(model, render_camera, *f.T_wc, ro, &out);
    return splat::rgb_to_mat32(out.rgb.data(), out.width, out.height);
  }));
}

PerspCeiling map_view_renders(const std::string& log_dir, int hold_out_every, const splat::GaussianModel& model,
                              splat::Rasterizer& rasterizer, const ViewRenderOptions& options,
                              const MapPoses& poses) {
  ViewRenderOptions o = options;
  o.depth = false;
  Log360 log = read_posed_log(log_dir);
  place_on_trajectory(&log, poses);
  return score_views(log, log_dir, hold_out_every, [&](const PerspectiveView& pv, std::size_t, const LogFrame&) {
    return splat::bgr8_to_rgb(render_view(rasterizer, model, pv.camera, pv.T_wc, o).bgr);
  });
}

}  // namespace odgs::runtime
