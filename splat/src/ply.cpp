#include "odgs/splat/ply.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "odgs/capture/error.h"
#include "odgs/capture/log_io.h"

namespace odgs::splat {

namespace {

enum class PlyFormat { kAscii, kBinaryLE, kBinaryBE };

struct PlyProperty {
  std::string name;
  std::string type;  // scalar type ("float", "uchar" ...), or the item type of a list
  int size = 0;      // bytes in binary files; -1 for a list
  std::string count_type;  // lists only: the type of the item count
};

struct PlyElement {
  std::string name;
  std::size_t count = 0;
  std::vector<PlyProperty> props;
  int find(const std::string& n) const {
    for (std::size_t i = 0; i < props.size(); ++i)
      if (props[i].name == n) return static_cast<int>(i);
    return -1;
  }
};

// The comment that carries GaussianModel::fitted_pixels_per_radian (other readers skip it).
constexpr const char* kFittedComment = "odgs fitted_pixels_per_radian";

struct PlyHeader {
  PlyFormat format = PlyFormat::kAscii;
  double fitted_pixels_per_radian = 0.0;  // 0: the file does not say
  std::vector<PlyElement> elements;
  std::size_t data_offset = 0;
};

int type_size(const std::string& t) {
  if (t == "char" || t == "uchar" || t == "int8" || t == "uint8") return 1;
  if (t == "short" || t == "ushort" || t == "int16" || t == "uint16") return 2;
  if (t == "int" || t == "uint" || t == "float" || t == "int32" || t == "uint32" || t == "float32") return 4;
  if (t == "double" || t == "float64") return 8;
  return 0;
}

std::string read_file(const std::string& path) {
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec)) throw InputError(path, 0, "is a directory, not a PLY file");
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(path, 0, "cannot open PLY file");
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

PlyHeader parse_header(const std::string& path, const std::string& data) {
  if (data.compare(0, 3, "ply") != 0) throw InputError(path, 1, "not a PLY file (missing 'ply' magic)");
  PlyHeader h;
  std::size_t pos = 0;
  int line_no = 0;
  bool have_format = false;
  while (true) {
    const std::size_t eol = data.find('\n', pos);
    if (eol == std::string::npos) throw InputError(path, line_no + 1, "PLY header has no end_header");
    std::string line = data.substr(pos, eol - pos);
    if (!line.empty() && line.back() == '\r') line.pop_back();
    pos = eol + 1;
    ++line_no;
    std::istringstream ls(line);
    std::string key;
    ls >> key;
    if (key == "comment") {
      std::string who, what;
      ls >> who >> what;
      if (who + " " + what == kFittedComment) {
        double v = 0.0;
        if (!(ls >> v) || !std::isfinite(v) || !(v > 0))
          throw InputError(path, line_no, std::string("'comment ") + kFittedComment + "' needs a positive number");
        h.fitted_pixels_per_radian = v;
      }
      continue;
    }
    if (key == "ply" || key == "obj_info" || key.empty()) continue;
    if (key == "end_header") break;
    if (key == "format") {
      std::string f;
      ls >> f;
      if (f == "ascii") h.format = PlyFormat::kAscii;
      else if (f == "binary_little_endian") h.format = PlyFormat::kBinaryLE;
      else if (f == "binary_big_endian") h.format = PlyFormat::kBinaryBE;
      else throw InputError(path, line_no, "unknown PLY format '" + f + "'");
      have_format = true;
    } else if (key == "element") {
      PlyElement e;
      long long count = -1;
      ls >> e.name >> count;
      if (count < 0) throw InputError(path, line_no, "bad element line '" + line + "'");
      // Every row takes at least one byte of the file: a count above the file size is a lie
      // (checked exactly, per format, when the element is read).
      if (static_cast<unsigned long long>(count) > data.size())
        throw InputError(path, line_no, "element '" + e.name + "' declares " + std::to_string(count) +
                                            " rows, more than the file's " + std::to_string(data.size()) + " bytes");
      e.count = static_cast<std::size_t>(count);
      h.elements.push_back(e);
    } else if (key == "property") {
      if (h.elements.empty()) throw InputError(path, line_no, "property before any element");
      PlyProperty p;
      ls >> p.type;
      if (p.type == "list") {
        ls >> p.count_type >> p.type >> p.name;
        p.size = -1;
        if (type_size(p.count_type) == 0 || type_size(p.type) == 0 || p.count_type == "float" ||
            p.count_type == "float32" || p.count_type == "double" || p.count_type == "float64")
          throw InputError(path, line_no, "bad list property line '" + line + "'");
      } else {
        ls >> p.name;
        p.size = type_size(p.type);
        if (p.size == 0) throw InputError(path, line_no, "unknown property type '" + p.type + "'");
      }
      h.elements.back().props.push_back(p);
    } else {
      throw InputError(path, line_no, "unexpected PLY header line '" + line + "'");
    }
  }
  if (!have_format) throw InputError(path, 0, "PLY header has no format line");
  h.data_offset = pos;
  return h;
}

double read_binary_scalar(const char* p, const std::string& type, bool big_endian) {
  char buf[8];
  const int n = type_size(type);
  std::memcpy(buf, p, n);
  if (big_endian) std::reverse(buf, buf + n);
  if (type == "float" || type == "float32") { float v; std::memcpy(&v, buf, 4); return v; }
  if (type == "double" || type == "float64") { double v; std::memcpy(&v, buf, 8); return v; }
  if (type == "uchar" || type == "uint8") return static_cast<unsigned char>(buf[0]);
  if (type == "char" || type == "int8") return static_cast<signed char>(buf[0]);
  if (type == "short" || type == "int16") { std::int16_t v; std::memcpy(&v, buf, 2); return v; }
  if (type == "ushort" || type == "uint16") { std::uint16_t v; std::memcpy(&v, buf, 2); return v; }
  if (type == "int" || type == "int32") { std::int32_t v; std::memcpy(&v, buf, 4); return v; }
  std::uint32_t v;
  std::memcpy(&v, buf, 4);
  return v;
}

// Bytes of one binary row of `e` at `p` (lists read their counts), bounds-checked against
// `end`; throws InputError when the row runs past the end of the file.
std::size_t binary_row_bytes(const std::string& path, const PlyElement& e, std::size_t row_index, const char* p,
                             const char* end, bool big_endian) {
  std::size_t n = 0;
  for (const auto& prop : e.props) {
    if (prop.size >= 0) {
      n += static_cast<std::size_t>(prop.size);
      continue;
    }
    const std::size_t cs = static_cast<std::size_t>(type_size(prop.count_type));
    if (static_cast<std::size_t>(end - p) < n + cs)
      throw InputError(path, 0, "truncated: element '" + e.name + "' row " + std::to_string(row_index) +
                                    " runs past the end of the file");
    const double count = read_binary_scalar(p + n, prop.count_type, big_endian);
    if (!(count >= 0)) throw InputError(path, 0, "element '" + e.name + "' row " + std::to_string(row_index) +
                                                     ": negative list count in '" + prop.name + "'");
    n += cs + static_cast<std::size_t>(count) * static_cast<std::size_t>(type_size(prop.type));
  }
  if (static_cast<std::size_t>(end - p) < n)
    throw InputError(path, 0, "truncated: element '" + e.name + "' row " + std::to_string(row_index) +
                                  " runs past the end of the file");
  return n;
}

// Byte offset of the data of element `target` in a binary file: the elements before it are
// walked row by row when they hold lists (their size is in the data), else skipped whole.
std::size_t binary_element_offset(const std::string& path, const std::string& data, const PlyHeader& h,
                                  const PlyElement* target) {
  std::size_t offset = h.data_offset;
  const bool be = h.format == PlyFormat::kBinaryBE;
  const char* end = data.data() + data.size();
  for (const auto& e : h.elements) {
    if (&e == target) return offset;
    bool has_list = false;
    std::size_t row = 0;
    for (const auto& p : e.props) {
      has_list = has_list || p.size < 0;
      if (p.size >= 0) row += static_cast<std::size_t>(p.size);
    }
    if (!has_list) {
      const std::size_t left = data.size() - std::min(offset, data.size());
      if (row > 0 && e.count > left / row)
        throw InputError(path, 0, "truncated: element '" + e.name + "' declares " + std::to_string(e.count) + " rows of " +
                                      std::to_string(row) + " bytes, " + std::to_string(left) + " bytes left");
      offset += row * e.count;
      continue;
    }
    for (std::size_t i = 0; i < e.count; ++i) offset += binary_row_bytes(path, e, i, data.data() + offset, end, be);
  }
  throw std::logic_error("binary_element_offset: element not in header");
}

// Returns the vertex element's rows as doubles (row-major, props.size() per row).
std::vector<double> read_vertex_rows(const std::string& path, const std::string& data, const PlyHeader& h,
                                     const PlyElement** vertex_out) {
  for (const auto& e : h.elements) {
    const bool is_vertex = e.name == "vertex";
    if (!is_vertex) {
      if (h.format == PlyFormat::kAscii) throw InputError(path, 0, "element '" + e.name + "' before 'vertex' is not supported");
      continue;
    }
    for (const auto& p : e.props)
      if (p.size < 0) throw InputError(path, 0, "list property '" + p.name + "' in element 'vertex' is not supported");
    *vertex_out = &e;
    const std::size_t np = e.props.size();
    if (np == 0) throw InputError(path, 0, "element 'vertex' has no properties");
    const std::size_t offset = h.format == PlyFormat::kAscii ? h.data_offset : binary_element_offset(path, data, h, &e);
    // Sizes before allocating: binary rows are exact, an ASCII value takes >= 2 bytes.
    const std::size_t left = data.size() - std::min(offset, data.size());
    std::size_t row_bytes = 0;
    for (const auto& p : e.props) row_bytes += static_cast<std::size_t>(p.size);
    if (h.format == PlyFormat::kAscii ? e.count > left / (2 * np) : e.count > left / row_bytes)
      throw InputError(path, 0, "truncated: header declares " + std::to_string(e.count) + " vertices, the file has " +
                                    std::to_string(left) + " data bytes");
    std::vector<double> rows(np * e.count);
    if (h.format == PlyFormat::kAscii) {
      std::istringstream in(data.substr(offset));
      for (std::size_t i = 0; i < e.count; ++i)
        for (std::size_t k = 0; k < np; ++k)
          if (!(in >> rows[i * np + k]))
            throw InputError(path, 0, "vertex " + std::to_string(i) + ": truncated or non-numeric ASCII data");
    } else {
      std::size_t row = 0;
      for (const auto& p : e.props) row += p.size;
      if (data.size() < offset + row * e.count)
        throw InputError(path, 0, "truncated: header declares " + std::to_string(e.count) + " vertices of " +
                                      std::to_string(row) + " bytes, file has " + std::to_string(data.size() - offset) +
                                      " data bytes");
      const bool be = h.format == PlyFormat::kBinaryBE;
      for (std::size_t i = 0; i < e.count; ++i) {
        const char* p = data.data() + offset + i * row;
        for (std::size_t k = 0; k < np; ++k) {
          rows[i * np + k] = read_binary_scalar(p, e.props[k].type, be);
          p += e.props[k].size;
        }
      }
    }
    return rows;
  }
  throw InputError(path, 0, "PLY has no 'vertex' element");
}

int sh_degree_for_rest(int rest, const std::string& path) {
  for (int d = 0; d <= kMaxShDegree; ++d)
    if (((d + 1) * (d + 1) - 1) * 3 == rest) return d;
  throw InputError(path, 0, "unsupported number of f_rest properties: " + std::to_string(rest) + " (0, 9, 24 or 45)");
}

}  // namespace

