#include <Eigen/SVD>
#include <random>

#include "odgs/capture/conventions.h"
#include "odgs/capture/error.h"
#include "odgs/slam/geometry.h"

namespace odgs::slam {
namespace {

// R minimising sum |a_i - R b_i|^2 (Kabsch).
Eigen::Matrix3d kabsch(const Bearings& a, const Bearings& b, const std::vector<int>& idx) {
  Eigen::Matrix3d H = Eigen::Matrix3d::Zero();
  for (int i : idx) H += b[i] * a[i].transpose();
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(H, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d D = Eigen::Matrix3d::Identity();
  if ((svd.matrixV() * svd.matrixU().transpose()).determinant() < 0) D(2, 2) = -1;
  return svd.matrixV() * D * svd.matrixU().transpose();
}

std::vector<int> inliers_of(const Bearings& a, const Bearings& b, const Eigen::Matrix3d& R, double cos_thr) {
  std::vector<int> in;
  for (std::size_t i = 0; i < a.size(); ++i)
    if (a[i].dot(R * b[i]) >= cos_thr) in.push_back(static_cast<int>(i));
  return in;
}

}  // namespace

PoseEstimate estimate_rotation(const Bearings& f1, const Bearings& f2, const RansacOptions& options) {
  options.check();
  if (f1.size() != f2.size()) throw InputError("estimate_rotation", 0, "f1 and f2 differ in size");
  PoseEstimate est;
  if (f1.size() < 2) return est;
  Bearings a(f1.size()), b(f2.size());
  for (std::size_t i = 0; i < f1.size(); ++i) {
    a[i] = f1[i].normalized();
    b[i] = f2[i].normalized();
  }
  const double cos_thr = std::cos(options.max_error_deg * kPi<double> / 180.0);
  std::mt19937 rng(options.random_seed ? std::random_device{}() : 12345u);
  std::uniform_int_distribution<int> pick(0, static_cast<int>(a.size()) - 1);
  std::vector<int> best;
  Eigen::Matrix3d best_R = Eigen::Matrix3d::Identity();
  int needed = options.max_iterations;
  for (int it = 0; it < std::min(needed, options.max_iterations); ++it) {
    const int i = pick(rng), j = pick(rng);
    if (i == j || std::abs(a[i].dot(a[j])) > 0.999) continue;
    const Eigen::Matrix3d R = kabsch(a, b, {i, j});
    std::vector<int> in = inliers_of(a, b, R, cos_thr);
    if (in.size() > best.size()) {
      best = std::move(in);
      best_R = R;
      const double w = static_cast<double>(best.size()) / a.size();
      const double p_fail = std::max(1e-12, 1.0 - w * w);
      needed = static_cast<int>(std::ceil(std::log(1.0 - options.probability) / std::log(p_fail)));
    }
    est.iterations = it + 1;
  }
  if (best.size() < 2) return est;
  if (options.refine) {
    for (int k = 0; k < 2; ++k) {
      best_R = kabsch(a, b, best);
      best = inliers_of(a, b, best_R, cos_thr);
      if (best.size() < 2) return est;
    }
  }
  est.pose = Pose(Eigen::Quaterniond(best_R), Eigen::Vector3d::Zero());
  est.inliers = best;
  est.success = static_cast<int>(best.size()) >= options.min_inliers;
  return est;
}

}  // namespace odgs::slam
