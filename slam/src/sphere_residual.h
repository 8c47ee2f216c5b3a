#pragma once
// Ceres cost functor: tangent-plane residual on the unit sphere, in equatorial pixels.
#include <ceres/ceres.h>

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace odgs::slam {

// Parameters: q_cw (Eigen order x y z w, 4), t_cw (3), X_w (3). Residual: 2.
// The predicted direction X_c / |X_c| is projected on two axes orthogonal to the observed
// bearing. For small errors this equals the angle (times pixels_per_radian).
struct SphereTangentResidual {
  SphereTangentResidual(const Eigen::Vector3d& bearing, double pixels_per_radian) : scale_(pixels_per_radian) {
    const Eigen::Vector3d f = bearing.normalized();
    // Any orthonormal tangent basis works; pick the axis least aligned with f.
    const Eigen::Vector3d helper = std::abs(f.x()) < 0.9 ? Eigen::Vector3d::UnitX() : Eigen::Vector3d::UnitY();
    e1_ = f.cross(helper).normalized();
    e2_ = f.cross(e1_);
  }

  template <typename T>
  bool operator()(const T* q_cw, const T* t_cw, const T* X_w, T* residual) const {
    const Eigen::Map<const Eigen::Quaternion<T>> q(q_cw);
    const Eigen::Map<const Eigen::Matrix<T, 3, 1>> t(t_cw);
    const Eigen::Map<const Eigen::Matrix<T, 3, 1>> X(X_w);
    const Eigen::Matrix<T, 3, 1> Xc = q * X + t;
    const T n = Xc.norm();
    if (!(n > T(1e-12))) return false;
    residual[0] = T(scale_) * e1_.cast<T>().dot(Xc) / n;
    residual[1] = T(scale_) * e2_.cast<T>().dot(Xc) / n;
    return true;
  }

  static ceres::CostFunction* create(const Eigen::Vector3d& bearing, double pixels_per_radian) {
    return new ceres::AutoDiffCostFunction<SphereTangentResidual, 2, 4, 3, 3>(
        new SphereTangentResidual(bearing, pixels_per_radian));
  }

 private:
  double scale_;
  Eigen::Vector3d e1_, e2_;
};

// Pose-only variant: the world point is a constant of the functor (7-dimensional jets
// instead of 10, for per-frame pose refinement).
struct SphereTangentPoseResidual {
  SphereTangentPoseResidual(const Eigen::Vector3d& bearing, const Eigen::Vector3d& X_w, double pixels_per_radian)
      : residual_(bearing, pixels_per_radian), X_w_(X_w) {}

  template <typename T>
  bool operator()(const T* q_cw, const T* t_cw, T* residual) const {
    const Eigen::Matrix<T, 3, 1> X = X_w_.cast<T>();
    return residual_(q_cw, t_cw, X.data(), residual);
  }

  static ceres::CostFunction* create(const Eigen::Vector3d& bearing, const Eigen::Vector3d& X_w,
                                     double pixels_per_radian) {
    return new ceres::AutoDiffCostFunction<SphereTangentPoseResidual, 2, 4, 3>(
        new SphereTangentPoseResidual(bearing, X_w, pixels_per_radian));
  }

 private:
  SphereTangentResidual residual_;
  Eigen::Vector3d X_w_;
};

}  // namespace odgs::slam
