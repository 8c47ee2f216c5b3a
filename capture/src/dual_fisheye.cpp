#include "odgs/capture/dual_fisheye.h"

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <opencv2/imgproc.hpp>

#include "odgs/capture/conventions.h"
#include "odgs/capture/error.h"

namespace odgs {

namespace {

constexpr double kDeg = kPi<double> / 180.0;

template <typename T>
T required(const YAML::Node& node, const std::string& key, const std::string& file, const std::string& where) {
  const YAML::Node v = node[key];
  if (!v) throw InputError(file, 0, where + ": missing field '" + key + "'");
  try {
    return v.as<T>();
  } catch (const YAML::Exception&) {
    throw InputError(file, v.Mark().line + 1, where + ": field '" + key + "' has the wrong type");
  }
}

template <typename T>
std::vector<T> required_list(const YAML::Node& node, const std::string& key, std::size_t n, const std::string& file,
                             const std::string& where) {
  const auto v = required<std::vector<T>>(node, key, file, where);
  if (v.size() != n)
    throw InputError(file, node[key].Mark().line + 1, where + ": '" + key + "' needs " + std::to_string(n) + " numbers");
  return v;
}

}  // namespace

void DualFisheyeRig::check() const {
  const std::string what = name.empty() ? std::string("dual-fisheye rig") : name;
  if (image_width <= 0 || image_height <= 0) throw InputError(what, 0, "image size must be > 0");
  if (!(blend_band_deg >= 0) || blend_band_deg > 60) throw InputError(what, 0, "blend_band_deg must be in [0, 60]");
  for (const auto& m : lenses) {
    if (!m.lens) throw InputError(what, 0, "lens '" + m.name + "' has no model");
    const cv::Rect all(0, 0, image_width, image_height);
    if ((m.region & all) != m.region || m.region.area() == 0)
      throw InputError(what, 0, "lens '" + m.name + "': region lies outside the image");
    const Eigen::Matrix3d should_be_i = m.R_rig_lens.transpose() * m.R_rig_lens;
    if ((should_be_i - Eigen::Matrix3d::Identity()).norm() > 1e-6 || m.R_rig_lens.determinant() < 0)
      throw InputError(what, 0, "lens '" + m.name + "': R_rig_lens is not a rotation");
  }
}

DualFisheyeRig load_dual_fisheye_rig(const std::string& path) {
  if (!std::filesystem::is_regular_file(path)) throw InputError(path, 0, "calibration file does not exist");
  YAML::Node root;
  try {
    root = YAML::LoadFile(path);
  } catch (const YAML::Exception& e) {
    throw InputError(path, e.mark.line + 1, std::string("YAML syntax: ") + e.msg);
  }
  DualFisheyeRig rig;
  rig.name = root["name"] ? root["name"].as<std::string>() : std::filesystem::path(path).stem().string();
  rig.image_width = required<int>(root, "image_width", path, "rig");
  rig.image_height = required<int>(root, "image_height", path, "rig");
  rig.blend_band_deg = root["blend_band_deg"] ? required<double>(root, "blend_band_deg", path, "rig") : 10.0;
  const YAML::Node lenses = root["lenses"];
  if (!lenses || !lenses.IsSequence() || lenses.size() != 2)
    throw InputError(path, 0, "rig: 'lenses' must be a list of exactly 2 lenses");
  for (std::size_t i = 0; i < 2; ++i) {
    const YAML::Node l = lenses[i];
    FisheyeLensMount& m = rig.lenses[i];
    const std::string where = "lenses[" + std::to_string(i) + "]";
    m.name = l["name"] ? l["name"].as<std::string>() : where;
    const std::string model = required<std::string>(l, "model", path, where);
    const double fx = required<double>(l, "fx", path, where), fy = required<double>(l, "fy", path, where);
    const double cx = required<double>(l, "cx", path, where), cy = required<double>(l, "cy", path, where);
    const double half_fov = 0.5 * required<double>(l, "fov_deg", path, where) * kDeg;
    try {
      if (model == "kannala_brandt") {
        const auto k = required_list<double>(l, "k", 4, path, where);
        m.lens = std::make_shared<KannalaBrandt>(fx, fy, cx, cy, Eigen::Vector4d(k[0], k[1], k[2], k[3]), half_fov);
      } else if (model == "double_sphere") {
        m.lens = std::make_shared<DoubleSphere>(fx, fy, cx, cy, required<double>(l, "xi", path, where),
                                                required<double>(l, "alpha", path, where), half_fov);
      } else {
        throw InputError(path, l["model"].Mark().line + 1,
                         where + ": model '" + model + "' is unknown (kannala_brandt | double_sphere)");
      }
    } catch (const InputError& e) {
      if (std::string(e.what()).rfind(path, 0) == 0) throw;
      throw InputError(path, l.Mark().line + 1, where + ": " + e.what());
    }
    const auto region = required_list<int>(l, "region", 4, path, where);
    m.region = cv::Rect(region[0], region[1], region[2], region[3]);
    const auto R = required_list<double>(l, "R_rig_lens", 9, path, where);
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) m.R_rig_lens(r, c) = R[3 * r + c];
  }
  try {
    rig.check();
  } catch (const InputError& e) {
    throw InputError(path, 0, e.what());
  }
  return rig;
}

