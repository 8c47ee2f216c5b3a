// Gaussian .ply (INRIA layout) round trip and point-cloud reading.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cstring>
#include <filesystem>
#include <fstream>
#include <random>

#include "odgs/capture/error.h"
#include "odgs/splat/init.h"
#include "odgs/splat/ply.h"

using namespace odgs::splat;
using ::testing::HasSubstr;
namespace fs = std::filesystem;

namespace {

fs::path temp_dir() {
  const fs::path d = fs::temp_directory_path() / ("odgs_train_ply_" + std::to_string(::getpid()));
  fs::create_directories(d);
  return d;
}

GaussianModel random_model(std::size_t n, int degree, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<float> g(0.0f, 3.0f);
  GaussianModel m;
  m.max_sh_degree = degree;
  m.active_sh_degree = degree;
  m.resize(n);
  const int coeffs = (degree + 1) * (degree + 1);
  for (int p = 0; p < kNumParams; ++p)
    for (auto& v : m.buffer(static_cast<Param>(p))) v = g(rng);
  for (std::size_t i = 0; i < n; ++i)  // coefficients above the degree are not stored
    for (int k = coeffs * 3; k < kShFloats; ++k) m.sh[i * kShFloats + k] = 0.0f;
  m.mean[0] = -0.0f;
  m.opacity[0] = 1e-38f;  // denormal-adjacent values survive too
  return m;
}

bool bit_equal(const std::vector<float>& a, const std::vector<float>& b) {
  return a.size() == b.size() && std::memcmp(a.data(), b.data(), a.size() * sizeof(float)) == 0;
}

std::string error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const odgs::InputError& e) {
    return e.what();
  }
  return "";
}

}  // namespace

TEST(TrainPly, RoundTripIsBitExact) {
  for (const int degree : {3, 1, 0}) {
    const GaussianModel m = random_model(57, degree, 11 + degree);
    const std::string path = (temp_dir() / ("map" + std::to_string(degree) + ".ply")).string();
    save_gaussian_ply(path, m);
    EXPECT_TRUE(is_gaussian_ply(path));
    const GaussianModel r = load_gaussian_ply(path);
    EXPECT_EQ(r.size(), m.size());
    EXPECT_EQ(r.max_sh_degree, degree);
    for (int p = 0; p < kNumParams; ++p)
      EXPECT_TRUE(bit_equal(r.buffer(static_cast<Param>(p)), m.buffer(static_cast<Param>(p)))) << "param " << p;
    EXPECT_EQ(fs::file_size(path) - encode_gaussian_ply(m).find("end_header\n") - 11,
              m.size() * (17 + ((degree + 1) * (degree + 1) - 1) * 3) * 4);
  }
}

TEST(TrainPly, HeaderFollowsInriaLayout) {
  GaussianModel m = random_model(2, 3, 5);
  const std::string data = encode_gaussian_ply(m);
  const std::string header = data.substr(0, data.find("end_header"));
  EXPECT_THAT(header, HasSubstr("format binary_little_endian 1.0\nelement vertex 2\nproperty float x\nproperty float y\n"
                                "property float z\nproperty float nx\nproperty float ny\nproperty float nz\n"
                                "property float f_dc_0\nproperty float f_dc_1\nproperty float f_dc_2\n"
                                "property float f_rest_0\n"));
  EXPECT_THAT(header, HasSubstr("property float f_rest_44\nproperty float opacity\nproperty float scale_0\n"
                                "property float scale_1\nproperty float scale_2\nproperty float rot_0\n"
                                "property float rot_1\nproperty float rot_2\nproperty float rot_3\n"));
  // f_rest is channel-major: f_rest_0..14 are red, f_rest_15 is the first green coefficient.
  const std::size_t body = data.find("end_header\n") + 11;
  float row[62];
  std::memcpy(row, data.data() + body, sizeof(row));
  EXPECT_EQ(row[9], m.sh[1 * 3 + 0]);    // f_rest_0 = coefficient 1, red
  EXPECT_EQ(row[9 + 15], m.sh[1 * 3 + 1]);  // f_rest_15 = coefficient 1, green
  EXPECT_EQ(row[9 + 30 + 14], m.sh[15 * 3 + 2]);  // f_rest_44 = coefficient 15, blue
  EXPECT_EQ(row[54], m.opacity[0]);
  EXPECT_EQ(row[58], m.quat[0]);  // rot_0 = w
}

