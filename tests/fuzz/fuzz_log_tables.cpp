// Fuzz target: the 360VO log's side tables read by read_log, persp/views.txt and
// timestamps.txt (gt.txt goes through the same row reader and pose columns: fuzz_trajectory).
// The input is written as each table in turn into a scratch log with two ERP frames
// (000000.png, 000001.png) and one perspective image (front.png). A loaded log keeps the
// loader's promises: views name a frame of the log, have a positive size, finite intrinsics
// and a finite pose with a unit quaternion; timestamps are finite and increase.
#include <cmath>
#include <filesystem>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "fuzz_util.h"
#include "odgs/capture/log_io.h"

namespace fs = std::filesystem;

namespace {

// The scratch log, made once per process.
fs::path scratch_log() {
  static const fs::path dir = [] {
    const fs::path d = odgs::fuzz::scratch_path("_log");
    fs::create_directories(d / "images");
    fs::create_directories(d / "persp");
    const cv::Mat erp(4, 8, CV_8UC3, cv::Scalar(40, 80, 120)), view(4, 4, CV_8UC3, cv::Scalar(1, 2, 3));
    cv::imwrite((d / "images" / "000000.png").string(), erp);
    cv::imwrite((d / "images" / "000001.png").string(), erp);
    cv::imwrite((d / "persp" / "front.png").string(), view);
    return d;
  }();
  return dir;
}

void write_table(const fs::path& path, const std::uint8_t* data, std::size_t size) {
  std::ofstream f(path, std::ios::binary | std::ios::trunc);
  f.write(reinterpret_cast<const char*>(data), static_cast<std::streamsize>(size));
}

void check(const odgs::Log360& log) {
  using odgs::fuzz::finding;
  if (log.frames.size() != 2) finding("log_tables", "the log's frames changed");
  for (std::size_t i = 0; i < log.frames.size(); ++i) {
    if (!std::isfinite(log.frames[i].timestamp)) finding("log_tables", "non-finite timestamp loaded");
    if (i > 0 && !(log.frames[i].timestamp > log.frames[i - 1].timestamp))
      finding("log_tables", "timestamps do not increase");
  }
  for (const odgs::PerspectiveView& v : log.views) {
    if (v.frame_id != 0 && v.frame_id != 1) finding("log_tables", "view of a frame the log does not have");
    const odgs::Pinhole& c = v.camera;
    if (c.width() <= 0 || c.height() <= 0 || c.width() > odgs::kMaxImageSide || c.height() > odgs::kMaxImageSide)
      finding("log_tables", "view size outside [1, 16384] (a wrapped integer)");
    if (!std::isfinite(c.fx()) || !std::isfinite(c.fy()) || !std::isfinite(c.cx()) || !std::isfinite(c.cy()))
      finding("log_tables", "view with non-finite intrinsics");
    if (!v.T_wc.is_finite()) finding("log_tables", "view with a non-finite pose");
    if (std::abs(v.T_wc.q.norm() - 1.0) > 1e-6) finding("log_tables", "view with a non-unit quaternion");
    if (!fs::exists(v.image_path)) finding("log_tables", "view whose image does not exist");
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const fs::path log = scratch_log();
  const fs::path views = log / "persp" / "views.txt", times = log / "timestamps.txt";
  for (const fs::path& table : {views, times}) {
    fs::remove(views), fs::remove(times);
    write_table(table, data, size);
    odgs::Log360 loaded;
    if (odgs::fuzz::loads([&] { loaded = odgs::read_log(log.string()); })) check(loaded);
  }
  return 0;
}
