#pragma once
// Resampling between camera models with bilinear interpolation. ERP sampling wraps
// across the longitude seam and reflects over the poles, so there is no border.
#include <opencv2/core.hpp>
#include <array>

#include "odgs/capture/camera_model.h"

namespace odgs {

// Bilinear sample of an ERP image (any channel count of CV_8U or CV_32F) at the
// continuous pixel (u, v); writes image.channels() floats.
void sample_erp_bilinear(const cv::Mat& erp, double u, double v, float* out);
// The same with Keys' cubic convolution (a = -0.5, Catmull-Rom) over 4 x 4 taps, the same seam
// wrap and pole reflection; values may overshoot the taps' range.
void sample_erp_bicubic(const cv::Mat& erp, double u, double v, float* out);

// Renders the view of `target` whose axes are R_src_target in the source ERP camera
// frame (target direction d_t maps to source direction R_src_target * d_t).
cv::Mat erp_to_camera(const cv::Mat& erp, const CameraModel& target,
                      const Eigen::Matrix3d& R_src_target);

// The six cube faces of an ERP image (order of CubeFace), each size x size.
std::array<cv::Mat, kNumCubeFaces> erp_to_cubemap(const cv::Mat& erp, int face_size);

// Stitches six faces (as produced by erp_to_cubemap) back into a width x width/2 ERP image.
// Bilinear; taps past a face border come from the neighbouring face (no seams at cube edges).
cv::Mat cubemap_to_erp(const std::array<cv::Mat, kNumCubeFaces>& faces, int width);

// Bearing -> (face, continuous pixel on that face) for faces of `size` pixels.
CubeFace cube_face_of(const Eigen::Vector3d& direction, int size, Eigen::Vector2d* pixel);

}  // namespace odgs
