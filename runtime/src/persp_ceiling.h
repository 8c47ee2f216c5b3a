#pragma once
// What a log's perspective views score when rendered from its own ERP frames: every persp/
// view is resampled (bilinear, erp_to_camera) from the ERP frame it was taken with (same
// centre, its rotation relative to the frame's) and compared with the view's image. It is the
// perspective PSNR / SSIM of a map that reproduces each ERP frame exactly and adds nothing:
// a 90-degree pinhole view has more pixels per degree at its centre than the ERP frame, so a
// map beats it only with detail it gathers across frames (what a few Gaussians cannot hold).
#include <cstddef>
#include <string>
#include <vector>

#include "odgs/splat/gaussian_model.h"
#include "odgs/splat/rasterizer.h"
#include "view_render.h"

namespace odgs::runtime {

struct PerspCeilingView {
  std::string name;            // persp/ file name
  std::string frame;           // the ERP frame it was resampled from
  bool frame_held_out = false;  // that frame is a held-out one (hold_out_every)
  double psnr = 0.0, ssim = 0.0;
  double centre_offset_m = 0.0;  // |view centre - frame centre| (0 in a 360VO log)
  double pixels_per_degree_ratio = 0.0;  // the view's pixels per degree at its centre over the ERP frame's
};

struct PerspCeiling {
  std::vector<PerspCeilingView> views;
  double mean_psnr = 0.0, mean_ssim = 0.0;                    // over all views
  double mean_psnr_held_out = 0.0, mean_psnr_trained = 0.0;   // split by their frame (NaN when none)
  std::size_t held_out = 0, trained = 0;
};

// Reads the log (images/, gt.txt, persp/views.txt) and resamples every view. Throws InputError
// naming persp/views.txt when the log has no perspective view or a view's frame id is not a
// frame of the log, and naming the image when one cannot be read.
PerspCeiling erp_resampling_ceiling(const std::string& log_dir, int hold_out_every);

// Where a map's frames are (map_erp_resampling, map_view_renders): the log's gt.txt, or a TUM
// trajectory in the map's frame (a mapping node's trajectory.tum; the pose nearest each view's
// frame's timestamp within max_dt), with the view's offset from its frame (metres) divided
// by `scale` (metres per map unit, as `odgs eval depth --scale`; 0 offset in a 360VO log).
struct MapPoses {
  std::string tum;      // "" = gt.txt
  double max_dt = 0.005;
  double scale = 1.0;
  void check() const;   // throws InputError naming the flag
};

// The same views resampled from a map's ERP renders instead of the frames: the map rendered
// in its own projection (the one it was trained with) as an ERP image erp_width x erp_width / 2
// (0: the log's frame size) at each view's frame pose (gt.txt), low-pass filter matched to the
// frame size (matched_dilation), then resampled like the frames. Against the map's pinhole
// renders it tells what the pinhole projection of the Gaussians costs from what the map holds.
// `threads`: the CPU rasterizer's (0 = all cores); `width_used` (optional) gets the ERP width.
PerspCeiling map_erp_resampling(const std::string& log_dir, int hold_out_every, const splat::GaussianModel& model,
                                splat::Rasterizer& rasterizer, int erp_width, int threads = 0,
                                int* width_used = nullptr, const MapPoses& poses = {});

// The views as `odgs render` and the render service make them (render_view at each view's
// own pose and camera, 8-bit colour as they return it): the pinhole projection of the
// Gaussians, or with options.via_erp > 0 the view through an ERP render (view_render.h).
PerspCeiling map_view_renders(const std::string& log_dir, int hold_out_every, const splat::GaussianModel& model,
                              splat::Rasterizer& rasterizer, const ViewRenderOptions& options,
                              const MapPoses& poses = {});

}  // namespace odgs::runtime