std::string first_nonfinite(const GaussianModel& m) {
  static const char* names[] = {"position", "log-scale", "rotation", "opacity", "colour (SH)"};
  for (int p = 0; p < kNumParams; ++p) {
    const auto& buf = m.buffer(static_cast<Param>(p));
    const std::size_t w = kParamWidth[p];
    for (std::size_t j = 0; j < buf.size(); ++j)
      if (!std::isfinite(buf[j]))
        return "Gaussian " + std::to_string(j / w) + " has a non-finite " + names[p] + " value (" +
               std::to_string(buf[j]) + ")";
  }
  return "";
}

std::size_t gaussian_ply_row_bytes(int sh_degree) {
  const int coeffs = (sh_degree + 1) * (sh_degree + 1);
  return (9 + (coeffs - 1) * 3 + 8) * sizeof(float);  // x y z n(3) dc(3), f_rest, opacity scale(3) rot(4)
}

std::string encode_gaussian_ply(const GaussianModel& model) {
  if (!model.consistent()) throw std::invalid_argument("encode_gaussian_ply: inconsistent model buffers");
  if (const std::string bad = first_nonfinite(model); !bad.empty())
    throw std::invalid_argument("encode_gaussian_ply: refusing to write a non-finite map: " + bad);
  const int deg = model.max_sh_degree;
  const int coeffs = (deg + 1) * (deg + 1);
  const int rest = (coeffs - 1) * 3;
  std::ostringstream h;
  h << "ply\nformat binary_little_endian 1.0\n";
  if (model.fitted_pixels_per_radian > 0) {
    h.precision(17);  // round trip of the double
    h << "comment " << kFittedComment << " " << model.fitted_pixels_per_radian << "\n";
  }
  h << "element vertex " << model.size() << "\n";
  for (const char* n : {"x", "y", "z", "nx", "ny", "nz", "f_dc_0", "f_dc_1", "f_dc_2"}) h << "property float " << n << "\n";
  for (int i = 0; i < rest; ++i) h << "property float f_rest_" << i << "\n";
  for (const char* n : {"opacity", "scale_0", "scale_1", "scale_2", "rot_0", "rot_1", "rot_2", "rot_3"})
    h << "property float " << n << "\n";
  h << "end_header\n";
  std::string out = h.str();
  const std::size_t row_floats = gaussian_ply_row_bytes(deg) / sizeof(float);
  std::vector<float> row(row_floats);
  const std::size_t header = out.size();
  out.resize(header + model.size() * row_floats * 4);
  char* dst = &out[header];
  for (std::size_t i = 0; i < model.size(); ++i) {
    std::size_t k = 0;
    for (int a = 0; a < 3; ++a) row[k++] = model.mean[i * 3 + a];
    for (int a = 0; a < 3; ++a) row[k++] = 0.0f;
    const float* sh = &model.sh[i * kShFloats];
    for (int c = 0; c < 3; ++c) row[k++] = sh[c];
    for (int c = 0; c < 3; ++c)
      for (int j = 1; j < coeffs; ++j) row[k++] = sh[j * 3 + c];
    row[k++] = model.opacity[i];
    for (int a = 0; a < 3; ++a) row[k++] = model.log_scale[i * 3 + a];
    for (int a = 0; a < 4; ++a) row[k++] = model.quat[i * 4 + a];
    std::memcpy(dst, row.data(), row_floats * 4);  // x86-64 is little endian
    dst += row_floats * 4;
  }
  return out;
}

