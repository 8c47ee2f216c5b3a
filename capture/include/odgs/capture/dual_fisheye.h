#pragma once
// Dual-fisheye rig (two lenses back to back, side by side or stacked in one frame) and its
// stitcher to an equirectangular (ERP) frame.
//
// Calibration YAML (config/cameras/*.yaml; example: theta_s_dual_fisheye.yaml):
//   image_width, image_height       size of the dual-fisheye frame
//   blend_band_deg                  width of the feathered seam band
//   lenses: (exactly 2)
//     - name, model: kannala_brandt | double_sphere
//       fx fy cx cy                 pixels, in full-frame coordinates (+0.5 centre convention)
//       k: [k1, k2, k3, k4]         kannala_brandt;  xi, alpha: double_sphere
//       fov_deg                     full field of view (200 -> rays up to 100 deg off-axis)
//       region: [x, y, w, h]        the lens's part of the frame (pixels outside are ignored)
//       R_rig_lens: [9 numbers]     row-major rotation, p_rig = R p_lens (OpenCV axes)
// The rig frame is the ERP camera frame: lens 0 normally looks along +z.
#include <Eigen/Core>
#include <array>
#include <memory>
#include <opencv2/core.hpp>
#include <string>

#include "odgs/capture/fisheye.h"
#include "odgs/capture/frame.h"
#include "odgs/capture/frame_source.h"

namespace odgs {

struct FisheyeLensMount {
  std::string name;
  std::shared_ptr<const FisheyeLens> lens;
  Eigen::Matrix3d R_rig_lens = Eigen::Matrix3d::Identity();
  cv::Rect region;
};

struct DualFisheyeRig {
  std::string name;
  int image_width = 0;
  int image_height = 0;
  double blend_band_deg = 10.0;
  std::array<FisheyeLensMount, 2> lenses;
  void check() const;  // throws InputError
};

// Throws InputError naming the file and the field.
DualFisheyeRig load_dual_fisheye_rig(const std::string& yaml_path);

class DualFisheyeStitcher {
 public:
  // Precomputes, for every ERP pixel, where each lens sees it and the blend weight.
  // erp_width = 2 * erp_height; 0 picks the width that keeps the lens resolution at the seam.
  explicit DualFisheyeStitcher(DualFisheyeRig rig, int erp_width = 0);
  // Dual-fisheye BGR image (rig size) -> ERP BGR image.
  cv::Mat stitch(const cv::Mat& dual) const;
  // Same, keeping timestamp / sequence / gap flags; camera becomes the ERP model.
  Frame stitch(const Frame& dual) const;
  int erp_width() const { return erp_width_; }
  int erp_height() const { return erp_width_ / 2; }
  const DualFisheyeRig& rig() const { return rig_; }
  // CV_32F weight of lens 0 per ERP pixel (lens 1 gets 1 - w where it sees the pixel).
  const cv::Mat& lens0_weight() const { return weight0_; }

 private:
  DualFisheyeRig rig_;
  int erp_width_ = 0;
  std::array<cv::Mat, 2> map1_, map2_;  // cv::remap tables (fixed-point after convertMaps)
  cv::Mat weight0_, weight1_;
  std::shared_ptr<const CameraModel> camera_;
};

// The inverse model: renders the dual-fisheye frame a rig would see of a scene given as an
// ERP image (rig frame). Test fixture generator; pixels outside both lenses are black.
cv::Mat render_dual_fisheye(const DualFisheyeRig& rig, const cv::Mat& erp);

// Wraps a source of dual-fisheye frames so it yields stitched ERP frames.
std::unique_ptr<FrameSource> make_stitching_source(std::unique_ptr<FrameSource> dual,
                                                   std::shared_ptr<const DualFisheyeStitcher> stitcher);

}  // namespace odgs
