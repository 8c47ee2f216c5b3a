// Gaussian .ply (INRIA layout) round trip and point-cloud reading.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <random>

#include "input_error_message.h"
#include "odgs/capture/error.h"
#include "odgs/capture/file_ops.h"
#include "odgs/capture/log_io.h"
#include "odgs/splat/init.h"
#include "odgs/splat/ply.h"

using odgs::test::input_error_message;
using namespace odgs::splat;
using ::testing::AllOf;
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

// The disk fills up while the map is saved (issue 11's injectable writer): the save fails
// naming map.ply, and the previous map still loads, bit for bit.
namespace {
std::size_t disk_left = 0;
ssize_t write_until_disk_full(int fd, const void* p, std::size_t n) {
  if (disk_left == 0) return errno = ENOSPC, -1;
  const std::size_t k = std::min(n, disk_left);
  disk_left -= k;
  return ::write(fd, p, k);
}
}  // namespace

TEST(TrainPly, DiskFullDuringASaveKeepsThePreviousMap) {
  const GaussianModel old_map = random_model(50, 3, 5), new_map = random_model(80, 3, 6);
  const std::string path = (temp_dir() / "full_disk_map.ply").string();
  save_gaussian_ply(path, old_map);
  const odgs::FileOps real = odgs::file_ops();
  for (const std::size_t room : {std::size_t(0), std::size_t(100), std::size_t(10000)}) {  // in the header, in the rows
    disk_left = room;
    odgs::ScopedFileOps full({&write_until_disk_full, real.fsync, real.rename});
    EXPECT_THAT(input_error_message([&] { save_gaussian_ply(path, new_map); }),
                AllOf(HasSubstr(path), HasSubstr("No space left on device")));
  }
  const GaussianModel r = load_gaussian_ply(path);
  ASSERT_EQ(r.size(), old_map.size());
  for (int p = 0; p < kNumParams; ++p)
    EXPECT_TRUE(bit_equal(r.buffer(static_cast<Param>(p)), old_map.buffer(static_cast<Param>(p)))) << "param " << p;
}

