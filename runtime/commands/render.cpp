// odgs render: renders one view of a Gaussian map (.ply, INRIA layout) to a PNG.
#include <cmath>
#include <opencv2/imgcodecs.hpp>

#include <iostream>

#include "command.h"
#include "odgs/capture/error.h"
#include "odgs/capture/log_io.h"
#include "odgs/splat/dataset.h"
#include "odgs/splat/ply.h"
#include "odgs/splat/rasterizer.h"

using namespace odgs::splat;

namespace {

int run_render(odgs::runtime::Args& a) {
  const std::string map = a.require("map");
  const std::string out = a.require("out");
  const std::vector<double> pose = a.get_doubles("pose", 7);
  if (pose.empty()) throw odgs::InputError("odgs render: --pose tx ty tz qx qy qz qw is required");
  const std::vector<double> pin = a.get_doubles("pinhole", 6);
  const bool has_erp = a.has("erp");
  const long long erp_w = a.get_int("erp", 0, 0, 16384);
  const std::vector<double> bg = a.get_doubles("background", 3);
  const int threads = static_cast<int>(a.get_int("threads", 0, 0, 1024));
  const int sh = static_cast<int>(a.get_int("sh-degree", -1, -1, 3));
  const std::string backend = a.get("backend", "auto");
  a.finish();
  std::unique_ptr<Rasterizer> rasterizer = make_rasterizer(backend);  // checks the name before any work
  if (has_erp == !pin.empty()) throw odgs::InputError("odgs render: give exactly one of --erp W or --pinhole fx fy cx cy w h");
  std::unique_ptr<odgs::CameraModel> camera;
  if (has_erp) {
    if (erp_w < 2 || erp_w % 2) throw odgs::InputError("odgs render: --erp width must be even and >= 2");
    camera = std::make_unique<odgs::Equirectangular>(static_cast<int>(erp_w), static_cast<int>(erp_w / 2));
  } else {
    if (pin[4] < 1 || pin[5] < 1 || pin[4] > 16384 || pin[5] > 16384 || pin[4] != std::floor(pin[4]) ||
        pin[5] != std::floor(pin[5]) || !(pin[0] > 0) || !(pin[1] > 0) || !std::isfinite(pin[0] + pin[1] + pin[2] + pin[3]))
      throw odgs::InputError("odgs render: --pinhole needs finite fx, fy > 0, cx, cy and whole w, h in [1, 16384]");
    camera = std::make_unique<odgs::Pinhole>(pin[0], pin[1], pin[2], pin[3], static_cast<int>(pin[4]), static_cast<int>(pin[5]));
  }
  const double qv[4] = {pose[3], pose[4], pose[5], pose[6]};
  const odgs::Pose T_wc(odgs::quaternion_from_file_values(qv, odgs::QuatOrder::kXYZW, "odgs render: --pose"),
                        Eigen::Vector3d(pose[0], pose[1], pose[2]));
  GaussianModel model = load_gaussian_ply(map);
  if (sh >= 0) model.active_sh_degree = std::min(sh, model.max_sh_degree);
  RenderOptions ro;
  ro.threads = threads;
  ro.render_depth = false;
  if (!bg.empty())
    for (int k = 0; k < 3; ++k) ro.background[k] = static_cast<float>(bg[k]);
  RenderOutput r;
  rasterizer->forward(model, *camera, T_wc, ro, &r);
  std::vector<uchar> buf;
  if (!cv::imencode(".png", rgb_to_bgr8(r.rgb.data(), r.width, r.height), buf))
    throw odgs::InputError(out, 0, "cannot encode PNG");
  odgs::write_file_atomic(out, std::string(buf.begin(), buf.end()));
  std::cout << "odgs render: " << model.size() << " Gaussians, " << camera->describe() << " -> " << out << " ("
            << r.stats.visible << " visible, " << rasterizer->name() << ")" << std::endl;
  return 0;
}

}  // namespace

ODGS_COMMAND(odgs::runtime::Command{
    "render", "render a view of a Gaussian map (.ply) to PNG",
    "odgs render --map M.ply --pose tx ty tz qx qy qz qw (--erp W | --pinhole fx fy cx cy w h) --out img.png\n"
    "            [--background r g b] [--threads N] [--sh-degree D] [--backend NAME]\n"
    "  --pose   camera-to-world pose, OpenCV camera axes, quaternion x y z w\n"
    "  --erp    equirectangular image of W x W/2 pixels\n"
    "  --pinhole pinhole intrinsics (u = fx x/z + cx, pixel centres at +0.5) and size\n"
    "  --backend rasterizer backend: auto (default: the best one built) or cpu",
    [](odgs::runtime::Args& a) -> int { return run_render(a); }});
