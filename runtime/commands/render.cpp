// odgs render: renders views of a Gaussian map (.ply, INRIA layout): one pose to one PNG, or
// every pose of a TUM file into a directory, with depth when asked (view_render.h).
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <iostream>

#include "command.h"
#include "odgs/capture/camera_model.h"
#include "json.h"
#include "odgs/capture/error.h"
#include "odgs/capture/log_io.h"
#include "odgs/capture/trajectory_io.h"
#include "odgs/splat/erp_view.h"
#include "odgs/splat/ply.h"
#include "odgs/splat/rasterizer.h"
#include "output_dir.h"
#include "view_render.h"

using namespace odgs::splat;
using odgs::runtime::DepthKind;
using odgs::runtime::ViewImages;
using odgs::runtime::ViewRenderOptions;

namespace {

namespace fs = std::filesystem;

std::unique_ptr<odgs::CameraModel> camera_from_flags(odgs::runtime::Args& a) {
  const std::vector<double> pin = a.get_doubles("pinhole", 6);
  const bool has_erp = a.has("erp");
  const long long erp_w = a.get_int("erp", 0, 0, odgs::kMaxImageSide);
  if (has_erp == !pin.empty()) throw odgs::InputError("odgs render: give exactly one of --erp W or --pinhole fx fy cx cy w h");
  if (has_erp) {
    if (erp_w < 2 || erp_w % 2) throw odgs::InputError("odgs render: --erp width must be even and >= 2");
    return std::make_unique<odgs::Equirectangular>(static_cast<int>(erp_w), static_cast<int>(erp_w / 2));
  }
  if (pin[4] < 1 || pin[5] < 1 || pin[4] > odgs::kMaxImageSide || pin[5] > odgs::kMaxImageSide || pin[4] != std::floor(pin[4]) ||
      pin[5] != std::floor(pin[5]) || !(pin[0] > 0) || !(pin[1] > 0) || !std::isfinite(pin[0] + pin[1] + pin[2] + pin[3]))
    throw odgs::InputError("odgs render: --pinhole needs finite fx, fy > 0, cx, cy and whole w, h in [1, " +
                           std::to_string(odgs::kMaxImageSide) + "]");
  return std::make_unique<odgs::Pinhole>(pin[0], pin[1], pin[2], pin[3], static_cast<int>(pin[4]), static_cast<int>(pin[5]));
}

struct DepthOutputs {
  bool png16 = false, f32 = false;
};

DepthOutputs parse_depth_formats(const std::string& list) {
  DepthOutputs d;
  std::size_t start = 0;
  while (start <= list.size()) {
    const std::size_t comma = std::min(list.find(',', start), list.size());
    const std::string f = list.substr(start, comma - start);
    if (f == "png16") d.png16 = true;
    else if (f == "f32") d.f32 = true;
    else throw odgs::InputError("odgs render: --depth-format: unknown format '" + f + "' (png16, f32 or png16,f32)");
    start = comma + 1;
  }
  return d;
}

// Writes the view's files with `stem` (path without extension); returns their names.
std::vector<std::string> write_view(const ViewImages& v, const std::string& stem, const ViewRenderOptions& vo,
                                    const DepthOutputs& d, const std::string& rgb_path) {
  std::vector<std::string> files;
  odgs::write_file_atomic(rgb_path, odgs::runtime::encode_png(v.bgr));
  files.push_back(rgb_path);
  if (!vo.depth) return files;
  if (d.png16) {
    odgs::write_file_atomic(stem + ".depth.png", odgs::runtime::encode_png(odgs::runtime::depth_to_mm16(v.depth)));
    files.push_back(stem + ".depth.png");
  }
  if (d.f32) {
    odgs::write_file_atomic(stem + ".depth.f32", odgs::runtime::float_image_bytes(v.depth));
    odgs::runtime::write_json_atomic(stem + ".depth.json", odgs::runtime::depth_sidecar(v, vo));
    files.push_back(stem + ".depth.f32");
    files.push_back(stem + ".depth.json");
  }
  return files;
}

int render_batch(const GaussianModel& model, Rasterizer& rasterizer, const odgs::CameraModel& camera,
                 const std::string& poses_path, const std::string& out_dir, const ViewRenderOptions& vo,
                 const DepthOutputs& d) {
  // Files are named by the timestamps as the file writes them (strictly increasing values,
  // so the names are unique), which a client can match without reformatting.
  std::vector<std::string> stamps;
  const std::vector<odgs::StampedPose> poses = odgs::read_trajectory(poses_path, odgs::QuatOrder::kXYZW, &stamps);
  if (poses.empty()) throw odgs::InputError(poses_path, 0, "no poses to render");
  odgs::runtime::prepare_output_dir(out_dir);
  odgs::runtime::Json views = odgs::runtime::Json::array();
  for (std::size_t i = 0; i < poses.size(); ++i) {
    const std::string stem = (fs::path(out_dir) / stamps[i]).string();
    const ViewImages v = odgs::runtime::render_view(rasterizer, model, camera, poses[i].T_wc, vo);
    odgs::runtime::Json files = odgs::runtime::Json::array();
    for (const std::string& f : write_view(v, stem, vo, d, stem + ".png")) files.push_back(fs::path(f).filename().string());
    views.push_back({{"timestamp", stamps[i]}, {"files", files}, {"visible", v.visible}});
    if ((i + 1) % 25 == 0 || i + 1 == poses.size())
      std::cerr << "odgs render: " << i + 1 << " / " << poses.size() << " views" << std::endl;
  }
  odgs::runtime::Json manifest;
  manifest["map"] = model.size();
  manifest["camera"] = camera.describe();
  manifest["poses"] = poses_path;
  manifest["depth"] = vo.depth ? odgs::runtime::Json(odgs::runtime::to_string(vo.depth_kind)) : odgs::runtime::Json(nullptr);
  manifest["depth_statistic"] =
      vo.depth ? odgs::runtime::Json(odgs::splat::to_string(vo.depth_statistic)) : odgs::runtime::Json(nullptr);
  manifest["depth_units"] = "map units (metres when the map is metric); png16: millimetres; 0 = no depth";
  manifest["min_alpha"] = vo.min_alpha;
  manifest["via_erp"] = camera.type() == odgs::CameraType::kPinhole ? vo.via_erp : 0.0f;  // 0 = direct
  manifest["views"] = views;
  odgs::runtime::write_json_atomic((fs::path(out_dir) / "renders.json").string(), manifest);
  std::cout << "odgs render: " << poses.size() << " views of " << model.size() << " Gaussians, " << camera.describe()
            << " -> " << out_dir << " (" << rasterizer.name() << ")" << std::endl;
  return 0;
}

int run_render(odgs::runtime::Args& a) {
  const std::string map = a.require("map");
  const std::string out = a.require("out");
  const std::vector<double> pose = a.get_doubles("pose", 7);
  const std::string poses_path = a.get("poses", "");
  std::unique_ptr<odgs::CameraModel> camera = camera_from_flags(a);
  const std::vector<double> bg = a.get_doubles("background", 3);
  ViewRenderOptions vo;
  vo.threads = static_cast<int>(a.get_int("threads", 0, 0, 1024));
  vo.sh_degree = static_cast<int>(a.get_int("sh-degree", -1, -1, 3));
  const std::optional<std::string> depth = a.flag_or_value("depth");
  vo.depth = depth.has_value();
  if (depth && !depth->empty()) vo.depth_kind = odgs::runtime::parse_depth_kind(*depth, "odgs render: --depth");
  vo.depth_statistic = odgs::splat::parse_depth_statistic(
      a.get("depth-statistic", odgs::splat::to_string(odgs::splat::kNavigationDepth)), "odgs render: --depth-statistic");
  vo.min_alpha = static_cast<float>(a.get_double("min-alpha", vo.min_alpha));
  vo.via_erp = static_cast<float>(a.get_double("via-erp", vo.via_erp));
  const DepthOutputs depth_outputs = parse_depth_formats(a.get("depth-format", "png16,f32"));
  const std::string backend = a.get("backend", "auto");
  a.finish();
  std::unique_ptr<Rasterizer> rasterizer = make_rasterizer(backend);  // checks the name before any work
  if (pose.empty() == poses_path.empty())
    throw odgs::InputError("odgs render: give exactly one of --pose tx ty tz qx qy qz qw or --poses FILE.tum");
  if (!bg.empty())
    for (int k = 0; k < 3; ++k) vo.background[k] = static_cast<float>(bg[k]);
  try {
    vo.check();
  } catch (const odgs::InputError& e) {
    throw odgs::InputError(std::string("odgs render: ") + e.what());
  }
  if (vo.via_erp > 0 && camera->type() != odgs::CameraType::kPinhole)
    throw odgs::InputError("odgs render: --via-erp is for --pinhole views (an --erp view renders directly)");
  if (vo.via_erp > 0) odgs::splat::via_erp_camera(static_cast<const odgs::Pinhole&>(*camera), vo.via_erp);  // size check
  if (vo.depth && vo.depth_kind == DepthKind::kZ && camera->type() != odgs::CameraType::kPinhole)
    throw odgs::InputError("odgs render: --depth z needs --pinhole (an ERP view has rays behind the camera): use --depth range");
  const GaussianModel model = load_gaussian_ply(map);
  rasterizer->keep_resident(&model);  // one map, many views: a device backend uploads it once
  if (!poses_path.empty()) return render_batch(model, *rasterizer, *camera, poses_path, out, vo, depth_outputs);
  const double qv[4] = {pose[3], pose[4], pose[5], pose[6]};
  const odgs::Pose T_wc(odgs::quaternion_from_file_values(qv, odgs::QuatOrder::kXYZW, "odgs render: --pose"),
                        Eigen::Vector3d(pose[0], pose[1], pose[2]));
  const ViewImages v = odgs::runtime::render_view(*rasterizer, model, *camera, T_wc, vo);
  const std::string stem = (fs::path(out).parent_path() / fs::path(out).stem()).string();
  const std::vector<std::string> files = write_view(v, stem, vo, depth_outputs, out);
  std::cout << "odgs render: " << model.size() << " Gaussians, " << camera->describe() << " -> " << files[0];
  for (std::size_t i = 1; i < files.size(); ++i) std::cout << ", " << files[i];
  std::cout << " (" << v.visible << " visible, " << rasterizer->name() << ")" << std::endl;
  return 0;
}

}  // namespace