void save_gaussian_ply(const std::string& path, const GaussianModel& model) {
  write_file_atomic(path, encode_gaussian_ply(model));
}

bool is_gaussian_ply(const std::string& path) {
  const std::string data = read_file(path);
  const PlyHeader h = parse_header(path, data);
  for (const auto& e : h.elements)
    if (e.name == "vertex") return e.find("f_dc_0") >= 0 && e.find("opacity") >= 0 && e.find("rot_0") >= 0;
  return false;
}

GaussianModel load_gaussian_ply(const std::string& path) {
  const std::string data = read_file(path);
  const PlyHeader h = parse_header(path, data);
  if (h.format != PlyFormat::kBinaryLE) throw InputError(path, 0, "Gaussian PLY must be binary_little_endian");
  const PlyElement* vertex = nullptr;
  for (const auto& e : h.elements)
    if (e.name == "vertex") vertex = &e;
  if (!vertex) throw InputError(path, 0, "PLY has no 'vertex' element");
  int rest = 0;
  while (vertex->find("f_rest_" + std::to_string(rest)) >= 0) ++rest;
  const int deg = sh_degree_for_rest(rest, path);
  std::vector<int> idx;
  auto need = [&](const std::string& n) {
    const int i = vertex->find(n);
    if (i < 0) throw InputError(path, 0, "Gaussian PLY lacks property '" + n + "'");
    if (vertex->props[i].type != "float" && vertex->props[i].type != "float32")
      throw InputError(path, 0, "property '" + n + "' must be float, is " + vertex->props[i].type);
    return i;
  };
  const int coeffs = (deg + 1) * (deg + 1);
  for (const char* n : {"x", "y", "z", "f_dc_0", "f_dc_1", "f_dc_2"}) idx.push_back(need(n));
  for (int i = 0; i < rest; ++i) idx.push_back(need("f_rest_" + std::to_string(i)));
  for (const char* n : {"opacity", "scale_0", "scale_1", "scale_2", "rot_0", "rot_1", "rot_2", "rot_3"})
    idx.push_back(need(n));
  // Byte offsets of each property inside a row (floats read bit-exactly, no double round trip).
  std::vector<std::size_t> offs(vertex->props.size());
  std::size_t row = 0;
  for (std::size_t k = 0; k < vertex->props.size(); ++k) {
    if (vertex->props[k].size < 0) throw InputError(path, 0, "list properties are not supported in a Gaussian PLY");
    offs[k] = row;
    row += vertex->props[k].size;
  }
  const std::size_t offset = binary_element_offset(path, data, h, vertex);
  if (vertex->count > (data.size() - std::min(offset, data.size())) / row)
    throw InputError(path, 0, "truncated: header declares " + std::to_string(vertex->count) + " Gaussians of " +
                                  std::to_string(row) + " bytes, the file has " +
                                  std::to_string(data.size() - std::min(offset, data.size())) + " data bytes");
  GaussianModel m;
  m.max_sh_degree = deg;
  m.fitted_pixels_per_radian = h.fitted_pixels_per_radian;
  m.active_sh_degree = deg;
  m.resize(vertex->count);
  auto get = [&](std::size_t i, int prop) {
    float v;
    std::memcpy(&v, data.data() + offset + i * row + offs[prop], 4);
    return v;
  };
  for (std::size_t i = 0; i < vertex->count; ++i) {
    std::size_t k = 0;
    for (int a = 0; a < 3; ++a) m.mean[i * 3 + a] = get(i, idx[k++]);
    float* sh = &m.sh[i * kShFloats];
    for (int c = 0; c < 3; ++c) sh[c] = get(i, idx[k++]);
    for (int c = 0; c < 3; ++c)
      for (int j = 1; j < coeffs; ++j) sh[j * 3 + c] = get(i, idx[k++]);
    m.opacity[i] = get(i, idx[k++]);
    for (int a = 0; a < 3; ++a) m.log_scale[i * 3 + a] = get(i, idx[k++]);
    for (int a = 0; a < 4; ++a) m.quat[i * 4 + a] = get(i, idx[k++]);
  }
  // A NaN or Inf renders as nothing and trains into more NaN: refuse it, naming the place.
  if (const std::string bad = first_nonfinite(m); !bad.empty()) throw InputError(path, 0, bad);
  return m;
}