DualFisheyeStitcher::DualFisheyeStitcher(DualFisheyeRig rig, int erp_width) : rig_(std::move(rig)) {
  rig_.check();
  if (erp_width <= 0) {
    // Match the lens resolution at the seam (90 degrees off-axis).
    Eigen::Vector2d a, b;
    const auto& lens = *rig_.lenses[0].lens;
    const double t = 89.5 * kDeg, dt = 1.0 * kDeg;
    lens.project(Eigen::Vector3d(std::sin(t), 0, std::cos(t)), &a);
    lens.project(Eigen::Vector3d(std::sin(t + dt), 0, std::cos(t + dt)), &b);
    const double px_per_rad = (b - a).norm() / dt;
    erp_width = 2 * static_cast<int>(std::lround(kPi<double> * px_per_rad));
  }
  if (erp_width < 4 || erp_width % 2 != 0) throw InputError(rig_.name, 0, "ERP width must be even and >= 4");
  erp_width_ = erp_width;
  const int W = erp_width_, H = erp_width_ / 2;
  camera_ = std::make_shared<Equirectangular>(W, H);
  std::array<cv::Mat, 2> mx, my;
  for (int i = 0; i < 2; ++i) {
    mx[i].create(H, W, CV_32F);
    my[i].create(H, W, CV_32F);
  }
  weight0_.create(H, W, CV_32F);
  weight1_.create(H, W, CV_32F);
  const double half_band = 0.5 * rig_.blend_band_deg * kDeg;
  for (int v = 0; v < H; ++v) {
    for (int u = 0; u < W; ++u) {
      double lon, lat, x, y, z;
      erp_pixel_to_lonlat(u + 0.5, v + 0.5, W, H, &lon, &lat);
      lonlat_to_bearing(lon, lat, &x, &y, &z);
      const Eigen::Vector3d d(x, y, z);
      bool valid[2];
      double theta[2];
      for (int i = 0; i < 2; ++i) {
        const FisheyeLensMount& m = rig_.lenses[i];
        const Eigen::Vector3d dl = m.R_rig_lens.transpose() * d;
        theta[i] = std::acos(std::clamp(dl.z(), -1.0, 1.0));
        Eigen::Vector2d px;
        // cv::remap indexes pixel centres at integers: subtract the +0.5 convention.
        valid[i] = m.lens->project(dl, &px) && px.x() >= m.region.x + 0.5 && px.y() >= m.region.y + 0.5 &&
                   px.x() <= m.region.x + m.region.width - 0.5 && px.y() <= m.region.y + m.region.height - 0.5;
        mx[i].at<float>(v, u) = valid[i] ? static_cast<float>(px.x() - 0.5) : -10.f;
        my[i].at<float>(v, u) = valid[i] ? static_cast<float>(px.y() - 0.5) : -10.f;
      }
      // Feather inside the band: weight by how much closer to lens 0's axis the ray is.
      double w0;
      if (!valid[0] || !valid[1]) {
        w0 = valid[0] ? 1.0 : 0.0;
      } else if (half_band <= 0) {
        w0 = theta[0] <= theta[1] ? 1.0 : 0.0;
      } else {
        const double s = std::clamp((0.5 * (theta[1] - theta[0]) + half_band) / (2 * half_band), 0.0, 1.0);
        w0 = s * s * (3 - 2 * s);  // smoothstep
      }
      weight0_.at<float>(v, u) = static_cast<float>(w0);
      weight1_.at<float>(v, u) = valid[1] ? static_cast<float>(1.0 - w0) : 0.f;
    }
  }
  for (int i = 0; i < 2; ++i) cv::convertMaps(mx[i], my[i], map1_[i], map2_[i], CV_16SC2);
}

