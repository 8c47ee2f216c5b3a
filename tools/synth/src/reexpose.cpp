// reexpose_log: a log as a camera with auto exposure would have filmed it.
#include <opencv2/imgcodecs.hpp>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>

#include "odgs/capture/error.h"
#include "odgs/capture/log_io.h"
#include "odgs/synth/synth.h"

namespace odgs::synth {

namespace fs = std::filesystem;

std::array<float, 3> exposure_gain(std::int64_t frame, double amplitude, int period) {
  std::array<float, 3> g{};
  for (int c = 0; c < 3; ++c)
    g[c] = static_cast<float>(std::exp(amplitude * std::sin(2.0 * M_PI * static_cast<double>(frame) / period + 0.6 * c)));
  return g;
}

namespace {

// Reads `src` (8-bit colour), multiplies channel c (RGB) by gain[c] and writes it to `dst`.
void reexpose_image(const std::string& src, const std::string& dst, const std::array<float, 3>& gain) {
  cv::Mat img = cv::imread(src, cv::IMREAD_COLOR);
  if (img.empty()) throw InputError(src, 0, "cannot read the image");
  for (int y = 0; y < img.rows; ++y) {
    cv::Vec3b* row = img.ptr<cv::Vec3b>(y);
    for (int x = 0; x < img.cols; ++x)
      for (int c = 0; c < 3; ++c)  // OpenCV's order is BGR
        row[x][c] = cv::saturate_cast<uchar>(std::lround(row[x][c] * gain[2 - c]));
  }
  if (!cv::imwrite(dst, img)) throw InputError(dst, 0, "cannot write the image");
}

std::string relative_to(const std::string& path, const std::string& root) {
  return fs::relative(fs::weakly_canonical(path), fs::weakly_canonical(root)).string();
}

}  // namespace

void reexpose_log(const std::string& in, const std::string& out, double amplitude, int period,
                  const Progress& progress) {
  if (!(amplitude >= 0 && amplitude <= 2)) throw InputError("--exposure must be in [0, 2], got " + std::to_string(amplitude));
  if (period < 2) throw InputError("--exposure-period must be >= 2, got " + std::to_string(period));
  const Log360 log = read_log(in);
  if (fs::exists(out) && !fs::is_empty(out)) throw InputError(out, 0, "output directory is not empty");
  fs::create_directories(out);
  fs::copy(in, out, fs::copy_options::recursive | fs::copy_options::overwrite_existing);
  std::map<std::int64_t, std::array<float, 3>> gains;
  std::ofstream table(fs::path(out) / "exposure.txt");
  table << "# frame_id gain_r gain_g gain_b  (odgs synth --reexpose, amplitude " << amplitude << ", period " << period
        << " frames)\n";
  int done = 0;
  const int total = static_cast<int>(log.frames.size() + log.views.size());
  for (const LogFrame& f : log.frames) {
    const auto g = gains[f.frame_id] = exposure_gain(f.frame_id, amplitude, period);
    table << f.frame_id << ' ' << g[0] << ' ' << g[1] << ' ' << g[2] << '\n';
    reexpose_image(f.image_path, (fs::path(out) / relative_to(f.image_path, in)).string(), g);
    if (progress) progress(++done, total);
  }
  for (const PerspectiveView& v : log.views) {
    const auto it = gains.find(v.frame_id);
    if (it == gains.end()) throw InputError(v.image_path, 0, "perspective view of an unknown frame " + std::to_string(v.frame_id));
    reexpose_image(v.image_path, (fs::path(out) / relative_to(v.image_path, in)).string(), it->second);
    if (progress) progress(++done, total);
  }
  if (!table) throw InputError((fs::path(out) / "exposure.txt").string(), 0, "cannot write");
}

}  // namespace odgs::synth