TEST(TrainPly, ReadsAsciiAndBinaryPointClouds) {
  const fs::path d = temp_dir();
  {
    std::ofstream f(d / "a.ply");
    f << "ply\nformat ascii 1.0\ncomment test\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n"
         "property float intensity\nproperty uchar red\nproperty uchar green\nproperty uchar blue\nend_header\n"
         "0 0 0 7 255 0 0\n1 0 0 7 0 255 0\n0 2 0 7 0 0 51\n";
  }
  PointCloud a = read_point_cloud((d / "a.ply").string());
  ASSERT_EQ(a.xyz.size(), 3u);
  ASSERT_TRUE(a.has_color());
  EXPECT_FLOAT_EQ(a.xyz[2].y(), 2.0f);
  EXPECT_FLOAT_EQ(a.rgb[0].x(), 1.0f);
  EXPECT_FLOAT_EQ(a.rgb[2].z(), 0.2f);
  {
    std::ofstream f(d / "b.ply", std::ios::binary);
    f << "ply\nformat binary_little_endian 1.0\nelement vertex 2\nproperty double x\nproperty double y\n"
         "property double z\nend_header\n";
    const double v[6] = {1, 2, 3, -4, 5.5, 6};
    f.write(reinterpret_cast<const char*>(v), sizeof(v));
  }
  PointCloud b = read_point_cloud((d / "b.ply").string());
  ASSERT_EQ(b.xyz.size(), 2u);
  EXPECT_FALSE(b.has_color());
  EXPECT_FLOAT_EQ(b.xyz[1].x(), -4.0f);
  EXPECT_FLOAT_EQ(b.xyz[1].y(), 5.5f);
}

TEST(TrainPly, BadFilesGiveClearErrors) {
  const fs::path d = temp_dir();
  EXPECT_THAT(error_of([&] { read_point_cloud((d / "missing.ply").string()); }), HasSubstr("cannot open PLY file"));
  EXPECT_THAT(error_of([&] { load_gaussian_ply((d / "missing.ply").string()); }), HasSubstr("missing.ply"));
  std::ofstream(d / "junk.ply") << "hello world\n";
  EXPECT_THAT(error_of([&] { read_point_cloud((d / "junk.ply").string()); }), HasSubstr("not a PLY file"));
  {
    std::ofstream f(d / "trunc.ply", std::ios::binary);
    f << "ply\nformat binary_little_endian 1.0\nelement vertex 10\nproperty float x\nproperty float y\n"
         "property float z\nend_header\n";
    const float v[3] = {1, 2, 3};
    f.write(reinterpret_cast<const char*>(v), sizeof(v));
  }
  EXPECT_THAT(error_of([&] { read_point_cloud((d / "trunc.ply").string()); }), HasSubstr("truncated"));
  std::ofstream(d / "nox.ply") << "ply\nformat ascii 1.0\nelement vertex 1\nproperty float y\nproperty float z\nend_header\n1 2\n";
  EXPECT_THAT(error_of([&] { read_point_cloud((d / "nox.ply").string()); }), HasSubstr("lacks x, y or z"));
  // A plain point cloud is not a Gaussian map.
  EXPECT_FALSE(is_gaussian_ply((d / "nox.ply").string()));
  EXPECT_THAT(error_of([&] { load_gaussian_ply((d / "nox.ply").string()); }), HasSubstr("Gaussian PLY must be binary"));
  // Empty point cloud: initialisation names the problem.
  std::ofstream(d / "empty.ply") << "ply\nformat ascii 1.0\nelement vertex 0\nproperty float x\nproperty float y\nproperty float z\nend_header\n";
  const PointCloud e = read_point_cloud((d / "empty.ply").string());
  EXPECT_THAT(error_of([&] { init_from_points(e, InitOptions{}, "empty.ply"); }), HasSubstr("empty.ply: empty point cloud"));
}
