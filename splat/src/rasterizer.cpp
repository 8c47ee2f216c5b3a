// The rasterizer contract's own code, shared by every backend: option checks, the dilation
// matching rule, gradient buffers, depth normalisation and the backend factory.
// Backends live in splat/src/raster/ (CPU, the CUDA program's host side) and splat/src/cuda/.
#include "odgs/splat/rasterizer.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <mutex>
#include <stdexcept>

#include "odgs/capture/error.h"
#include "raster/raster_device.h"

namespace odgs::splat {

void RenderOptions::check() const {
  if (has_window() && !(window[0] >= 0 && window[1] >= 0 && window[2] > window[0] && window[3] > window[1]))
    throw std::invalid_argument("RenderOptions.window must be {x0, y0, x1, y1} with 0 <= x0 < x1, 0 <= y0 < y1 (or all 0)");
  if (!(near >= 0.0f) || !std::isfinite(near))
    throw std::invalid_argument("RenderOptions.near must be finite and >= 0");
  for (float b : background)
    if (!std::isfinite(b)) throw std::invalid_argument("RenderOptions.background must be finite");
  if (threads < 0) throw std::invalid_argument("RenderOptions.threads must be >= 0");
  if (render_depth_sq && !render_depth) throw std::invalid_argument("RenderOptions.render_depth_sq needs render_depth");
  if (!(max_tile_fraction > 0.0f && max_tile_fraction <= 1.0f))
    throw std::invalid_argument("RenderOptions.max_tile_fraction must be in (0, 1]");
  if (!(dilation >= 0.0f) || !std::isfinite(dilation))
    throw std::invalid_argument("RenderOptions.dilation must be finite and >= 0");
  if (ref_erp_width < 0 || (ref_erp_width > 0 && (!(ref_dilation >= 0.0f) || !std::isfinite(ref_dilation))))
    throw std::invalid_argument("RenderOptions.ref_erp_width must be >= 0 and ref_dilation finite and >= 0");
  if (ref_erp_width > 0 && !(std::isfinite(ref_up_world[0] + ref_up_world[1] + ref_up_world[2]) &&
                             ref_up_world[0] * ref_up_world[0] + ref_up_world[1] * ref_up_world[1] + ref_up_world[2] * ref_up_world[2] > 1e-12))
    throw std::invalid_argument("RenderOptions.ref_up_world must be a finite non-zero vector");
}

double pixels_per_radian(const CameraModel& c) {
  if (c.type() == CameraType::kEquirectangular) return c.width() / (2.0 * 3.14159265358979323846);
  const auto& p = static_cast<const Pinhole&>(c);
  return std::sqrt(p.fx() * p.fy());
}

namespace {

// Backends by name. "cuda" is listed when built (usable only with a device: make_rasterizer
// says why not); "cuda-emulated" is the CUDA backend's program run serially on the CPU
// (tests and diagnosis, never chosen by "auto").
struct Backend {
  const char* name;
  std::unique_ptr<Rasterizer> (*make)();
};
const Backend kCpu{"cpu", &make_cpu_rasterizer};
const Backend kCuda{"cuda", &make_cuda_rasterizer};
const Backend kCudaEmulated{"cuda-emulated", &make_emulated_cuda_rasterizer};

std::vector<Backend> built_backends() {
  std::vector<Backend> b;
  if (raster::cuda_backend_built()) b.push_back(kCuda);
  b.push_back(kCpu);
  b.push_back(kCudaEmulated);
  return b;
}

// "auto": CUDA when built and a device answers (said once on stderr), else the CPU backend.
std::unique_ptr<Rasterizer> make_auto() {
  static std::once_flag said;
  if (raster::cuda_backend_built()) {
    std::string device;
    const std::string why = raster::cuda_unavailable_reason(&device);
    if (why.empty()) {
      std::call_once(said, [&] { std::fprintf(stderr, "[odgs] rasterizer auto: cuda on %s\n", device.c_str()); });
      return make_cuda_rasterizer();
    }
    std::call_once(said, [&] { std::fprintf(stderr, "[odgs] rasterizer auto: cpu (cuda: %s)\n", why.c_str()); });
  }
  return make_cpu_rasterizer();
}

}  // namespace

float matched_dilation(const CameraModel& trained, const CameraModel& render, float base) {
  return matched_dilation(pixels_per_radian(trained), render, base);
}

float matched_dilation(double trained_pixels_per_radian, const CameraModel& render, float base) {
  if (!(trained_pixels_per_radian > 0)) return base;
  const double ratio = pixels_per_radian(render) / trained_pixels_per_radian;
  return static_cast<float>(base * std::max(1.0, ratio * ratio));
}

void GaussianGradients::resize_zero(std::size_t n) {
  mean.assign(3 * n, 0.0f);
  log_scale.assign(3 * n, 0.0f);
  quat.assign(4 * n, 0.0f);
  opacity.assign(n, 0.0f);
  sh.assign(static_cast<std::size_t>(kShFloats) * n, 0.0f);
  mean2d_px.assign(2 * n, 0.0f);
  pose.fill(0.0);
}

std::vector<float>& GaussianGradients::buffer(Param p) {
  switch (p) {
    case Param::kMean: return mean;
    case Param::kLogScale: return log_scale;
    case Param::kQuat: return quat;
    case Param::kOpacity: return opacity;
    case Param::kSh: return sh;
    default: break;
  }
  throw std::out_of_range("GaussianGradients::buffer: bad parameter family");
}

std::vector<float> normalised_depth(const RenderOutput& out, float min_alpha) {
  std::vector<float> d(out.depth.size(), 0.0f);
  for (std::size_t i = 0; i < d.size() && i < out.alpha.size(); ++i)
    if (out.alpha[i] >= min_alpha) d[i] = out.depth[i] / out.alpha[i];
  return d;
}

const char* to_string(DepthStatistic s) { return s == DepthStatistic::kMedian ? "median" : "expected"; }

DepthStatistic parse_depth_statistic(const std::string& text, const std::string& what) {
  if (text == "expected") return DepthStatistic::kExpected;
  if (text == "median") return DepthStatistic::kMedian;
  throw InputError(what + ": '" + text + "' is not a depth statistic (valid: expected, median)");
}

void request_depth(DepthStatistic statistic, RenderOptions* options) {
  options->render_depth = true;
  if (statistic == DepthStatistic::kMedian) options->render_median_depth = true;
}

std::vector<float> view_depth(const RenderOutput& out, DepthStatistic statistic, float min_alpha) {
  const std::size_t npix = static_cast<std::size_t>(out.width) * static_cast<std::size_t>(out.height);
  if (out.alpha.size() != npix) throw std::invalid_argument("view_depth: the render has no alpha image");
  if (statistic == DepthStatistic::kExpected) {
    if (out.depth.size() != npix)
      throw std::invalid_argument("view_depth: expected depth needs RenderOptions::render_depth");
    return normalised_depth(out, min_alpha);
  }
  if (out.median_depth.size() != npix)
    throw std::invalid_argument("view_depth: median depth needs RenderOptions::render_median_depth");
  std::vector<float> d(npix, 0.0f);
  for (std::size_t i = 0; i < npix; ++i)
    if (out.alpha[i] >= min_alpha) d[i] = out.median_depth[i];
  return d;
}

std::string cuda_unavailable_reason(std::string* device) { return raster::cuda_unavailable_reason(device); }

std::vector<std::string> rasterizer_backends() {
  std::vector<std::string> names;
  for (const Backend& b : built_backends()) names.emplace_back(b.name);
  return names;
}

std::unique_ptr<Rasterizer> make_rasterizer(const std::string& name) {
  if (name == "auto") return make_auto();
  if (name == "cuda") {
    try {
      return make_cuda_rasterizer();
    } catch (const std::runtime_error& e) {  // not built, no device: its reason
      throw InputError(std::string("rasterizer backend 'cuda': ") + e.what());
    }
  }
  for (const Backend& b : built_backends())
    if (name == b.name) return b.make();
  std::string valid = "auto";
  for (const Backend& b : built_backends()) valid += std::string(", ") + b.name;
  throw InputError("rasterizer backend '" + name + "' is not available (valid: " + valid + ")");
}

}  // namespace odgs::splat