cv::Mat DualFisheyeStitcher::stitch(const cv::Mat& dual) const {
  if (dual.cols != rig_.image_width || dual.rows != rig_.image_height || dual.type() != CV_8UC3)
    throw InputError(rig_.name, 0,
                     "dual-fisheye frame is " + std::to_string(dual.cols) + "x" + std::to_string(dual.rows) +
                         ", calibration expects " + std::to_string(rig_.image_width) + "x" +
                         std::to_string(rig_.image_height) + " BGR");
  cv::Mat a, b, out;
  cv::remap(dual, a, map1_[0], map2_[0], cv::INTER_LINEAR, cv::BORDER_CONSTANT);
  cv::remap(dual, b, map1_[1], map2_[1], cv::INTER_LINEAR, cv::BORDER_CONSTANT);
  cv::blendLinear(a, b, weight0_, weight1_, out);
  return out;
}

Frame DualFisheyeStitcher::stitch(const Frame& dual) const {
  Frame f = dual;
  f.image = stitch(dual.image);
  f.camera = camera_;
  f.depth.release();
  return f;
}

cv::Mat render_dual_fisheye(const DualFisheyeRig& rig, const cv::Mat& erp) {
  rig.check();
  const int W = erp.cols, H = erp.rows;
  cv::Mat mx(rig.image_height, rig.image_width, CV_32F, cv::Scalar(-10.f));
  cv::Mat my(rig.image_height, rig.image_width, CV_32F, cv::Scalar(-10.f));
  for (const FisheyeLensMount& m : rig.lenses) {
    for (int y = m.region.y; y < m.region.y + m.region.height; ++y) {
      for (int x = m.region.x; x < m.region.x + m.region.width; ++x) {
        Eigen::Vector3d b;
        if (!m.lens->unproject(Eigen::Vector2d(x + 0.5, y + 0.5), &b)) continue;
        const Eigen::Vector3d d = m.R_rig_lens * b;
        double lon, lat, u, v;
        bearing_to_lonlat(d.x(), d.y(), d.z(), &lon, &lat);
        lonlat_to_erp_pixel(lon, lat, W, H, &u, &v);
        mx.at<float>(y, x) = static_cast<float>(u - 0.5);
        my.at<float>(y, x) = static_cast<float>(v - 0.5);
      }
    }
  }
  // Pad one column on each side so bilinear lookups wrap across the ERP seam.
  cv::Mat padded;
  cv::copyMakeBorder(erp, padded, 0, 0, 1, 1, cv::BORDER_WRAP);
  mx += 1.0f;
  cv::Mat out;
  cv::remap(padded, out, mx, my, cv::INTER_LINEAR, cv::BORDER_REPLICATE);
  // Pixels no lens sees stay black.
  cv::Mat outside = mx < 0;
  out.setTo(cv::Scalar::all(0), outside);
  return out;
}

namespace {

class StitchingSource final : public FrameSource {
 public:
  StitchingSource(std::unique_ptr<FrameSource> inner, std::shared_ptr<const DualFisheyeStitcher> s)
      : inner_(std::move(inner)), stitcher_(std::move(s)) {}
  std::optional<Frame> next() override {
    std::optional<Frame> f = inner_->next();
    if (!f) return f;
    return stitcher_->stitch(*f);
  }
  SourceStats stats() const override { return inner_->stats(); }
  std::string describe() const override {
    return inner_->describe() + ", stitched with " + stitcher_->rig().name + " to " +
           std::to_string(stitcher_->erp_width()) + "x" + std::to_string(stitcher_->erp_height()) + " ERP";
  }
  void stop() override { inner_->stop(); }

 private:
  std::unique_ptr<FrameSource> inner_;
  std::shared_ptr<const DualFisheyeStitcher> stitcher_;
};

}  // namespace

std::unique_ptr<FrameSource> make_stitching_source(std::unique_ptr<FrameSource> dual,
                                                   std::shared_ptr<const DualFisheyeStitcher> stitcher) {
  return std::make_unique<StitchingSource>(std::move(dual), std::move(stitcher));
}

}  // namespace odgs
