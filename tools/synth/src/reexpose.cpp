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

// `src` (8-bit colour, checked against the log's size) with channel c (RGB) times gain[c], to `dst`.
void reexpose_image(const std::string& src, int width, int height, const std::string& dst,
                    const std::array<float, 3>& gain) {
  cv::Mat img = read_image_checked(src, width, height);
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

// Writes the re-exposed log into `tmp`: the images re-exposed, every other file copied once.
void write_reexposed(const Log360& log, const std::string& in, const fs::path& tmp, double amplitude, int period,
                     const Progress& progress) {
  struct Image {
    std::string src;
    int width, height;
    std::array<float, 3> gain;
  };
  std::map<std::string, Image> images;  // by path relative to the log
  std::map<std::int64_t, std::array<float, 3>> gains;
  std::ofstream table(tmp / "exposure.txt");
  table << "# frame_id gain_r gain_g gain_b  (odgs synth --reexpose, amplitude " << amplitude << ", period " << period
        << " frames)\n";
  for (const LogFrame& f : log.frames) {
    const auto g = gains[f.frame_id] = exposure_gain(f.frame_id, amplitude, period);
    table << f.frame_id << ' ' << g[0] << ' ' << g[1] << ' ' << g[2] << '\n';
    images[relative_to(f.image_path, in)] = {f.image_path, log.width, log.height, g};
  }
  table.close();
  if (!table) throw InputError((tmp / "exposure.txt").string(), 0, "cannot write");
  for (const PerspectiveView& v : log.views) {
    const auto it = gains.find(v.frame_id);
    if (it == gains.end()) throw InputError(v.image_path, 0, "perspective view of an unknown frame " + std::to_string(v.frame_id));
    images[relative_to(v.image_path, in)] = {v.image_path, v.camera.width(), v.camera.height(), it->second};
  }
  for (const fs::directory_entry& e : fs::recursive_directory_iterator(in)) {
    const std::string rel = relative_to(e.path().string(), in);
    if (e.is_directory()) fs::create_directories(tmp / rel);
    else if (!images.count(rel)) fs::copy_file(e.path(), tmp / rel);
  }
  int done = 0;
  for (const auto& [rel, img] : images) {
    reexpose_image(img.src, img.width, img.height, (tmp / rel).string(), img.gain);
    if (progress) progress(++done, static_cast<int>(images.size()));
  }
}

}  // namespace

void reexpose_log(const std::string& in, const std::string& out, double amplitude, int period,
                  const Progress& progress) {
  if (!(amplitude >= 0 && amplitude <= 2)) throw InputError("--exposure must be in [0, 2], got " + std::to_string(amplitude));
  if (period < 2) throw InputError("--exposure-period must be >= 2, got " + std::to_string(period));
  const Log360 log = read_log(in);
  if (fs::exists(out) && !fs::is_empty(out)) throw InputError(out, 0, "output directory is not empty");
  // Written beside `out` and renamed when complete: a bad image leaves no half-written log.
  const fs::path tmp = fs::path(out).string() + ".partial";
  fs::remove_all(tmp);
  fs::create_directories(tmp);
  try {
    write_reexposed(log, in, tmp, amplitude, period, progress);
  } catch (...) {
    fs::remove_all(tmp);
    throw;
  }
  fs::remove(out);  // absent or empty
  fs::rename(tmp, out);
}

}  // namespace odgs::synth
