// Writes the seed corpora of the fuzz targets (tests/fuzz/corpus/<target>/): small valid
// inputs of every format and the hostile cases of the reliability issue (list elements
// before 'vertex', counts larger than the file, NaN / Inf, torn JPEG buffers). The files
// are committed; rerun after a format change:  build/tests/fuzz_make_seeds tests/fuzz/corpus
#include <cmath>
#include <cstring>
#include <iterator>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <limits>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <string>

#include "odgs/splat/map_checkpoint.h"
#include "odgs/splat/ply.h"

namespace fs = std::filesystem;
using namespace odgs;

namespace {

fs::path root;

void put(const std::string& target, const std::string& name, const std::string& bytes) {
  fs::create_directories(root / target);
  std::ofstream(root / target / name, std::ios::binary) << bytes;
}

splat::GaussianModel small_model(std::size_t n, int sh_degree) {
  splat::GaussianModel m;
  m.max_sh_degree = sh_degree;
  m.active_sh_degree = sh_degree;
  m.resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    m.mean[3 * i] = 0.1f * i, m.mean[3 * i + 1] = -0.2f, m.mean[3 * i + 2] = 1.0f + i;
    for (int k = 0; k < 3; ++k) m.log_scale[3 * i + k] = -3.0f + 0.1f * k;
    m.quat[4 * i] = 1.0f;
    m.opacity[i] = 0.5f;
    m.set_rgb(i, 0.2f, 0.5f, 0.8f);
  }
  return m;
}

std::string header_of(const std::string& ply) { return ply.substr(0, ply.find("end_header\n") + 11); }

void gaussian_ply_seeds() {
  const std::string ok = splat::encode_gaussian_ply(small_model(3, 3));
  put("gaussian_ply", "valid_sh3.ply", ok);
  put("gaussian_ply", "valid_sh0.ply", splat::encode_gaussian_ply(small_model(2, 0)));
  // A face element (with a list property) before vertex; a huge count before vertex.
  std::string face = ok;
  face.insert(face.find("element vertex"), "element face 1\nproperty list uchar int vertex_indices\n");
  const std::string body = ok.substr(header_of(ok).size());
  face = header_of(face) + std::string("\x03\x00\x00\x00\x00\x01\x00\x00\x00\x02\x00\x00\x00", 13) + body;
  put("gaussian_ply", "face_first.ply", face);
  std::string huge = ok;
  huge.insert(huge.find("element vertex"), "element face 99999999999\nproperty list uchar int vertex_indices\n");
  put("gaussian_ply", "huge_face_count.ply", huge);
  std::string count = ok;
  count.replace(count.find("element vertex 3"), 16, "element vertex 9223372036854775807");
  put("gaussian_ply", "huge_vertex_count.ply", count);
  std::string nan = ok;
  const float q = std::numeric_limits<float>::quiet_NaN();
  std::memcpy(&nan[header_of(ok).size() + 4], &q, 4);  // y of the first Gaussian
  put("gaussian_ply", "nan_position.ply", nan);
  put("gaussian_ply", "truncated.ply", ok.substr(0, ok.size() - 7));
}

void point_cloud_seeds() {
  put("point_cloud", "ascii_rgb.ply",
      "ply\nformat ascii 1.0\nelement vertex 2\nproperty float x\nproperty float y\nproperty float z\n"
      "property uchar red\nproperty uchar green\nproperty uchar blue\nend_header\n0 0 1 255 0 0\n1 2 3 0 128 255\n");
  put("point_cloud", "ascii_double_nocolor.ply",
      "ply\nformat ascii 1.0\ncomment x\nelement vertex 1\nproperty double x\nproperty double y\nproperty double z\n"
      "end_header\n0.5 -1e3 2\n");
  std::string bin = "ply\nformat binary_big_endian 1.0\nelement vertex 1\nproperty float x\nproperty float y\n"
                    "property float z\nproperty float red\nproperty float green\nproperty float blue\nend_header\n";
  const unsigned char be_one[4] = {0x3F, 0x80, 0x00, 0x00};  // 1.0f big endian
  for (int k = 0; k < 6; ++k) bin.append(reinterpret_cast<const char*>(be_one), 4);
  put("point_cloud", "binary_big_endian.ply", bin);
  put("point_cloud", "nan.ply",
      "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\nproperty float z\nend_header\n"
      "nan 0 0\n");
  put("point_cloud", "count_beyond_file.ply",
      "ply\nformat binary_little_endian 1.0\nelement vertex 4000000000\nproperty float x\nproperty float y\n"
      "property float z\nend_header\n");
}

