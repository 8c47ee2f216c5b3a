// Multi-threaded ray casting of ERP and pinhole images. Each pixel depends only on its
// own rays, so the output is identical for any thread count.
#include <algorithm>
#include <atomic>
#include <cmath>
#include <stdexcept>
#include <thread>
#include <vector>

#include "odgs/capture/conventions.h"
#include "odgs/synth/synth.h"

namespace odgs::synth {
namespace {

int resolve_threads(int threads, int rows) {
  if (threads <= 0) threads = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  return std::max(1, std::min(threads, rows));
}

// Runs row(j) for j in [0, rows) on `threads` workers pulling rows from a counter.
template <typename RowFn>
void parallel_rows(int rows, int threads, const RowFn& row) {
  threads = resolve_threads(threads, rows);
  if (threads == 1) {
    for (int j = 0; j < rows; ++j) row(j);
    return;
  }
  std::atomic<int> next{0};
  std::vector<std::thread> pool;
  pool.reserve(threads);
  for (int k = 0; k < threads; ++k)
    pool.emplace_back([&] {
      for (int j = next++; j < rows; j = next++) row(j);
    });
  for (auto& t : pool) t.join();
}

std::uint8_t to_byte(float v) {
  return static_cast<std::uint8_t>(std::lround(std::clamp(v, 0.0f, 1.0f) * 255.0f));
}

void check_samples(int samples_per_axis) {
  if (samples_per_axis < 1) throw std::invalid_argument("render: samples_per_axis must be >= 1");
}

}  // namespace

void render_erp(const Scene& scene, const Pose& T_wc, int width, int samples_per_axis, int threads, cv::Mat* bgr,
                cv::Mat* range) {
  check_samples(samples_per_axis);
  if (width < 2 || width % 2) throw std::invalid_argument("render_erp: width must be even and >= 2");
  const int W = width, H = width / 2, n = samples_per_axis;
  // Trigonometry of the sample longitudes / latitudes, shared by all rows / columns.
  std::vector<double> sin_lon(W * n), cos_lon(W * n), sin_lat(H * n), cos_lat(H * n);
  std::vector<double> sin_lon_c(W), cos_lon_c(W), sin_lat_c(H), cos_lat_c(H);
  for (int i = 0; i < W; ++i) {
    for (int a = 0; a < n; ++a) {
      double lon, lat;
      erp_pixel_to_lonlat(i + (a + 0.5) / n, 0.0, W, H, &lon, &lat);
      sin_lon[i * n + a] = std::sin(lon);
      cos_lon[i * n + a] = std::cos(lon);
    }
    double lon, lat;
    erp_pixel_to_lonlat(i + 0.5, 0.0, W, H, &lon, &lat);
    sin_lon_c[i] = std::sin(lon);
    cos_lon_c[i] = std::cos(lon);
  }
  for (int j = 0; j < H; ++j) {
    for (int b = 0; b < n; ++b) {
      double lon, lat;
      erp_pixel_to_lonlat(0.0, j + (b + 0.5) / n, W, H, &lon, &lat);
      sin_lat[j * n + b] = std::sin(lat);
      cos_lat[j * n + b] = std::cos(lat);
    }
    double lon, lat;
    erp_pixel_to_lonlat(0.0, j + 0.5, W, H, &lon, &lat);
    sin_lat_c[j] = std::sin(lat);
    cos_lat_c[j] = std::cos(lat);
  }
  if (bgr) bgr->create(H, W, CV_8UC3);
  if (range) range->create(H, W, CV_32FC1);
  const Eigen::Matrix3d R = T_wc.rotation();
  const Eigen::Vector3d o = T_wc.t;
  const float inv = 1.0f / float(n * n);
  parallel_rows(H, threads, [&](int j) {
    std::uint8_t* out = bgr ? bgr->ptr<std::uint8_t>(j) : nullptr;
    float* rout = range ? range->ptr<float>(j) : nullptr;
    for (int i = 0; i < W; ++i) {
      if (out) {
        float acc[3] = {0, 0, 0};
        for (int b = 0; b < n; ++b) {
          const double sl = sin_lat[j * n + b], cl = cos_lat[j * n + b];
          for (int a = 0; a < n; ++a) {
            const Eigen::Vector3d bearing(cl * sin_lon[i * n + a], -sl, cl * cos_lon[i * n + a]);
            const Hit h = scene.intersect(o, R * bearing);
            for (int k = 0; k < 3; ++k) acc[k] += h.bgr[k];
          }
        }
        for (int k = 0; k < 3; ++k) out[3 * i + k] = to_byte(acc[k] * inv);
      }
      if (rout) {
        const Eigen::Vector3d bearing(cos_lat_c[j] * sin_lon_c[i], -sin_lat_c[j], cos_lat_c[j] * cos_lon_c[i]);
        rout[i] = static_cast<float>(scene.trace_range(o, R * bearing));
      }
    }
  });
}

void render_camera(const Scene& scene, const CameraModel& camera, const Pose& T_wc, int samples_per_axis,
                   int threads, cv::Mat* bgr, cv::Mat* range) {
  check_samples(samples_per_axis);
  const int W = camera.width(), H = camera.height(), n = samples_per_axis;
  if (bgr) bgr->create(H, W, CV_8UC3);
  if (range) range->create(H, W, CV_32FC1);
  const Eigen::Matrix3d R = T_wc.rotation();
  const Eigen::Vector3d o = T_wc.t;
  const float inv = 1.0f / float(n * n);
  parallel_rows(H, threads, [&](int j) {
    std::uint8_t* out = bgr ? bgr->ptr<std::uint8_t>(j) : nullptr;
    float* rout = range ? range->ptr<float>(j) : nullptr;
    for (int i = 0; i < W; ++i) {
      if (out) {
        float acc[3] = {0, 0, 0};
        for (int b = 0; b < n; ++b)
          for (int a = 0; a < n; ++a) {
            const Eigen::Vector3d bearing = camera.unproject(Eigen::Vector2d(i + (a + 0.5) / n, j + (b + 0.5) / n));
            const Hit h = scene.intersect(o, (R * bearing).normalized());
            for (int k = 0; k < 3; ++k) acc[k] += h.bgr[k];
          }
        for (int k = 0; k < 3; ++k) out[3 * i + k] = to_byte(acc[k] * inv);
      }
      if (rout) {
        const Eigen::Vector3d bearing = camera.unproject(Eigen::Vector2d(i + 0.5, j + 0.5));
        rout[i] = static_cast<float>(scene.trace_range(o, (R * bearing).normalized()));
      }
    }
  });
}

}  // namespace odgs::synth
