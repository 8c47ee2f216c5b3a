#include "odgs/splat/pose_refine.h"

#include <opencv2/imgproc.hpp>

#include <cmath>

#include "odgs/capture/error.h"
#include "odgs/splat/dataset.h"

namespace odgs::splat {

Pose retract_pose(const Pose& T_wc, const std::array<double, 6>& xi) {
  const Eigen::Vector3d rho(xi[0], xi[1], xi[2]), phi(xi[3], xi[4], xi[5]);
  const double angle = phi.norm();
  const Eigen::Quaterniond dq =
      angle > 0 ? Eigen::Quaterniond(Eigen::AngleAxisd(angle, phi / angle)) : Eigen::Quaterniond::Identity();
  return T_wc * Pose(dq, rho);
}

void PoseRefineOptions::check() const {
  if (iterations < 0) throw InputError("pose refinement: iterations must be >= 0");
  if (!(lr_rotation >= 0) || !(lr_translation >= 0) || !(length_scale > 0))
    throw InputError("pose refinement: lr_rotation, lr_translation must be >= 0 and length_scale > 0");
  if (downscale < 1 || downscale > 16) throw InputError("pose refinement: downscale must be in [1, 16]");
  loss.check();
}

std::array<double, 6> PoseAdam::step(const std::array<double, 6>& g, double lr_translation, double lr_rotation) {
  constexpr double b1 = 0.9, b2 = 0.999, eps = 1e-12;
  ++t;
  const double c1 = 1.0 - std::pow(b1, t), c2 = 1.0 - std::pow(b2, t);
  std::array<double, 6> xi{};
  for (int k = 0; k < 6; ++k) {
    if (!std::isfinite(g[k])) continue;  // a non-finite gradient never reaches a pose
    m[k] = b1 * m[k] + (1 - b1) * g[k];
    v[k] = b2 * v[k] + (1 - b2) * g[k] * g[k];
    const double lr = k < 3 ? lr_translation : lr_rotation;
    xi[k] = -lr * (m[k] / c1) / (std::sqrt(v[k] / c2) + eps);
  }
  return xi;
}

namespace {

// The camera and target at 1/factor of the size (pixel centres at +0.5 scale exactly).
std::shared_ptr<CameraModel> reduced_camera(const CameraModel& camera, int factor) {
  const int w = camera.width() / factor, h = camera.height() / factor;
  if (camera.type() == CameraType::kEquirectangular) return std::make_shared<Equirectangular>(w, h);
  const auto* p = dynamic_cast<const Pinhole*>(&camera);
  if (!p) throw InputError("pose refinement: camera model '" + camera.describe() + "' is not supported");
  const double s = 1.0 / factor;
  return std::make_shared<Pinhole>(p->fx() * s, p->fy() * s, p->cx() * s, p->cy() * s, w, h);
}

std::vector<float> reduced_image(const std::vector<float>& rgb, int w, int h, int factor) {
  if (factor == 1) return rgb;
  cv::Mat src(h, w, CV_32FC3, const_cast<float*>(rgb.data())), dst;
  cv::resize(src, dst, cv::Size(w / factor, h / factor), 0, 0, cv::INTER_AREA);
  const float* p = dst.ptr<float>(0);
  return std::vector<float>(p, p + static_cast<std::size_t>(dst.rows) * dst.cols * 3);
}

}  // namespace

Pose refine_pose(Rasterizer& rasterizer, const GaussianModel& model, const RenderOptions& render,
                 const CameraModel& camera, const std::vector<float>& rgb, const Pose& T_init,
                 const PoseRefineOptions& options, PoseRefineResult* result) {
  options.check();
  PoseRefineResult res;
  if (result) *result = res;
  if (model.empty() || options.iterations == 0) return T_init;
  int factor = options.downscale;
  while (factor > 1 && (camera.width() % factor != 0 || camera.height() % factor != 0)) --factor;
  const auto cam = factor > 1 ? reduced_camera(camera, factor) : nullptr;
  const CameraModel& c = cam ? *cam : camera;
  const std::vector<float> target = reduced_image(rgb, camera.width(), camera.height(), factor);
  const int W = c.width(), H = c.height();
  RenderOptions ro = render;
  ro.render_depth = false;
  ro.ref_erp_width = 0;
  RenderOutput out;
  GaussianGradients grads;
  std::vector<float> dL(static_cast<std::size_t>(W) * H * 3);
  PoseAdam adam;
  Pose T = T_init, best = T_init;
  double best_loss = 0;
  for (int it = 0; it <= options.iterations; ++it) {
    rasterizer.forward(model, c, T, ro, &out);
    const double loss = photometric_loss(out.rgb.data(), target.data(), W, H, nullptr, options.loss, dL.data()).loss;
    if (it == 0) res.initial_loss = best_loss = loss;
    if (loss < best_loss) best_loss = loss, best = T;
    if (it == options.iterations) break;  // the last render only scores the last step
    ImageGradients ig;
    ig.dL_drgb = dL.data();
    rasterizer.backward(model, ig, &grads);
    T = retract_pose(T, adam.step(grads.pose, options.lr_translation * options.length_scale, options.lr_rotation));
    ++res.iterations;
  }
  res.final_loss = best_loss;
  res.accepted = best_loss < res.initial_loss;
  if (res.accepted && factor > 1) {
    // Judge the result where it is used: at full resolution (a reduced image hides the
    // sub-pixel misalignment the refinement is for).
    auto full_loss = [&](const Pose& T) {
      rasterizer.forward(model, camera, T, ro, &out);
      return photometric_loss(out.rgb.data(), rgb.data(), camera.width(), camera.height(), nullptr, options.loss, nullptr).loss;
    };
    const double l0 = full_loss(T_init), l1 = full_loss(best);
    res.accepted = l1 < l0;
    res.initial_loss = l0, res.final_loss = l1;
  }
  res.rotation_change_deg = rotation_angle(best.q, T_init.q) * 180.0 / M_PI;
  res.translation_change = (best.t - T_init.t).norm();
  if (result) *result = res;
  return res.accepted ? best : T_init;
}

}  // namespace odgs::splat
