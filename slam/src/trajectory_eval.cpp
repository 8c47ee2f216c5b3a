#include "odgs/slam/trajectory_eval.h"

#include <Eigen/SVD>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <unistd.h>

#include "odgs/capture/error.h"
#include "odgs/capture/log_io.h"

namespace odgs::slam {

void EvalOptions::check() const {
  if (!(max_time_diff_s >= 0)) throw InputError("EvalOptions", 0, "max_time_diff_s must be >= 0");
  if (rpe_delta < 1) throw InputError("EvalOptions", 0, "rpe_delta must be >= 1");
}

Sim3 umeyama_sim3(const std::vector<Eigen::Vector3d>& src, const std::vector<Eigen::Vector3d>& dst, bool with_scale) {
  if (src.size() != dst.size()) throw InputError("umeyama_sim3", 0, "point sets differ in size");
  if (src.size() < 2) throw InputError("umeyama_sim3", 0, "need at least 2 associated poses");
  const double n = static_cast<double>(src.size());
  Eigen::Vector3d ms = Eigen::Vector3d::Zero(), md = Eigen::Vector3d::Zero();
  for (std::size_t i = 0; i < src.size(); ++i) {
    ms += src[i];
    md += dst[i];
  }
  ms /= n;
  md /= n;
  Eigen::Matrix3d S = Eigen::Matrix3d::Zero();
  double var_src = 0;
  for (std::size_t i = 0; i < src.size(); ++i) {
    S += (dst[i] - md) * (src[i] - ms).transpose();
    var_src += (src[i] - ms).squaredNorm();
  }
  S /= n;
  var_src /= n;
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(S, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d D = Eigen::Matrix3d::Identity();
  if (svd.matrixU().determinant() * svd.matrixV().determinant() < 0) D(2, 2) = -1;
  Sim3 out;
  out.R = svd.matrixU() * D * svd.matrixV().transpose();
  out.scale = with_scale && var_src > 0 ? (svd.singularValues().asDiagonal() * D).trace() / var_src : 1.0;
  out.t = md - out.scale * out.R * ms;
  return out;
}

TrajectoryErrors evaluate_trajectory(const std::vector<StampedPose>& est, const std::vector<StampedPose>& gt,
                                     const EvalOptions& options) {
  options.check();
  TrajectoryErrors e;
  e.num_estimated = static_cast<int>(est.size());
  e.num_ground_truth = static_cast<int>(gt.size());
  for (std::size_t i = 1; i < gt.size(); ++i) e.path_length_m += (gt[i].T_wc.t - gt[i - 1].T_wc.t).norm();
  // Associate each ground-truth pose with the nearest estimate in time (both sorted).
  std::vector<std::pair<std::size_t, std::size_t>> pairs;  // (est, gt)
  std::size_t j = 0;
  for (std::size_t g = 0; g < gt.size(); ++g) {
    while (j + 1 < est.size() && std::abs(est[j + 1].timestamp - gt[g].timestamp) <= std::abs(est[j].timestamp - gt[g].timestamp))
      ++j;
    if (!est.empty() && std::abs(est[j].timestamp - gt[g].timestamp) <= options.max_time_diff_s) {
      if (pairs.empty() || pairs.back().first != j) pairs.emplace_back(j, g);
    }
  }
  if (est.empty()) throw InputError("evaluate_trajectory", 0, "the estimated trajectory has no poses");
  if (gt.empty()) throw InputError("evaluate_trajectory", 0, "the ground truth has no poses");
  e.num_associated = static_cast<int>(pairs.size());
  e.fraction_with_pose = gt.empty() ? 0 : static_cast<double>(pairs.size()) / gt.size();
  if (pairs.size() < 3) throw InputError("evaluate_trajectory", 0,
                                         "only " + std::to_string(pairs.size()) +
                                             " poses associate by timestamp (need >= 3); check the time bases");
  std::vector<Eigen::Vector3d> src, dst;
  for (const auto& [a, g] : pairs) {
    src.push_back(est[a].T_wc.t);
    dst.push_back(gt[g].T_wc.t);
  }
  e.alignment = umeyama_sim3(src, dst, options.with_scale);
  std::vector<double> err;
  double sq = 0;
  for (std::size_t i = 0; i < src.size(); ++i) {
    const double d = (e.alignment * src[i] - dst[i]).norm();
    err.push_back(d);
    sq += d * d;
    e.ate_mean_m += d;
  }
  e.ate_rmse_m = std::sqrt(sq / err.size());
  e.ate_mean_m /= err.size();
  e.ate_max_m = *std::max_element(err.begin(), err.end());
  std::vector<double> sorted = err;
  std::nth_element(sorted.begin(), sorted.begin() + sorted.size() / 2, sorted.end());
  e.ate_median_m = sorted[sorted.size() / 2];
  e.ate_rmse_percent = e.path_length_m > 0 ? 100.0 * e.ate_rmse_m / e.path_length_m : 0;
  // RPE between associated poses rpe_delta apart, estimate scaled by the alignment.
  double st = 0, sr = 0;
  int nr = 0;
  const Eigen::Quaterniond qa(e.alignment.R);
  for (std::size_t i = 0; i + options.rpe_delta < pairs.size(); ++i) {
    const auto [a0, g0] = pairs[i];
    const auto [a1, g1] = pairs[i + options.rpe_delta];
    Pose e0 = est[a0].T_wc, e1 = est[a1].T_wc;
    e0 = Pose(qa * e0.q, e.alignment * e0.t);
    e1 = Pose(qa * e1.q, e.alignment * e1.t);
    const Pose de = e0.inverse() * e1, dg = gt[g0].T_wc.inverse() * gt[g1].T_wc;
    const Pose diff = dg.inverse() * de;
    st += diff.t.squaredNorm();
    const double r = rotation_angle(de.q, dg.q) * 180.0 / 3.14159265358979323846;
    sr += r * r;
    ++nr;
  }
  e.rpe_pairs = nr;
  if (nr > 0) {
    e.rpe_trans_rmse_m = std::sqrt(st / nr);
    e.rpe_rot_rmse_deg = std::sqrt(sr / nr);
  }
  return e;
}

std::vector<StampedPose> read_trajectory_any(const std::string& path) { return read_trajectory(path); }


}  // namespace odgs::slam
