#pragma once
// libcamera cameras (CSI sensors with fisheye lenses, e.g. a Raspberry Pi 4 dual-fisheye rig)
// as a FrameSource. Compiled in only when pkg-config finds libcamera (ODGS_HAVE_LIBCAMERA);
// otherwise the constructor throws InputError saying so. The 0.x API breaks between
// releases, so nothing of libcamera appears in this header (written against 0.0.3).
//
// Flow: CameraManager -> acquire -> generateConfiguration({VideoRecording}) -> set format and
// size -> validate() (Adjusted is read back and reported; a changed pixel format is an
// error) -> configure -> FrameBufferAllocator + one Request per buffer -> start. Completion
// runs on libcamera's thread: copy the plane bytes (dmabufs mmapped once), requeue the
// request at once (reuse(ReuseBuffers)), hand a RawFrame to the keep-latest mailbox.
// Timestamps are FrameMetadata::timestamp (CLOCK_MONOTONIC, ns); drops come from sequence
// gaps. Decoding happens in next(), on the consumer's thread.
#include <memory>
#include <string>
#include <vector>

#include "odgs/capture/camera_model.h"
#include "odgs/capture/frame_source.h"

namespace odgs {

struct LibcameraOptions {
  std::string camera_id;              // "" = the first camera libcamera lists
  std::string pixel_format = "MJPG";  // MJPG | YUYV | RG24 (libcamera RGB888 = BGR bytes)
  int width = 1280;
  int height = 720;
  int buffers = 4;
  int decode_scale = 1;               // 1, 2, 4, 8 (MJPEG)
  std::shared_ptr<const CameraModel> camera;  // model of the decoded image; default ERP when W == 2H
  void check() const;
};

// True when odgs was built with libcamera.
bool libcamera_available();
// Camera ids libcamera sees (empty when none, or when built without libcamera).
std::vector<std::string> list_libcamera_cameras();

class LibcameraSource final : public FrameSource {
 public:
  explicit LibcameraSource(LibcameraOptions options);  // throws InputError
  ~LibcameraSource() override;
  std::optional<Frame> next() override;
  SourceStats stats() const override;
  std::string describe() const override;
  void stop() override;

  struct Impl;

 private:
  std::unique_ptr<Impl> impl_;
};

}  // namespace odgs
