#pragma once
// ORB features on an ERP image, lifted to bearings once at extraction.
//
// Two detectors (choose by measurement, see `odgs bench-track`):
//  * kErp:  ORB on the ERP image, padded horizontally with the wrapped image so keypoints
//           near the seam survive ORB's border margin; latitudes beyond max_abs_lat_deg
//           (where ERP stretches > 1/cos) and configured body rows are masked.
//  * kCube: ORB on the 6 cube faces (low distortion), keypoints mapped back to bearings.
#include <opencv2/core.hpp>

#include <cstdint>
#include <string>
#include <vector>

#include "odgs/capture/camera_model.h"
#include "odgs/slam/bearing.h"

namespace odgs::slam {

enum class FeatureDetector { kErp, kCube };
FeatureDetector parse_feature_detector(const std::string& name);  // "erp" | "cube"
const char* to_string(FeatureDetector d);

struct FeatureOptions {
  FeatureDetector detector = FeatureDetector::kErp;
  int max_features = 1500;       // after grid bucketing
  int fast_threshold = 12;       // FAST threshold on the ERP / face images
  int pyramid_levels = 4;
  double scale_factor = 1.2;
  int grid_cell_px = 16;         // bucketing cell (ERP px at 512 wide, scaled with width)
  double max_abs_lat_deg = 70;   // mask near the poles (ERP stretching > 2.9x)
  double mask_top_fraction = 0;     // rows [0, f H) masked (robot body / mount above)
  double mask_bottom_fraction = 0;  // rows [(1-f) H, H) masked (robot body below)
  void check() const;            // throws InputError naming the field
};

struct FrameFeatures {
  int width = 0, height = 0;               // ERP size
  std::vector<cv::Point2f> pixels;         // ERP pixel of each keypoint (continuous, u in [0, W))
  std::vector<int> octaves;
  Bearings bearings;                       // unit, camera frame
  cv::Mat descriptors;                     // N x 32, CV_8U (ORB)
  std::vector<Eigen::Vector3f> rgb;        // colour at the keypoint, [0, 1]
  std::size_t size() const { return bearings.size(); }
};

FrameFeatures extract_features(const cv::Mat& bgr, const Equirectangular& camera, const FeatureOptions& options);

// Hamming distance between two 32-byte ORB descriptors.
int hamming32(const std::uint8_t* a, const std::uint8_t* b);

// Global descriptor matching (seam-free by nature): a[i] -> b[j] pairs passing Lowe's ratio,
// a distance cap and (optionally) a mutual best check. `a_mask` / `b_mask` (empty = all)
// select which keypoints may take part.
struct DescriptorMatch {
  int a = -1, b = -1, distance = 0;
};
std::vector<DescriptorMatch> match_descriptors(const cv::Mat& a, const cv::Mat& b, int max_distance, double ratio,
                                               bool mutual, const std::vector<bool>& a_mask = {},
                                               const std::vector<bool>& b_mask = {});

// Spatial index of a frame's keypoints for search by projection. Windows wrap in u, so
// a point projected at u = 1 finds a keypoint at u = W - 1.
class KeypointGrid {
 public:
  KeypointGrid(const FrameFeatures& features, int cell_px);
  // Keypoints within `radius_px` (wrapped u distance) of (u, v).
  void query(double u, double v, double radius_px, std::vector<int>* out) const;

 private:
  const FrameFeatures* features_;
  int cell_, cols_, rows_;
  std::vector<std::vector<int>> cells_;
};

}  // namespace odgs::slam