void config_seeds() {
  std::ifstream in(fs::path(ODGS_SOURCE_DIR) / "config" / "default.yaml");
  put("config", "default.yaml", std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()));
  put("config", "typo.yaml", "train:\n  typo_key: 1\n");
  put("config", "duplicate.yaml", "slam:\n  ba_window: 4\n  ba_window: 5\n");
  put("config", "types.yaml", "train:\n  iterations: lots\nslam:\n  features: [1, 2]\nnode: 3\n");
  put("config", "knn.yaml", "train:\n  init:\n    knn: 100000000\n");
  put("config", "unknown_section.yaml", "renderer:\n  x: 1\n");
  put("config", "numbers.yaml", "mapper:\n  floor_tolerance: .nan\nnode:\n  refine_iterations: -1e309\n");
}

void trajectory_seeds() {
  put("trajectory", "tum.txt", "# timestamp tx ty tz qx qy qz qw\n0 0 0 0 0 0 0 1\n0.1 0.1 0 0 0 0 0.0499792 0.9987503\n");
  put("trajectory", "gt_9_columns.txt", "0.0 0 1 2 3 0 0 0 1\n0.1 1 1 2 3 0 0 0 1\n");
  put("trajectory", "bom_crlf.txt", "\xEF\xBB\xBF" "0 0 0 0 0 0 0 1\r\n1 0 0 0 0 0 0 1\r\n");
  put("trajectory", "nan.txt", "0 nan 0 0 0 0 0 1\n");
  put("trajectory", "not_unit.txt", "0 0 0 0 0 0 0 2\n");
  put("trajectory", "decreasing.txt", "1 0 0 0 0 0 0 1\n0 0 0 0 0 0 0 1\n");
}

void jpeg_seeds() {
  cv::Mat img(32, 64, CV_8UC3);
  cv::randu(img, cv::Scalar::all(0), cv::Scalar::all(255));
  std::vector<unsigned char> small, big, progressive;
  cv::imencode(".jpg", cv::Mat(32, 64, CV_8UC3, cv::Scalar(40, 90, 200)), small);
  cv::imencode(".jpg", img, big, {cv::IMWRITE_JPEG_QUALITY, 98});
  cv::imencode(".jpg", img, progressive, {cv::IMWRITE_JPEG_PROGRESSIVE, 1});
  const std::string s(small.begin(), small.end()), b(big.begin(), big.end());
  put("jpeg", "valid.jpg", s);
  put("jpeg", "progressive.jpg", std::string(progressive.begin(), progressive.end()));
  put("jpeg", "zero_padded.jpg", s + std::string(200, '\0'));
  put("jpeg", "stale_tail.jpg", s + b.substr(s.size()));
  put("jpeg", "truncated.jpg", b.substr(0, b.size() / 2));
}

void checkpoint_seeds() {
  splat::MapCheckpoint c;
  c.model = small_model(2, 1);
  c.frames_consumed = 3;
  c.mapper_iterations = 10;
  c.source = "seed";
  c.metadata_json = "{\"seed\": true}";
  splat::CheckpointView v;
  v.name = "000000.png";
  v.width = 8;
  v.height = 4;
  v.image_bgr = cv::Mat(4, 8, CV_8UC3, cv::Scalar(1, 2, 3));
  v.depth_points = {Eigen::Vector3f(0, 0, 1)};
  c.views.push_back(v);
  const fs::path p = root / "checkpoint" / "valid.odgs";
  fs::create_directories(p.parent_path());
  splat::save_checkpoint(p.string(), c);
  std::ifstream in(p, std::ios::binary);
  const std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  put("checkpoint", "truncated.odgs", bytes.substr(0, bytes.size() * 2 / 3));
  std::string version = bytes;
  for (std::size_t i = 0; i + 4 < version.size() && i < 64; ++i)
    if (version.compare(i, 4, "\x01\x00\x00\x00", 4) == 0) {  // the first little-endian 1: the version
      version[i] = 9;
      break;
    }
  put("checkpoint", "future_version.odgs", version);
  // With the optional optimiser (TRST) and view (VSTA) sections.
  splat::TrainingState t;
  t.adam_steps = 5;
  for (int k = 0; k < splat::kNumParams; ++k) {
    t.adam_m[k].assign(2 * splat::kParamWidth[k], 0.25f);
    t.adam_v[k].assign(2 * splat::kParamWidth[k], 1e-4f);
  }
  t.densify.reset(2);
  t.trainer_rng = "1 2 3";  // not a whole mt19937_64 state: the mapper refuses it at restore
  t.mapper_rng = "";
  c.training = t;
  c.views[0].state = splat::CheckpointViewState{};
  const fs::path pt = root / "checkpoint" / "with_training_state.odgs";
  splat::save_checkpoint(pt.string(), c);
  // With per-view exposures (EXPO, mapper.optimise_exposure).
  splat::CheckpointExposure x;
  x.exposure.log_gain = {0.1f, -0.2f, 0.05f};
  x.fit.log_gain = {0.15f, -0.1f, 0.0f};
  x.initialised = true;
  c.views[0].exposure = x;
  splat::save_checkpoint((root / "checkpoint" / "with_exposure.odgs").string(), c);
}

