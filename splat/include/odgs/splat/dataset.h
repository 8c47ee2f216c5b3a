#pragma once
// Training data for the trainer: posed images from a 360VO-style log (optionally with a
// TUM trajectory overriding gt.txt) or a nerfstudio transforms.json (PINHOLE / OPENCV
// without distortion, EQUIRECTANGULAR; OpenGL camera axes converted to OpenCV), split
// into training and held-out frames, plus the log's perspective test views. In cubemap
// mode every training ERP frame becomes its six 90-degree cube faces (3DGS(P6) baseline).
#include <opencv2/core.hpp>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "odgs/capture/camera_model.h"
#include "odgs/capture/frame.h"
#include "odgs/capture/pose.h"
#include "odgs/splat/exposure.h"

namespace odgs::splat {

enum class CameraMode { kErp, kCubemap };
CameraMode parse_camera_mode(const std::string& name);  // "erp" | "cubemap", throws InputError
const char* to_string(CameraMode mode);

struct DatasetOptions {
  int hold_out_every = 8;            // every Nth frame (index % N == N - 1 ... see below) is held out; 0 = none
  CameraMode camera_mode = CameraMode::kErp;
  int cubemap_face_size = 0;         // 0 = ERP width / 4 (same angular resolution at the face centres)
  std::string trajectory;            // TUM file overriding gt.txt ("" = gt.txt)
  double trajectory_max_dt = 0.005;  // seconds; a frame without a TUM pose this close is an error
  QuatOrder quat_order = QuatOrder::kXYZW;
  // Integer image reduction of the training and held-out frames (area averaging, intrinsics
  // scaled; nerfstudio's / OpenSplat's downscale factor). 1 = full size. Frame sizes must be
  // divisible by it. The log's perspective views keep their own size.
  int downscale = 1;
  void check() const;
};

// One posed image. rgb is float RGB [0, 1], H*W*3 row-major.
struct View {
  std::string name;                           // output file name (the input image's file name)
  std::shared_ptr<const CameraModel> camera;
  Pose T_wc;
  std::vector<float> rgb;
  int frame = -1;                             // index of the source frame in the data set (persp/: of its ERP frame)
  int face = -1;                              // cube face (CubeFace) or -1
  Eigen::Matrix3d R_frame_cam = Eigen::Matrix3d::Identity();  // camera axes in the source frame's camera
  // Sparse range samples in this view's camera frame (the front end's points a keyframe
  // observes; empty for most views): the depth term of the loss (LossOptions::depth_weight).
  std::vector<Eigen::Vector3f> depth_points;
  // The view's camera response (exposure.h): its image = exposure(render of the map). The
  // trainer fits and evaluates through it; identity unless exposures are optimised
  // (TrainerOptions::exposure, MapperOptions::optimise_exposure).
  Exposure exposure;
  // Its latest fit against the map (absolute: the image's gain over the render, before the
  // gauge); absent until fitted. exposure = exposure_fit relative to the views' mean fit.
  std::optional<Exposure> exposure_fit;
  int width() const { return camera->width(); }
  int height() const { return camera->height(); }
  bool is_erp() const { return camera->type() == CameraType::kEquirectangular; }
};

struct Dataset {
  std::string source;          // directory or transforms.json path
  std::string kind;            // "360vo" | "transforms.json"
  int width = 0, height = 0;   // size of the source frames
  bool erp = true;             // the source frames are ERP
  CameraMode mode = CameraMode::kErp;
  int face_size = 0;           // cubemap mode only
  std::vector<View> train;     // what the trainer fits (frames, or cube faces of the frames)
  std::vector<View> test;      // held-out source frames (never trained on)
  std::vector<View> persp;     // persp/views.txt of a log
  std::string init_ply;        // transforms.json ply_file_path (resolved), or ""
  std::size_t num_frames = 0;  // source frames
};

// Frame index i is held out when hold_out_every > 0 and i % hold_out_every == 0
// (3DGS's llffhold convention: frames 0, 8, 16 ...).
bool is_held_out(std::size_t index, int hold_out_every);

// Reads a data set: a log directory, a transforms.json file, or a directory holding one
// (and no gt.txt).
// Throws InputError naming the file and field (missing poses, bad sizes, unsupported model).
Dataset load_dataset(const std::string& path, const DatasetOptions& options);

// 1.1 x the largest distance of a camera centre from the mean centre (3DGS / NeRF++).
float camera_extent(const std::vector<View>& views);
// How far the scene is: the median over the views that carry range samples
// (View::depth_points) of the median range of each view's samples; 0 when none has any.
// Unlike camera_extent it does not shrink to nothing for a camera turning on the spot, and
// it is in the map's own units, whatever scale a monocular front end picked.
float scene_depth(const std::vector<View>& views);
// Bounding box of the camera centres.
Eigen::AlignedBox3f camera_bounds(const std::vector<View>& views);

// A training / evaluation view from a capture Frame (any FrameSource: 360VO, EuRoC, ERP
// video, live) and a pose: the frame's camera and image (BGR8 -> float RGB), its name.
// Throws InputError when the frame has no camera, an empty image or a size that differs
// from its camera, or the pose is not finite.
View view_from_frame(const Frame& frame, const Pose& T_wc);

std::vector<float> bgr8_to_rgb(const cv::Mat& bgr);
cv::Mat rgb_to_bgr8(const float* rgb, int width, int height);
cv::Mat rgb_to_mat32(const float* rgb, int width, int height);  // CV_32FC3, RGB order

}  // namespace odgs::splat