PointCloud read_point_cloud(const std::string& path) {
  const std::string data = read_file(path);
  const PlyHeader h = parse_header(path, data);
  const PlyElement* v = nullptr;
  const std::vector<double> rows = read_vertex_rows(path, data, h, &v);
  const int ix = v->find("x"), iy = v->find("y"), iz = v->find("z");
  if (ix < 0 || iy < 0 || iz < 0) throw InputError(path, 0, "vertex element lacks x, y or z");
  int ir = v->find("red"), ig = v->find("green"), ib = v->find("blue");
  if (ir < 0 || ig < 0 || ib < 0) ir = ig = ib = -1;
  // Integer colours are 0..max of their type (uchar 0..255, ushort 0..65535), float ones 0..1.
  auto colour_scale = [&](int k) {
    const std::string& t = v->props[k].type;
    const bool is_float = t == "float" || t == "double" || t == "float32" || t == "float64";
    return is_float ? 1.0 : 1.0 / (std::ldexp(1.0, 8 * v->props[k].size) - 1.0);
  };
  const std::size_t np = v->props.size();
  PointCloud pc;
  pc.xyz.reserve(v->count);
  for (std::size_t i = 0; i < v->count; ++i) {
    const double* r = &rows[i * np];
    // Points are kept as floats: a finite double beyond float's range (a double property of
    // 1e300) would become inf in the cast (found by fuzz_point_cloud).
    const auto in_float_range = [](double x) { return std::abs(x) <= std::numeric_limits<float>::max(); };
    if (!in_float_range(r[ix]) || !in_float_range(r[iy]) || !in_float_range(r[iz]))
      throw InputError(path, 0, "vertex " + std::to_string(i) + " has a non-finite coordinate or one beyond float range");
    pc.xyz.emplace_back(static_cast<float>(r[ix]), static_cast<float>(r[iy]), static_cast<float>(r[iz]));
    if (ir >= 0) {
      Eigen::Vector3f c;
      const int channel[3] = {ir, ig, ib};
      for (int k = 0; k < 3; ++k) {
        const double value = r[channel[k]] * colour_scale(channel[k]);
        if (!(value >= 0.0 && value <= 1.0))  // also NaN; a negative signed char
          throw InputError(path, 0, "vertex " + std::to_string(i) + " has colour " + v->props[channel[k]].name + " = " +
                                        std::to_string(r[channel[k]]) + " outside the range of its type " +
                                        v->props[channel[k]].type + " (floats 0..1, integers 0..max)");
        c[k] = static_cast<float>(value);
      }
      pc.rgb.push_back(c);
    }
  }
  return pc;
}

}  // namespace odgs::splat
