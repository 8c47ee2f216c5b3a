// Fuzz target: nerfstudio / OpenSplat transforms.json (splat::load_dataset), next to one
// 8x4 image images/0000.png (2:1, so ERP documents load too) so that a well-formed document loads. A loaded data set holds
// views with finite poses, unit quaternions and cameras whose size matches their pixels.
#include <opencv2/imgcodecs.hpp>

#include <cmath>
#include <filesystem>

#include "fuzz_util.h"
#include "odgs/splat/dataset.h"

namespace fs = std::filesystem;

namespace {

// A per-process folder with images/0000.png (8x4, grey).
const fs::path& scratch_dir() {
  static const fs::path dir = [] {
    const fs::path d = odgs::fuzz::scratch_path("_transforms.d");
    fs::create_directories(d / "images");
    cv::imwrite((d / "images" / "0000.png").string(), cv::Mat(4, 8, CV_8UC3, cv::Scalar(90, 120, 150)));
    return d;
  }();
  return dir;
}

void check_views(const std::vector<odgs::splat::View>& views) {
  for (const auto& v : views) {
    if (!v.camera) odgs::fuzz::finding("transforms", "view without a camera");
    if (!v.T_wc.is_finite()) odgs::fuzz::finding("transforms", "non-finite pose loaded");
    if (std::abs(v.T_wc.q.norm() - 1.0) > 1e-6) odgs::fuzz::finding("transforms", "non-unit quaternion loaded");
    if (v.width() <= 0 || v.height() <= 0 || v.rgb.size() != std::size_t(v.width()) * v.height() * 3)
      odgs::fuzz::finding("transforms", "camera size does not match the view's pixels");
    for (float x : v.rgb)
      if (!std::isfinite(x)) odgs::fuzz::finding("transforms", "non-finite pixel loaded");
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const fs::path path = scratch_dir() / "transforms.json";
  {
    std::ofstream f(path, std::ios::binary | std::ios::trunc);
    f.write(reinterpret_cast<const char*>(data), static_cast<std::streamsize>(size));
  }
  odgs::splat::DatasetOptions o;
  o.hold_out_every = 2;
  odgs::splat::Dataset ds;
  if (!odgs::fuzz::loads([&] { ds = odgs::splat::load_dataset(path.string(), o); })) return 0;
  if (ds.train.empty() && ds.test.empty()) odgs::fuzz::finding("transforms", "a data set without views loaded");
  check_views(ds.train);
  check_views(ds.test);
  return 0;
}