TEST(TrainPly, ReducedShDegreeKeepsTheLowerBandsAndShrinksTheFile) {
  const GaussianModel full = random_model(40, 3, 21);
  const std::size_t expected_row[] = {68, 104, 164, 248};  // 17 + 3 x ((d + 1)^2 - 1) floats
  for (int d = 0; d <= 3; ++d) {
    GaussianModel r = full;
    reduce_sh_degree(r, d);
    EXPECT_EQ(r.max_sh_degree, d);
    EXPECT_EQ(r.active_sh_degree, d);
    const int kept = (d + 1) * (d + 1) * 3;
    for (std::size_t i = 0; i < r.size(); ++i)
      for (int k = 0; k < kShFloats; ++k) {
        const float want = k < kept ? full.sh[i * kShFloats + k] : 0.0f;
        ASSERT_EQ(std::memcmp(&r.sh[i * kShFloats + k], &want, sizeof(float)), 0) << "degree " << d << " coefficient " << k;
      }
    for (const Param p : {Param::kMean, Param::kLogScale, Param::kQuat, Param::kOpacity})
      EXPECT_TRUE(bit_equal(r.buffer(p), full.buffer(p)));
    EXPECT_EQ(gaussian_ply_row_bytes(d), expected_row[d]);
    const std::string bytes = encode_gaussian_ply(r);
    EXPECT_EQ(bytes.size() - bytes.find("end_header\n") - 11, r.size() * expected_row[d]);
    const std::string path = (temp_dir() / ("reduced" + std::to_string(d) + ".ply")).string();
    save_gaussian_ply(path, r);
    const GaussianModel back = load_gaussian_ply(path);
    EXPECT_EQ(back.max_sh_degree, d);
    EXPECT_TRUE(bit_equal(back.sh, r.sh));
  }
  GaussianModel low = random_model(3, 1, 2);  // never raised: degree 1 stays 1
  reduce_sh_degree(low, 3);
  EXPECT_EQ(low.max_sh_degree, 1);
  EXPECT_THROW(reduce_sh_degree(low, 4), std::invalid_argument);
  EXPECT_THROW(reduce_sh_degree(low, -1), std::invalid_argument);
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
  EXPECT_THAT(input_error_message([&] { read_point_cloud((d / "missing.ply").string()); }), HasSubstr("cannot open PLY file"));
  EXPECT_THAT(input_error_message([&] { load_gaussian_ply((d / "missing.ply").string()); }), HasSubstr("missing.ply"));
  // Found by fuzzing (2026-12-23): a double coordinate beyond float's range became inf in
  // the cast to the cloud's floats.
  std::ofstream(d / "huge.ply") << "ply\nformat ascii 1.0\nelement vertex 2\nproperty float x\nproperty float y\n"
                                   "property double z\nend_header\n0 0 1\n0 0 1e300\n";
  EXPECT_THAT(input_error_message([&] { read_point_cloud((d / "huge.ply").string()); }),
              HasSubstr("vertex 1 has a non-finite coordinate or one beyond float range"));
  // Found by fuzzing: float colours above 1 (and negative signed chars) were passed on.
  std::ofstream(d / "colour.ply") << "ply\nformat ascii 1.0\nelement vertex 2\nproperty float x\nproperty float y\n"
                                     "property float z\nproperty float red\nproperty float green\nproperty float blue\n"
                                     "end_header\n0 0 0 0.5 0.5 0.5\n0 0 1 1 2.5 0\n";
  EXPECT_THAT(input_error_message([&] { read_point_cloud((d / "colour.ply").string()); }),
              HasSubstr("vertex 1 has colour green = 2.500000 outside the range of its type float"));
  std::ofstream(d / "char.ply") << "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\n"
                                   "property float z\nproperty char red\nproperty char green\nproperty char blue\n"
                                   "end_header\n0 0 0 -3 10 10\n";
  EXPECT_THAT(input_error_message([&] { read_point_cloud((d / "char.ply").string()); }), HasSubstr("colour red = -3"));
  std::ofstream(d / "ushort.ply") << "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\n"
                                     "property float z\nproperty ushort red\nproperty ushort green\nproperty ushort blue\n"
                                     "end_header\n0 0 0 65535 0 32768\n";
  const PointCloud sixteen = read_point_cloud((d / "ushort.ply").string());
  ASSERT_EQ(sixteen.rgb.size(), 1u);
  EXPECT_FLOAT_EQ(sixteen.rgb[0].x(), 1.0f);
  EXPECT_NEAR(sixteen.rgb[0].z(), 0.5f, 1e-4);
  fs::create_directories(d / "folder.ply");
  EXPECT_THAT(input_error_message([&] { read_point_cloud((d / "folder.ply").string()); }),
              HasSubstr("folder.ply: is a directory, not a PLY file"));
  EXPECT_THAT(input_error_message([&] { load_gaussian_ply((d / "folder.ply").string()); }),
              HasSubstr("is a directory, not a PLY file"));
  std::ofstream(d / "junk.ply") << "hello world\n";
  EXPECT_THAT(input_error_message([&] { read_point_cloud((d / "junk.ply").string()); }), HasSubstr("not a PLY file"));
  {
    std::ofstream f(d / "trunc.ply", std::ios::binary);
    f << "ply\nformat binary_little_endian 1.0\nelement vertex 10\nproperty float x\nproperty float y\n"
         "property float z\nend_header\n";
    const float v[3] = {1, 2, 3};
    f.write(reinterpret_cast<const char*>(v), sizeof(v));
  }
  EXPECT_THAT(input_error_message([&] { read_point_cloud((d / "trunc.ply").string()); }), HasSubstr("truncated"));
  std::ofstream(d / "nox.ply") << "ply\nformat ascii 1.0\nelement vertex 1\nproperty float y\nproperty float z\nend_header\n1 2\n";
  EXPECT_THAT(input_error_message([&] { read_point_cloud((d / "nox.ply").string()); }), HasSubstr("lacks x, y or z"));
  // A plain point cloud is not a Gaussian map.
  EXPECT_FALSE(is_gaussian_ply((d / "nox.ply").string()));
  EXPECT_THAT(input_error_message([&] { load_gaussian_ply((d / "nox.ply").string()); }), HasSubstr("Gaussian PLY must be binary"));
  // Empty point cloud: initialisation names the problem.
  std::ofstream(d / "empty.ply") << "ply\nformat ascii 1.0\nelement vertex 0\nproperty float x\nproperty float y\nproperty float z\nend_header\n";
  const PointCloud e = read_point_cloud((d / "empty.ply").string());
  EXPECT_THAT(input_error_message([&] { init_from_points(e, InitOptions{}, "empty.ply"); }), HasSubstr("empty.ply: empty point cloud"));
}

