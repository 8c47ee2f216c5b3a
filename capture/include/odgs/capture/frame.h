#pragma once
// What a sensor (or a log) delivers: one image with its time, order and camera model.
#include <opencv2/core.hpp>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>

#include "odgs/capture/camera_model.h"
#include "odgs/capture/pose.h"

namespace odgs {

struct Frame {
  cv::Mat image;                                // CV_8UC3, BGR (as OpenCV decodes)
  double timestamp = 0.0;                       // seconds; capture time (monotonic for live)
  std::int64_t sequence = 0;                    // frame id / driver sequence number
  std::shared_ptr<const CameraModel> camera;    // model of `image`
  std::string name;                             // file name in a log ("000012.png"), or ""
  std::optional<Pose> ground_truth;             // T_wc from the log, when known
  cv::Mat depth;                                // CV_32F ray range in metres (0 = none), optional
  bool gap_before = false;                      // the source lost frames or reconnected before this
};

}  // namespace odgs