// The render service's request bodies: both spellings, every output, and the refusals.
void render_request_seeds() {
  const std::string pose = R"("T_wc": {"t": [1, 2, 3], "q": [0, 0, 0.7071068, 0.7071068]})";
  put("render_request", "pinhole_depth16.json",
      "{" + pose + R"(, "camera": {"model": "pinhole", "fx": 40, "fy": 40, "cx": 32, "cy": 24, "width": 64, "height": 48}, "output": "depth16", "depth": "z", "min_alpha": 0.3})");
  put("render_request", "erp_rgb.json", "{" + pose + R"(, "camera": {"model": "erp", "width": 128}})");
  put("render_request", "compact_pinhole.json", R"({"pose": [0, 0, 0, 0, 0, 0, 1], "pinhole": [40, 41, 32, 24, 64, 48], "output": "depth32"})");
  put("render_request", "compact_rgbd.json", R"({"pose": [0, 0, 0, 0, 0, 0, 1], "pinhole": [40, 40, 32, 24, 64, 48], "output": "rgbd32", "depth": "z"})");
  put("render_request", "compact_erp_alpha.json", R"({"pose": [0, 0, 0, 0, 0, 0, 1], "erp": 64, "output": "alpha"})");
  put("render_request", "huge.json", R"({"pose": [0, 0, 0, 0, 0, 0, 1], "pinhole": [1, 1, 0, 0, 1e300, 4]})");
  put("render_request", "nan_quaternion.json", R"({"T_wc": {"t": [0, 0, 0], "q": [0, 0, 0, NaN]}, "erp": 64})");
  put("render_request", "zero_quaternion.json", R"({"pose": [0, 0, 0, 0, 0, 0, 0], "erp": 64})");
  put("render_request", "expected_depth.json", R"({"pose": [0, 0, 0, 0, 0, 0, 1], "erp": 64, "output": "depth32", "depth_statistic": "expected"})");
  put("render_request", "z_of_erp.json", R"({"pose": [0, 0, 0, 0, 0, 0, 1], "erp": 64, "output": "depth16", "depth": "z"})");
  put("render_request", "both_cameras.json", R"({"pose": [0, 0, 0, 0, 0, 0, 1], "erp": 64, "pinhole": [1, 1, 0, 0, 4, 4]})");
  put("render_request", "nested.json", std::string(2000, '[') + std::string(2000, ']'));
}

