#pragma once
// PLY files: Gaussian maps in the INRIA 3DGS layout (binary little endian, all float:
// x y z nx ny nz f_dc_0..2 f_rest_0..(3*(K-1)-1) opacity scale_0..2 rot_0..3, raw
// pre-activation values, f_rest channel-major) and plain point clouds (ASCII or binary,
// x y z with optional red green blue) for initialisation.
#include <Eigen/Core>
#include <string>
#include <vector>

#include "odgs/splat/gaussian_model.h"

namespace odgs::splat {

// "" when every parameter of `model` is finite, else which Gaussian and parameter is not.
std::string first_nonfinite(const GaussianModel& model);
// Serialises `model` with max_sh_degree's f_rest count (45 for degree 3). Bit-exact:
// load_gaussian_ply(save) reproduces every float. Throws std::invalid_argument for a model
// with a non-finite parameter (a map is never written with NaN or Inf in it).
std::string encode_gaussian_ply(const GaussianModel& model);
// Bytes per Gaussian of encode_gaussian_ply at an SH degree: 248 at degree 3, 68 at 0.
std::size_t gaussian_ply_row_bytes(int sh_degree);
// Atomic write (temp file + fsync + rename).
void save_gaussian_ply(const std::string& path, const GaussianModel& model);
// Throws InputError naming the file and the problem (missing property, truncated, a
// non-finite value, sizes the file cannot hold). Elements before 'vertex' (also with list
// properties, e.g. 'face') are skipped. max_sh_degree (and active_sh_degree) come from the
// file's f_rest count.
GaussianModel load_gaussian_ply(const std::string& path);
// True when the file's header has the INRIA Gaussian properties (f_dc_0, opacity, ...).
bool is_gaussian_ply(const std::string& path);

struct PointCloud {
  std::vector<Eigen::Vector3f> xyz;
  std::vector<Eigen::Vector3f> rgb;  // [0, 1]; empty when the file has no colour
  bool has_color() const { return !rgb.empty(); }
};

// Reads the vertex element of an ASCII or binary (little/big endian) PLY: x y z
// (float/double) and, when present, red green blue (uchar 0..255 or float 0..1). Other
// properties are skipped. Throws InputError on a missing/unreadable file, a missing
// coordinate property, truncated data or non-finite coordinates.
PointCloud read_point_cloud(const std::string& path);

}  // namespace odgs::splat