namespace {

// encode_gaussian_ply's bytes with a binary element `face` (a list property) put before
// 'vertex', holding `faces` rows of 3 and 4 indices (or declaring `declared` rows).
std::string with_face_element_first(const std::string& ply, int faces, long long declared = -1) {
  const std::size_t v = ply.find("element vertex");
  const std::size_t end = ply.find("end_header\n") + 11;
  std::string header = ply.substr(0, v) + "element face " + std::to_string(declared >= 0 ? declared : faces) +
                       "\nproperty list uchar int vertex_indices\n" + ply.substr(v, end - v);
  std::string data;
  for (int f = 0; f < faces; ++f) {
    const unsigned char n = f % 2 ? 4 : 3;
    data.push_back(static_cast<char>(n));
    for (int k = 0; k < n; ++k) {
      const std::int32_t idx = f * 7 + k;
      data.append(reinterpret_cast<const char*>(&idx), 4);
    }
  }
  return header + data + ply.substr(end);
}

void write_file(const fs::path& p, const std::string& s) { std::ofstream(p, std::ios::binary) << s; }

}  // namespace

// Issue 11: a list element before 'vertex' used to give a wrapped offset (segfault, or a
// silently misaligned map); NaN / Inf used to be read and written back.
TEST(TrainPly, ListElementsBeforeVertexAreSkippedExactly) {
  const fs::path d = temp_dir();
  const GaussianModel m = random_model(50, 3, 5);
  write_file(d / "faces.ply", with_face_element_first(encode_gaussian_ply(m), 5));
  const GaussianModel back = load_gaussian_ply((d / "faces.ply").string());
  for (int p = 0; p < kNumParams; ++p)
    EXPECT_TRUE(bit_equal(back.buffer(static_cast<Param>(p)), m.buffer(static_cast<Param>(p)))) << "family " << p;
  // A list element that claims more rows than the file holds is refused, not read past the end.
  write_file(d / "faces_huge.ply", with_face_element_first(encode_gaussian_ply(m), 5, 1000));
  EXPECT_THAT(input_error_message([&] { load_gaussian_ply((d / "faces_huge.ply").string()); }), HasSubstr("truncated"));
  // ... and one that claims more rows than the file has bytes is refused at its header line.
  write_file(d / "faces_huger.ply", with_face_element_first(encode_gaussian_ply(m), 5, 100000));
  EXPECT_THAT(input_error_message([&] { load_gaussian_ply((d / "faces_huger.ply").string()); }),
              HasSubstr("element 'face' declares 100000 rows"));
  // A point cloud behind a list element reads too.
  std::string pc = "ply\nformat binary_little_endian 1.0\nelement face 1\nproperty list uchar int vertex_indices\n"
                   "element vertex 2\nproperty float x\nproperty float y\nproperty float z\nend_header\n";
  pc.push_back(2);
  for (std::int32_t k : {7, 9}) pc.append(reinterpret_cast<const char*>(&k), 4);
  for (float f : {1.0f, 2.0f, 3.0f, 4.0f, 5.0f, 6.0f}) pc.append(reinterpret_cast<const char*>(&f), 4);
  write_file(d / "pc_faces.ply", pc);
  const PointCloud c = read_point_cloud((d / "pc_faces.ply").string());
  ASSERT_EQ(c.xyz.size(), 2u);
  EXPECT_EQ(c.xyz[1], Eigen::Vector3f(4, 5, 6));
}

TEST(TrainPly, SizesTheFileCannotHoldAreRefusedBeforeAllocating) {
  const fs::path d = temp_dir();
  for (const char* count : {"9223372036854775807", "4000000000"}) {
    write_file(d / "huge.ply", std::string("ply\nformat binary_little_endian 1.0\nelement vertex ") + count +
                                   "\nproperty float x\nproperty float y\nproperty float z\nend_header\n1234");
    EXPECT_THAT(input_error_message([&] { read_point_cloud((d / "huge.ply").string()); }), HasSubstr("rows, more than the file"))
        << count;
  }
  // Within the file size but more ASCII values than it can hold.
  write_file(d / "ascii.ply", "ply\nformat ascii 1.0\nelement vertex 40\nproperty float x\nproperty float y\n"
                              "property float z\nend_header\n" + std::string(100, ' '));
  EXPECT_THAT(input_error_message([&] { read_point_cloud((d / "ascii.ply").string()); }), HasSubstr("truncated"));
}