ODGS_COMMAND(odgs::runtime::Command{
    "render", "render views of a Gaussian map (.ply) to PNG, with depth",
    "odgs render --map M.ply (--pose tx ty tz qx qy qz qw --out img.png | --poses FILE.tum --out DIR)\n"
    "            (--erp W | --pinhole fx fy cx cy w h) [--depth [range|z]] [--depth-format png16,f32]\n"
    "            [--depth-statistic median|expected] [--min-alpha A=0.5] [--background r g b] [--threads N] [--sh-degree D]\n"
    "            [--via-erp S=0] [--backend NAME]\n"
    "  --pose    camera-to-world pose, OpenCV camera axes, quaternion x y z w\n"
    "  --poses   every pose of a TUM file (or a 360VO gt.txt): DIR/<timestamp>.png (the timestamp as\n"
    "            written in the file), DIR/renders.json\n"
    "  --erp     equirectangular image of W x W/2 pixels\n"
    "  --pinhole pinhole intrinsics (u = fx x/z + cx, pixel centres at +0.5) and size\n"
    "  --depth   also depth: range (distance from the camera centre, default) or z (along the optical\n"
    "            axis, pinhole only), in map units (metres for a metric map); pixels with alpha below\n"
    "            --min-alpha have none (0). Written as <stem>.depth.png (uint16\n"
    "            millimetres, saturating at 65.535 m) and <stem>.depth.f32 (raw float32, little endian,\n"
    "            row-major) with <stem>.depth.json (width, height, units)\n"
    "  --depth-statistic  median (default: the depth where the ray's transmittance crosses 0.5, the\n"
    "            first surface; none where alpha stays below 0.5) or expected (depth / alpha, which\n"
    "            blends semi-transparent layers with what is behind)\n"
    "  --via-erp a --pinhole view through an ERP render of S x its pixels per radian at the same pose,\n"
    "            resampled (0: each Gaussian's pinhole projection). Maps fitted to ERP frames render\n"
    "            their perspective views better so (README: +2 dB on budgeted maps), ~4x the time\n"
    "  --backend rasterizer backend: auto (default: cuda when built and a GPU answers, else cpu), cpu, cuda",
    [](odgs::runtime::Args& a) -> int { return run_render(a); }});