// transforms.json next to the fuzz target's images/0000.png (8x4): valid pinhole and ERP
// documents, and the structures a loader might take for granted.
void transforms_seeds() {
  const std::string m = R"([[1, 0, 0, 0.5], [0, 1, 0, 0], [0, 0, 1, 2], [0, 0, 0, 1]])";
  const std::string frames2 = R"("frames": [{"file_path": "images/0000.png", "transform_matrix": )" + m +
                              R"(}, {"file_path": "images/0000.png", "transform_matrix": )" + m + "}]";
  put("transforms", "pinhole.json",
      R"({"camera_model": "OPENCV", "fl_x": 6, "fl_y": 6, "cx": 4, "cy": 2, "w": 8, "h": 4, "k1": 0, )" + frames2 + "}");
  put("transforms", "erp.json", R"({"camera_model": "EQUIRECTANGULAR", )" + frames2 + "}");
  put("transforms", "per_frame_intrinsics.json",
      R"({"frames": [{"file_path": "images/0000.png", "fl_x": 5, "cx": 4, "cy": 2, "transform_matrix": )" + m + "}]}");
  put("transforms", "not_an_object.json", "[1, 2, 3]");
  put("transforms", "frames_of_numbers.json", R"({"frames": [1, 2]})");
  put("transforms", "file_path_list.json", R"({"camera_model": "EQUIRECTANGULAR", "frames": [{"file_path": ["a"], "transform_matrix": )" + m + "}]}");
  put("transforms", "ply_path_map.json", R"({"ply_file_path": {"a": 1}, "camera_model": "EQUIRECTANGULAR", )" + frames2 + "}");
  put("transforms", "model_list.json", R"({"camera_model": ["PINHOLE"], )" + frames2 + "}");
  put("transforms", "huge_size.json", R"({"camera_model": "EQUIRECTANGULAR", "w": 1e300, "h": 4, )" + frames2 + "}");
  put("transforms", "nan_focal.json", R"({"camera_model": "PINHOLE", "fl_x": .nan, "cx": 4, "cy": 2, )" + frames2 + "}");
  put("transforms", "shear_rotation.json", R"({"camera_model": "EQUIRECTANGULAR", "frames": [{"file_path": "images/0000.png", )"
                                           R"("transform_matrix": [[1, 0.5, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0]]}]})");
  put("transforms", "inf_translation.json", R"({"camera_model": "EQUIRECTANGULAR", "frames": [{"file_path": "images/0000.png", )"
                                            R"("transform_matrix": [[1, 0, 0, .inf], [0, 1, 0, 0], [0, 0, 1, 0]]}]})");
  put("transforms", "row_of_maps.json", R"({"camera_model": "EQUIRECTANGULAR", "frames": [{"file_path": "images/0000.png", )"
                                        R"("transform_matrix": [{"a": 1}, [0, 1, 0, 0], [0, 0, 1, 0]]}]})");
  put("transforms", "missing_image.json", R"({"camera_model": "EQUIRECTANGULAR", "frames": [{"file_path": "images/9.png", "transform_matrix": )" + m + "}]}");
}

// persp/views.txt and timestamps.txt of a two-frame log (fuzz_log_tables writes each seed as both).
void log_tables_seeds() {
  put("log_tables", "view.txt", "# file frame_id fx fy cx cy width height tx ty tz qx qy qz qw\n"
                                "front.png 0 2 2 2 2 4 4 0 0 0 0 0 0 1\nfront.png 1 2 2 2 2 4 4 0.1 0 0 0 0.7071068 0 0.7071068\n");
  put("log_tables", "view_nan_focal.txt", "front.png 0 nan 2 2 2 4 4 0 0 0 0 0 0 1\n");
  put("log_tables", "view_zero_width.txt", "front.png 0 2 2 2 2 0 4 0 0 0 0 0 0 1\n");
  put("log_tables", "view_huge_size.txt", "front.png 0 2 2 2 2 99999999999 4 0 0 0 0 0 0 1\n");
  put("log_tables", "view_fractional_size.txt", "front.png 0 2 2 2 2 4.7 4 0 0 0 0 0 0 1\n");
  put("log_tables", "view_unknown_frame.txt", "front.png 7 2 2 2 2 4 4 0 0 0 0 0 0 1\n");
  put("log_tables", "view_missing_image.txt", "back.png 0 2 2 2 2 4 4 0 0 0 0 0 0 1\n");
  put("log_tables", "view_path_escape.txt", "../images/000000.png 0 2 2 2 2 4 4 0 0 0 0 0 0 1\n");
  put("log_tables", "view_zero_quaternion.txt", "front.png 0 2 2 2 2 4 4 0 0 0 0 0 0 0\n");
  put("log_tables", "view_14_columns.txt", "front.png 0 2 2 2 2 4 4 0 0 0 0 0 1\n");
  put("log_tables", "times.txt", "# timestamp frame_id\n0.0 0\n0.1 1\n");
  put("log_tables", "times_twice.txt", "0.0 0\n0.1 0\n");
  put("log_tables", "times_decreasing.txt", "1.0 0\n0.5 1\n");
  put("log_tables", "times_inf.txt", "inf 0\n");
  put("log_tables", "times_crlf_bom.txt", "\xEF\xBB\xBF" "0 0\r\n1 1\r\n");
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: %s CORPUS_ROOT\n", argv[0]);
    return 2;
  }
  root = argv[1];
  gaussian_ply_seeds();
  point_cloud_seeds();
  config_seeds();
  trajectory_seeds();
  jpeg_seeds();
  checkpoint_seeds();
  render_request_seeds();
  transforms_seeds();
  log_tables_seeds();
  std::printf("seeds written under %s\n", root.c_str());
  return 0;
}
