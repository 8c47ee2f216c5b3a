#include "map_depth_eval.h"

#include <opencv2/imgproc.hpp>

#include <chrono>
#include <filesystem>
#include <cmath>
#include <cstdio>

#include "odgs/capture/error.h"
#include "odgs/capture/log_io.h"
#include "odgs/capture/trajectory_io.h"
#include "odgs/splat/rasterizer.h"
#include "view_render.h"

namespace odgs::runtime {

void MapDepthEvalOptions::check() const {
  if (every < 0) throw InputError("odgs eval depth", 0, "--every must be >= 0");
  if (!(max_dt > 0)) throw InputError("odgs eval depth", 0, "--max-dt must be > 0");
  if (!(scale > 0) || !std::isfinite(scale)) throw InputError("odgs eval depth", 0, "--scale must be finite and > 0");
  if (!(min_alpha > 0 && min_alpha <= 1)) throw InputError("odgs eval depth", 0, "--min-alpha must be in (0, 1]");
  if (!(error_image_max > 0) || !std::isfinite(error_image_max))
    throw InputError("odgs eval depth", 0, "--error-max must be finite and > 0");
}

cv::Mat depth_error_image(const std::vector<float>& range, const cv::Mat& gt, double scale, double max_error) {
  CV_Assert(gt.type() == CV_32FC1 && range.size() == gt.total());
  cv::Mat level(gt.size(), CV_8UC1, cv::Scalar(0));
  for (int y = 0; y < gt.rows; ++y)
    for (int x = 0; x < gt.cols; ++x) {
      const float g = gt.at<float>(y, x), r = range[static_cast<std::size_t>(y) * gt.cols + x];
      if (g > 0 && r > 0)
        level.at<std::uint8_t>(y, x) =
            cv::saturate_cast<std::uint8_t>(127.5 + 127.5 * (scale * r - g) / g / max_error);
    }
  cv::Mat bgr;
  cv::applyColorMap(level, bgr, cv::COLORMAP_JET);
  for (int y = 0; y < gt.rows; ++y)
    for (int x = 0; x < gt.cols; ++x) {
      const float g = gt.at<float>(y, x), r = range[static_cast<std::size_t>(y) * gt.cols + x];
      if (!(g > 0)) bgr.at<cv::Vec3b>(y, x) = cv::Vec3b(0, 0, 0);
      else if (!(r > 0)) bgr.at<cv::Vec3b>(y, x) = cv::Vec3b(128, 128, 128);
    }
  return bgr;
}

splat::DepthErrorReports evaluate_map_depth(const splat::GaussianModel& model, const std::string& log_dir,
                                           const MapDepthEvalOptions& o) {
  o.check();
  if (model.empty()) throw InputError("odgs eval depth", 0, "the map has no Gaussians");
  const Log360 log = read_log(log_dir);
  const std::vector<StampedPose> traj = o.poses_tum.empty() ? std::vector<StampedPose>() : read_tum(o.poses_tum);
  auto raster = splat::make_rasterizer("auto");
  splat::RenderOptions ro;
  ro.threads = o.threads;
  splat::request_depth(splat::DepthStatistic::kMedian, &ro);  // both statistics
  splat::DepthErrorAccumulators acc(o.min_alpha);
  std::size_t frames = 0;
  if (!o.error_image_dir.empty()) std::filesystem::create_directories(o.error_image_dir);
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
    acc.add(out, f.depth, o.scale, lf.name);
    if (!o.error_image_dir.empty()) {
      const cv::Mat img =
          depth_error_image(splat::view_depth(out, splat::kNavigationDepth, o.min_alpha), f.depth, o.scale, o.error_image_max);
      const std::string stem = std::filesystem::path(lf.name).stem().string();
      write_file_atomic((std::filesystem::path(o.error_image_dir) / (stem + ".depth_error.png")).string(), encode_png(img));
    }
    ++frames;
    if (o.progress) std::fprintf(stderr, "[eval depth] frame %s (%zu)\n", lf.name.c_str(), frames);
  }
  if (frames == 0) throw InputError(log_dir, 0, "no frame selected (--every " + std::to_string(o.every) + ")");
  return acc.report();
}

std::optional<splat::DepthErrorReports> held_out_depth(const splat::GaussianModel& model, const std::string& log_dir,
                                                       int every, const std::string& poses_tum, int threads) {
  if (every <= 0 || model.empty()) return std::nullopt;
  const Log360 log = read_log(log_dir);
  for (std::size_t i = 0; i < log.frames.size(); i += static_cast<std::size_t>(every))
    if (log.frames[i].depth_path.empty()) return std::nullopt;
  MapDepthEvalOptions o;
  o.every = every;
  o.poses_tum = poses_tum;
  o.threads = threads;
  o.progress = false;
  return evaluate_map_depth(model, log_dir, o);
}

}  // namespace odgs::runtime
