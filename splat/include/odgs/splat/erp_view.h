#pragma once
// Pinhole views of a map through an ERP render at the view's pose ("via ERP"). A map fitted
// to ERP frames is fitted under ODGS's tangent-plane approximation on the sphere; its pinhole
// projection (the EWA Jacobian of x/z) smears Gaussians beside the camera across the view,
// which the spherical projection does not (README, "Perspective views through the ERP
// projection": +2.1..2.5 dB on budgeted maps). The ERP image has `scale` x the view's pixels
// per radian (its longer focal length), so the bilinear resampling into the view loses little.
#include <array>

#include "odgs/capture/camera_model.h"
#include "odgs/capture/pose.h"
#include "odgs/splat/gaussian_model.h"
#include "odgs/splat/rasterizer.h"

namespace odgs::splat {

// Largest accepted scale: beyond it the ERP image outgrows any use (a 1000 px focal length at
// scale 8 is already a 50k x 25k image).
constexpr float kMaxViaErpScale = 8.0f;

// The ERP camera with `scale` x the pinhole's pixels per radian: height ceil(pi scale f),
// f = max(fx, fy), width twice that. Throws odgs::InputError for a scale outside
// (0, kMaxViaErpScale] or an image over kMaxImageSide.
Equirectangular via_erp_camera(const Pinhole& view, double scale);

// The pixels of `erp` (same centre and axes as `view`) that the view's bilinear resampling
// reads, {x0, y0, x1, y1} for RenderOptions::window: the ERP pixel box of the view's border
// rays (longitude and latitude of a pinhole view take their extremes on its border) plus three
// pixels; the whole width when it comes within three pixels of a pole row or the seam (where the
// sampler reflects or wraps). A 90-degree view sees about an eighth of the sphere.
std::array<int, 4> erp_window_of_view(const Equirectangular& erp, const Pinhole& view);

// An ERP render resampled into a pinhole view with the same centre and axes: rgb bicubic
// (clamped to [0, 1]), alpha and the blend-weighted depth sums (depth, depth_sq) bilinear (sums over the same
// Gaussians' weights, so depth / alpha stays their weighted mean), median depth from the
// nearest ERP pixel (a first-surface depth must not be blended across an edge). Range
// depths are unchanged by the resampling (same ray). Per-Gaussian buffers stay empty; stats
// are the ERP render's.
RenderOutput erp_render_to_pinhole(const RenderOutput& erp, const Pinhole& view);

// forward() of `model` through via_erp_camera(view, scale) at T_wc with `options`, only in
// erp_window_of_view, resampled into `view`. options.dilation is the filter in the pixels the
// model was fitted at (GaussianModel::fitted_pixels_per_radian; unknown: the view's), matched
// to the ERP's finer pixels here (matched_dilation).
void render_pinhole_via_erp(Rasterizer& rasterizer, const GaussianModel& model, const Pinhole& view, const Pose& T_wc,
                            double scale, const RenderOptions& options, RenderOutput* out);

}  // namespace odgs::splat