TEST(TrainPly, NonFiniteValuesAreRefusedOnReadAndWrite) {
  const fs::path d = temp_dir();
  const float bad[] = {std::numeric_limits<float>::quiet_NaN(), std::numeric_limits<float>::infinity()};
  for (int p = 0; p < kNumParams; ++p) {
    for (const float b : bad) {
      GaussianModel m = random_model(10, 1, 3);
      m.buffer(static_cast<Param>(p))[kParamWidth[p] * 7] = b;  // Gaussian 7
      EXPECT_THROW(encode_gaussian_ply(m), std::invalid_argument) << "family " << p;
      EXPECT_THAT(first_nonfinite(m), HasSubstr("Gaussian 7"));
      // The same bytes written past the guard are refused by the reader.
      std::string bytes = encode_gaussian_ply(random_model(10, 1, 3));
      const std::string header = bytes.substr(0, bytes.find("end_header\n") + 11);
      // Find where that float is stored (a marker value) and patch the NaN / Inf in.
      GaussianModel probe = random_model(10, 1, 3);
      const float marker = 1234.5f;
      probe.buffer(static_cast<Param>(p))[kParamWidth[p] * 7] = marker;
      const std::string pb = encode_gaussian_ply(probe);
      std::size_t at = std::string::npos;
      for (std::size_t o = header.size(); o + 4 <= pb.size(); o += 4)
        if (std::memcmp(pb.data() + o, &marker, 4) == 0) at = o;
      ASSERT_NE(at, std::string::npos);
      std::memcpy(&bytes[at], &b, 4);
      write_file(d / "nan.ply", bytes);
      EXPECT_THAT(input_error_message([&] { load_gaussian_ply((d / "nan.ply").string()); }),
                  AllOf(HasSubstr("Gaussian 7"), HasSubstr("non-finite")))
          << "family " << p;
    }
  }
}

// The pixel density the map was fitted at travels in a header comment (other readers skip
// it), to the last bit of the double; a map without it reads as unknown (0); a comment that
// names it without a positive number is refused with its line.
TEST(TrainPly, FittedPixelsPerRadianRoundTripsInAComment) {
  GaussianModel m = random_model(3, 0, 21);
  const std::string plain = encode_gaussian_ply(m);
  EXPECT_EQ(plain.find("comment"), std::string::npos);
  m.fitted_pixels_per_radian = 512 / (2 * 3.14159265358979323846);
  const std::string path = (temp_dir() / "fitted.ply").string();
  save_gaussian_ply(path, m);
  const GaussianModel r = load_gaussian_ply(path);
  EXPECT_EQ(r.fitted_pixels_per_radian, m.fitted_pixels_per_radian);  // exactly
  EXPECT_TRUE(bit_equal(r.mean, m.mean));
  const std::string data = encode_gaussian_ply(m);
  EXPECT_THAT(data.substr(0, data.find("end_header")), HasSubstr("format binary_little_endian 1.0\ncomment odgs fitted_pixels_per_radian 81.48733086305"));
  EXPECT_EQ(data.size(), plain.size() + data.find("element") - plain.find("element"));  // one header line more
  const std::string plain_path = (temp_dir() / "plain.ply").string();
  odgs::write_file_atomic(plain_path, plain);
  EXPECT_EQ(load_gaussian_ply(plain_path).fitted_pixels_per_radian, 0.0);
  for (const char* bad : {"-3", "nan", "lots", ""}) {
    std::string b = data;
    const std::size_t at = b.find("81.48");
    b.replace(at, b.find('\n', at) - at, bad);
    const std::string bad_path = (temp_dir() / "bad_fitted.ply").string();
    odgs::write_file_atomic(bad_path, b);
    EXPECT_THAT(input_error_message([&] { load_gaussian_ply(bad_path); }),
                AllOf(HasSubstr("bad_fitted.ply:3"), HasSubstr("needs a positive number")))
        << bad;
  }
  // Other comments are still skipped.
  std::string other = plain;
  other.insert(other.find("element"), "comment made by someone else\n");
  odgs::write_file_atomic(plain_path, other);
  EXPECT_EQ(load_gaussian_ply(plain_path).size(), 3u);
}
