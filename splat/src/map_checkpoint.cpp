// Checkpoint file of the incremental mapper (layout in map_checkpoint.h).
//
// The HEAD section is text, one "key value..." per line, so `head -c 2000 map.ckpt` shows what
// a checkpoint holds:
//   frames_consumed <int>
//   mapper_iterations <int>
//   metric_scale <real>
//   scale_is_metric <0|1>
//   source <string>
//   views <count>
//   view <name> <frame_index> <timestamp> <width> <height> <keyframe 0|1>
//        <T_wc_frontend: tx ty tz qx qy qz qw> <T_correction: tx ty tz qx qy qz qw>
// Strings are double-quoted with JSON-style escapes (\" \\ \n \r \t \u00XX), so a name can
// hold any byte. Reals are written by std::to_chars (shortest text that parses back to the
// same double) and read by std::from_chars: exact and independent of the C locale. Lines
// starting with '#' are comments; unknown keys are skipped (a later version-1 writer may add
// keys); every key above is required exactly once except "view".
#include "odgs/splat/map_checkpoint.h"

#include <fcntl.h>
#include <signal.h>
#include <sys/stat.h>
#include <unistd.h>

#include <opencv2/imgcodecs.hpp>

#include <algorithm>
#include <cerrno>
#include <charconv>
#include <climits>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <iterator>
#include <stdexcept>
#include <string_view>
#include <system_error>

#include "odgs/capture/error.h"
#include "odgs/capture/log_io.h"

namespace odgs::splat {
namespace {

static_assert(__BYTE_ORDER__ == __ORDER_LITTLE_ENDIAN__,
              "the checkpoint format is little endian and is written with memcpy; add byte swapping");

constexpr char kMagic[8] = {'O', 'D', 'G', 'S', 'C', 'K', 'P', 'T'};
constexpr std::size_t kVersionOffset = 8;
constexpr std::size_t kSizeOffset = 12;
constexpr std::size_t kPreambleHashOffset = 20;
constexpr std::size_t kPreambleSize = 28;
constexpr std::size_t kChecksumSize = 8;
// Bounds what a hostile header can make the PNG decoder allocate (32768 x 16384 ERP).
constexpr int kMaxErpHeight = 16384;
constexpr int kFloatsPerGaussian =
    kParamWidth[0] + kParamWidth[1] + kParamWidth[2] + kParamWidth[3] + kParamWidth[4];

// Malformed content inside a file whose envelope (size, checksum) is fine; load_checkpoint
// reports it as "corrupt checkpoint: <what>".
struct FormatError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

std::uint64_t fnv1a64(const char* p, std::size_t n) {
  std::uint64_t h = 14695981039346656037ull;
  for (std::size_t i = 0; i < n; ++i) {
    h ^= static_cast<unsigned char>(p[i]);
    h *= 1099511628211ull;
  }
  return h;
}

template <class T>
T read_pod(const char* p) {
  T v;
  std::memcpy(&v, p, sizeof v);
  return v;
}

template <class T>
void write_pod(std::string* out, std::size_t offset, T v) {
  std::memcpy(&(*out)[offset], &v, sizeof v);
}

// ---------------------------------------------------------------------------------------
// Binary writing and bounds-checked reading.

class ByteWriter {
 public:
  template <class T>
  void pod(T v) {
    out_.append(reinterpret_cast<const char*>(&v), sizeof v);
  }
  void bytes(const void* p, std::size_t n) { out_.append(static_cast<const char*>(p), n); }
  void section_header(const char (&tag)[5], std::uint64_t length) {
    bytes(tag, 4);
    pod<std::uint64_t>(length);
  }
  void section(const char (&tag)[5], std::string_view payload) {
    section_header(tag, payload.size());
    bytes(payload.data(), payload.size());
  }
  std::string& str() { return out_; }

 private:
  std::string out_;
};

// Every take() is checked against the bytes left, so no length from the file is trusted
// before it is known to fit.
class ByteReader {
 public:
  ByteReader(std::string_view data, const char* what) : rest_(data), what_(what) {}
  std::size_t left() const { return rest_.size(); }
  std::string_view take(std::uint64_t n, const char* field) {
    if (n > rest_.size())
      throw FormatError(std::string(field) + " runs past the end of the " + what_ + " (" + std::to_string(n) +
                        " bytes wanted, " + std::to_string(rest_.size()) + " left)");
    const std::string_view r = rest_.substr(0, static_cast<std::size_t>(n));
    rest_.remove_prefix(static_cast<std::size_t>(n));
    return r;
  }
  template <class T>
  T pod(const char* field) {
    return read_pod<T>(take(sizeof(T), field).data());
  }

 private:
  std::string_view rest_;
  const char* what_;
};

// ---------------------------------------------------------------------------------------
// Text header.

std::string quote(std::string_view s) {
  std::string q = "\"";
  for (const char ch : s) {
    const auto c = static_cast<unsigned char>(ch);
    if (c == '"' || c == '\\') {
      q += '\\';
      q += ch;
    } else if (c < 0x20 || c == 0x7f) {  // keeps every record on one line
      char b[8];
      std::snprintf(b, sizeof b, "\\u%04x", c);
      q += b;
    } else {
      q += ch;
    }
  }
  return q + "\"";
}

template <class T>
std::string num(T v) {
  char b[64];
  const auto r = std::to_chars(b, b + sizeof b, v);
  return std::string(b, r.ptr);
}

std::string pose_text(const Pose& p) {
  std::string s;
  for (const double v : {p.t.x(), p.t.y(), p.t.z(), p.q.x(), p.q.y(), p.q.z(), p.q.w()}) s += " " + num(v);
  return s;
}

std::string encode_header(const MapCheckpoint& c) {
  std::string s =
      "# odgs map checkpoint header; view: name frame_index timestamp width height keyframe "
      "T_wc_frontend(tx ty tz qx qy qz qw) T_correction(tx ty tz qx qy qz qw)\n";
  s += "frames_consumed " + num(c.frames_consumed) + "\n";
  s += "mapper_iterations " + num(c.mapper_iterations) + "\n";
  s += "metric_scale " + num(c.metric_scale) + "\n";
  s += "scale_is_metric " + num(int{c.scale_is_metric}) + "\n";
  s += "source " + quote(c.source) + "\n";
  s += "views " + num(c.views.size()) + "\n";
  for (const auto& v : c.views) {
    s += "view " + quote(v.name) + " " + num(v.frame_index) + " " + num(v.timestamp) + " " + num(v.width) + " " +
         num(v.height) + " " + num(int{v.keyframe}) + pose_text(v.T_wc_frontend) + pose_text(v.T_correction) + "\n";
  }
  return s;
}

// One header line, consumed value by value.
class HeaderLine {
 public:
  HeaderLine(std::string_view text, int line) : rest_(text), line_(line) {}

  [[noreturn]] void fail(const std::string& message) const {
    throw FormatError("header line " + std::to_string(line_) + ": " + message);
  }
  std::string_view word(const char* what) {
    skip_spaces();
    const std::size_t n = std::min(rest_.find(' '), rest_.size());
    if (n == 0) fail(std::string("missing ") + what);
    const std::string_view w = rest_.substr(0, n);
    rest_.remove_prefix(n);
    return w;
  }
  template <class T>
  T number(const char* what) {
    const std::string_view w = word(what);
    T v{};
    const auto r = std::from_chars(w.data(), w.data() + w.size(), v);
    if (r.ec != std::errc() || r.ptr != w.data() + w.size())
      fail(std::string("bad ") + what + " '" + std::string(w.substr(0, 40)) + "'");
    return v;
  }
  bool flag(const char* what) {
    const int v = number<int>(what);
    if (v != 0 && v != 1) fail(std::string(what) + " must be 0 or 1");
    return v == 1;
  }
  Pose pose(const char* what) {
    double v[7];
    for (double& x : v) x = number<double>(what);
    Pose p;  // members set directly: the constructor would renormalise q and change its bits
    p.t = Eigen::Vector3d(v[0], v[1], v[2]);
    p.q.coeffs() << v[3], v[4], v[5], v[6];  // Eigen stores x y z w
    return p;
  }
  std::string quoted(const char* what);
  void finish() {
    skip_spaces();
    if (!rest_.empty()) fail("unexpected text after the values: '" + std::string(rest_.substr(0, 40)) + "'");
  }

 private:
  void skip_spaces() {
    while (!rest_.empty() && rest_.front() == ' ') rest_.remove_prefix(1);
  }
  char next(const char* what) {
    if (rest_.empty()) fail(std::string("unterminated ") + what);
    const char c = rest_.front();
    rest_.remove_prefix(1);
    return c;
  }
  char escape(const char* what);

  std::string_view rest_;
  int line_;
};

std::string HeaderLine::quoted(const char* what) {
  skip_spaces();
  if (next(what) != '"') fail(std::string(what) + " must be a quoted string");
  std::string s;
  for (char c = next(what); c != '"'; c = next(what)) s += c == '\\' ? escape(what) : c;
  return s;
}

char HeaderLine::escape(const char* what) {
  switch (const char c = next(what)) {
    case '"': case '\\': return c;
    case 'n': return '\n';
    case 'r': return '\r';
    case 't': return '\t';
    case 'u': {
      char hex[4];
      for (char& h : hex) h = next(what);
      unsigned v = 0;
      const auto r = std::from_chars(hex, hex + 4, v, 16);
      if (r.ec != std::errc() || r.ptr != hex + 4 || v > 0xff) fail(std::string("bad \\u escape in ") + what);
      return static_cast<char>(v);
    }
    default: fail(std::string("bad escape in ") + what);
  }
}

CheckpointView read_view(HeaderLine& l) {
  CheckpointView v;
  v.name = l.quoted("view name");
  v.frame_index = l.number<std::int64_t>("frame_index");
  v.timestamp = l.number<double>("timestamp");
  v.width = l.number<int>("width");
  v.height = l.number<int>("height");
  v.keyframe = l.flag("keyframe");
  v.T_wc_frontend = l.pose("T_wc_frontend");
  v.T_correction = l.pose("T_correction");
  return v;
}

// Applies one "key value" line; false when the key is not one this build knows.
bool apply_header_line(std::string_view key, HeaderLine& l, MapCheckpoint* c, long long* declared_views) {
  if (key == "frames_consumed") c->frames_consumed = l.number<std::int64_t>("frames_consumed");
  else if (key == "mapper_iterations") c->mapper_iterations = l.number<long long>("mapper_iterations");
  else if (key == "metric_scale") c->metric_scale = l.number<double>("metric_scale");
  else if (key == "scale_is_metric") c->scale_is_metric = l.flag("scale_is_metric");
  else if (key == "source") c->source = l.quoted("source");
  else if (key == "views") *declared_views = l.number<long long>("view count");
  else if (key == "view") c->views.push_back(read_view(l));
  else return false;
  return true;
}

void decode_header(std::string_view text, MapCheckpoint* c) {
  static constexpr std::string_view kRequired[] = {"frames_consumed", "mapper_iterations", "metric_scale",
                                                   "scale_is_metric", "source", "views"};
  bool seen[std::size(kRequired)] = {};
  long long declared_views = -1;
  int line_no = 0;
  while (!text.empty()) {
    const std::size_t eol = std::min(text.find('\n'), text.size());
    const std::string_view line = text.substr(0, eol);
    text.remove_prefix(std::min(eol + 1, text.size()));
    ++line_no;
    if (line.empty() || line.front() == '#') continue;
    HeaderLine l(line, line_no);
    const std::string_view key = l.word("key");
    for (std::size_t k = 0; k < std::size(kRequired); ++k) {
      if (key != kRequired[k]) continue;
      if (seen[k]) l.fail("duplicate key '" + std::string(key) + "'");
      seen[k] = true;
    }
    if (apply_header_line(key, l, c, &declared_views)) l.finish();
  }
  for (std::size_t k = 0; k < std::size(kRequired); ++k)
    if (!seen[k]) throw FormatError("header lacks '" + std::string(kRequired[k]) + "'");
  if (declared_views != static_cast<long long>(c->views.size()))
    throw FormatError("header declares " + std::to_string(declared_views) + " views but describes " +
                      std::to_string(c->views.size()));
}

// ---------------------------------------------------------------------------------------
// Gaussian model and images.

std::string encode_depth_points(const std::vector<CheckpointView>& views) {
  ByteWriter w;
  for (const auto& v : views) {
    w.pod<std::uint32_t>(static_cast<std::uint32_t>(v.depth_points.size()));
    for (const Eigen::Vector3f& p : v.depth_points) w.bytes(p.data(), 3 * sizeof(float));
  }
  return std::move(w.str());
}

void decode_depth_points(std::string_view data, std::vector<CheckpointView>* views) {
  ByteReader r(data, "DPTS section");
  for (auto& v : *views) {
    const auto m = r.pod<std::uint32_t>("depth point count");
    const std::string_view raw = r.take(std::uint64_t(m) * 3 * sizeof(float), "depth points");
    v.depth_points.resize(m);
    for (std::uint32_t k = 0; k < m; ++k) {
      std::memcpy(v.depth_points[k].data(), raw.data() + std::size_t(k) * 3 * sizeof(float), 3 * sizeof(float));
      if (!v.depth_points[k].allFinite()) throw FormatError("non-finite depth point in view " + v.name);
    }
  }
  if (r.left() != 0) throw FormatError(std::to_string(r.left()) + " bytes after the last view's depth points");
}

// Optimiser state (TRST) and per-view state (VSTA): optional sections.
void float_array(ByteWriter& w, const std::vector<float>& v) { w.bytes(v.data(), v.size() * sizeof(float)); }

std::vector<float> read_floats(ByteReader& r, std::uint64_t n, const char* field, bool non_negative = false) {
  const std::string_view raw = r.take(n * sizeof(float), field);
  std::vector<float> v(static_cast<std::size_t>(n));
  std::memcpy(v.data(), raw.data(), raw.size());
  for (const float x : v)
    if (!std::isfinite(x) || (non_negative && x < 0)) throw FormatError(std::string(field) + ": a non-finite or negative value");
  return v;
}

std::string encode_training(const TrainingState& t, std::uint64_t n) {
  ByteWriter w;
  w.pod<std::uint64_t>(n);
  w.pod<std::int64_t>(t.adam_steps);
  for (int p = 0; p < kNumParams; ++p) float_array(w, t.adam_m[p]), float_array(w, t.adam_v[p]);
  for (const auto* a : {&t.densify.grad_accum, &t.densify.denom, &t.densify.max_radius, &t.densify.threshold,
                        &t.densify.error_accum})
    float_array(w, *a);
  for (const std::string* rng : {&t.trainer_rng, &t.mapper_rng}) {
    w.pod<std::uint32_t>(static_cast<std::uint32_t>(rng->size()));
    w.bytes(rng->data(), rng->size());
  }
  return std::move(w.str());
}

TrainingState decode_training(std::string_view data, std::uint64_t n_model) {
  ByteReader r(data, "TRST section");
  const auto n = r.pod<std::uint64_t>("Gaussian count");
  if (n != n_model) throw FormatError("optimiser state for " + std::to_string(n) + " Gaussians, the model has " + std::to_string(n_model));
  TrainingState t;
  t.adam_steps = r.pod<std::int64_t>("Adam steps");
  if (t.adam_steps < 0) throw FormatError("negative Adam step count");
  for (int p = 0; p < kNumParams; ++p) {
    t.adam_m[p] = read_floats(r, n * kParamWidth[p], "Adam first moments");
    t.adam_v[p] = read_floats(r, n * kParamWidth[p], "Adam second moments", true);
  }
  for (auto* a : {&t.densify.grad_accum, &t.densify.denom, &t.densify.max_radius, &t.densify.threshold,
                  &t.densify.error_accum})
    *a = read_floats(r, n, "densification statistics");
  for (std::string* rng : {&t.trainer_rng, &t.mapper_rng}) {
    const auto len = r.pod<std::uint32_t>("rng state length");
    *rng = std::string(r.take(len, "rng state"));
  }
  if (r.left() != 0) throw FormatError(std::to_string(r.left()) + " bytes after the optimiser state");
  return t;
}

std::string encode_view_states(const std::vector<CheckpointView>& views) {
  ByteWriter w;
  w.pod<std::uint32_t>(static_cast<std::uint32_t>(views.size()));
  for (const auto& v : views) {
    const CheckpointViewState& s = *v.state;
    for (const double x : s.pose_adam_m) w.pod<double>(x);
    for (const double x : s.pose_adam_v) w.pod<double>(x);
    w.pod<std::int32_t>(s.pose_adam_t);
    w.pod<double>(s.last_loss);
    w.pod<std::int64_t>(s.last_fitted);
    w.pod<std::int32_t>(s.iterations);
  }
  return std::move(w.str());
}

void decode_view_states(std::string_view data, std::vector<CheckpointView>* views) {
  ByteReader r(data, "VSTA section");
  if (r.pod<std::uint32_t>("view count") != views->size()) throw FormatError("VSTA section: view count differs from the header's");
  for (auto& v : *views) {
    CheckpointViewState s;
    for (double& x : s.pose_adam_m) x = r.pod<double>("pose Adam m");
    for (double& x : s.pose_adam_v) x = r.pod<double>("pose Adam v");
    s.pose_adam_t = r.pod<std::int32_t>("pose Adam t");
    s.last_loss = r.pod<double>("last loss");
    s.last_fitted = r.pod<std::int64_t>("last fitted");
    s.iterations = r.pod<std::int32_t>("iterations");
    bool ok = s.pose_adam_t >= 0 && s.iterations >= 0 && std::isfinite(s.last_loss);
    for (int k = 0; k < 6; ++k) ok = ok && std::isfinite(s.pose_adam_m[k]) && std::isfinite(s.pose_adam_v[k]) && s.pose_adam_v[k] >= 0;
    if (!ok) throw FormatError("view " + v.name + ": invalid optimisation state");
    v.state = s;
  }
  if (r.left() != 0) throw FormatError(std::to_string(r.left()) + " bytes after the last view's state");
}

std::string encode_exposures(const std::vector<CheckpointView>& views) {
  ByteWriter w;
  w.pod<std::uint32_t>(static_cast<std::uint32_t>(views.size()));
  for (const auto& v : views) {
    const CheckpointExposure& x = *v.exposure;
    for (const float g : x.exposure.log_gain) w.pod<float>(g);
    for (const float g : x.fit.log_gain) w.pod<float>(g);
    w.pod<std::uint8_t>(x.initialised ? 1 : 0);
  }
  return std::move(w.str());
}

void decode_exposures(std::string_view data, std::vector<CheckpointView>* views) {
  ByteReader r(data, "EXPO section");
  if (r.pod<std::uint32_t>("view count") != views->size()) throw FormatError("EXPO section: view count differs from the header's");
  for (auto& v : *views) {
    CheckpointExposure x;
    for (float& g : x.exposure.log_gain) g = r.pod<float>("exposure log-gain");
    for (float& g : x.fit.log_gain) g = r.pod<float>("exposure fit log-gain");
    const auto initialised = r.pod<std::uint8_t>("exposure initialised");
    x.initialised = initialised == 1;
    if (initialised > 1 || !x.exposure.is_finite() || !x.fit.is_finite()) throw FormatError("view " + v.name + ": invalid exposure state");
    v.exposure = x;
  }
  if (r.left() != 0) throw FormatError(std::to_string(r.left()) + " bytes after the last view's exposure");
}

void write_model(ByteWriter& w, const GaussianModel& m) {
  std::uint64_t bytes = 8 + 4 + 4;
  for (int p = 0; p < kNumParams; ++p) bytes += m.buffer(static_cast<Param>(p)).size() * sizeof(float);
  w.section_header("GAUS", bytes);
  w.pod<std::uint64_t>(m.size());
  w.pod<std::int32_t>(m.active_sh_degree);
  w.pod<std::int32_t>(m.max_sh_degree);
  for (int p = 0; p < kNumParams; ++p) {
    const auto& b = m.buffer(static_cast<Param>(p));
    w.bytes(b.data(), b.size() * sizeof(float));
  }
}

GaussianModel decode_model(std::string_view data) {
  ByteReader r(data, "Gaussian section");
  const auto n = r.pod<std::uint64_t>("Gaussian count");
  GaussianModel m;
  m.active_sh_degree = r.pod<std::int32_t>("active_sh_degree");
  m.max_sh_degree = r.pod<std::int32_t>("max_sh_degree");
  if (m.active_sh_degree < 0 || m.active_sh_degree > m.max_sh_degree || m.max_sh_degree > kMaxShDegree)
    throw FormatError("bad SH degrees (active " + std::to_string(m.active_sh_degree) + ", max " +
                      std::to_string(m.max_sh_degree) + ")");
  constexpr std::size_t kBytesPer = kFloatsPerGaussian * sizeof(float);
  if (n > r.left() / kBytesPer || n * kBytesPer != r.left())  // divide first: n may be huge
    throw FormatError("Gaussian section has " + std::to_string(r.left()) + " bytes of parameters, " +
                      std::to_string(n) + " Gaussians need " + std::to_string(n) + " x " + std::to_string(kBytesPer));
  m.resize(static_cast<std::size_t>(n));
  for (int p = 0; p < kNumParams; ++p) {
    auto& b = m.buffer(static_cast<Param>(p));
    const std::string_view bytes = r.take(b.size() * sizeof(float), "Gaussian parameters");
    if (!b.empty()) std::memcpy(b.data(), bytes.data(), bytes.size());  // memcpy(nullptr, ..) is UB
  }
  return m;
}

std::string view_label(const CheckpointView& v, std::size_t i) { return "view " + std::to_string(i) + " (" + v.name + ")"; }

std::vector<uchar> encode_png(const cv::Mat& image) {
  std::vector<uchar> png;
  // Level 1: checkpoints are written often and PNG's higher levels buy little on photos.
  if (!image.empty() && !cv::imencode(".png", image, png, {cv::IMWRITE_PNG_COMPRESSION, 1}))
    throw std::runtime_error("save_checkpoint: PNG encoding failed");
  return png;
}

std::uint32_t read_be32(const char* p) {
  const auto* u = reinterpret_cast<const unsigned char*>(p);
  return (std::uint32_t{u[0]} << 24) | (std::uint32_t{u[1]} << 16) | (std::uint32_t{u[2]} << 8) | u[3];
}

// The PNG's own size is checked before decoding, so a hostile file cannot make the decoder
// allocate more than the (bounded) view size.
cv::Mat decode_png(std::string_view png, const CheckpointView& v, std::size_t i) {
  if (png.empty()) return {};
  static constexpr char kSignature[] = "\x89PNG\r\n\x1a\n";
  if (png.size() < 24 || png.compare(0, 8, kSignature, 8) != 0 || png.compare(12, 4, "IHDR") != 0 ||
      png.size() > static_cast<std::size_t>(INT_MAX))
    throw FormatError("the image of " + view_label(v, i) + " is not a PNG");
  const std::uint32_t w = read_be32(png.data() + 16), h = read_be32(png.data() + 20);
  if (w != static_cast<std::uint32_t>(v.width) || h != static_cast<std::uint32_t>(v.height))
    throw FormatError("the image of " + view_label(v, i) + " is " + std::to_string(w) + "x" + std::to_string(h) +
                      ", the header says " + std::to_string(v.width) + "x" + std::to_string(v.height));
  cv::Mat img;
  try {
    const cv::Mat buf(1, static_cast<int>(png.size()), CV_8U, const_cast<char*>(png.data()));
    img = cv::imdecode(buf, cv::IMREAD_UNCHANGED);
  } catch (const cv::Exception&) {
    img.release();
  }
  if (img.empty() || img.type() != CV_8UC3 || img.cols != v.width || img.rows != v.height)
    throw FormatError("the image of " + view_label(v, i) + " does not decode to an 8-bit BGR image");
  return img;
}

// ---------------------------------------------------------------------------------------
// Validation shared by save (refuse to write what cannot be read back) and load.

std::string check_view(const CheckpointView& v, std::size_t i) {
  const std::string label = view_label(v, i);
  if (v.height <= 0 || v.width != 2 * v.height || v.height > kMaxErpHeight)
    return label + ": size " + std::to_string(v.width) + "x" + std::to_string(v.height) +
           " is not an ERP size (W = 2H, 0 < H <= " + std::to_string(kMaxErpHeight) + ")";
  if (v.frame_index < 0) return label + ": negative frame_index";
  if (!std::isfinite(v.timestamp)) return label + ": non-finite timestamp";
  if (!v.T_wc_frontend.is_finite() || !v.T_correction.is_finite()) return label + ": non-finite pose";
  for (const Eigen::Vector3f& p : v.depth_points)
    if (!p.allFinite()) return label + ": non-finite depth point";
  if (!v.image_bgr.empty() &&
      (v.image_bgr.type() != CV_8UC3 || v.image_bgr.cols != v.width || v.image_bgr.rows != v.height))
    return label + ": image is not an 8-bit BGR " + std::to_string(v.width) + "x" + std::to_string(v.height) +
           " image";
  return "";
}

std::string check_checkpoint(const MapCheckpoint& c) {
  if (!c.model.consistent()) return "the Gaussian model's buffers or SH degrees are inconsistent";
  if (c.frames_consumed < 0) return "negative frames_consumed";
  if (c.mapper_iterations < 0) return "negative mapper_iterations";
  if (!std::isfinite(c.metric_scale) || !(c.metric_scale > 0)) return "metric_scale must be finite and > 0";
  for (std::size_t i = 0; i < c.views.size(); ++i)
    if (std::string e = check_view(c.views[i], i); !e.empty()) return e;
  const bool any_state = std::any_of(c.views.begin(), c.views.end(), [](const CheckpointView& v) { return v.state.has_value(); });
  const bool all_state = std::all_of(c.views.begin(), c.views.end(), [](const CheckpointView& v) { return v.state.has_value(); });
  if (any_state && !all_state) return "some views have an optimisation state and some do not";
  const auto has_exposure = [](const CheckpointView& v) { return v.exposure.has_value(); };
  const bool any_exposure = std::any_of(c.views.begin(), c.views.end(), has_exposure);
  if (any_exposure && !std::all_of(c.views.begin(), c.views.end(), has_exposure))
    return "some views have an exposure and some do not";
  for (const CheckpointView& v : c.views)
    if (v.exposure && (!v.exposure->exposure.is_finite() || !v.exposure->fit.is_finite()))
      return "view " + v.name + ": non-finite exposure";
  if (c.training) {
    const TrainingState& t = *c.training;
    const std::size_t n = c.model.size();
    for (int p = 0; p < kNumParams; ++p)
      if (t.adam_m[p].size() != n * kParamWidth[p] || t.adam_v[p].size() != n * kParamWidth[p])
        return "the optimiser's moments do not match the model's size";
    for (const auto* a : {&t.densify.grad_accum, &t.densify.denom, &t.densify.max_radius, &t.densify.threshold,
                          &t.densify.error_accum})
      if (a->size() != n) return "the densification statistics do not match the model's size";
    if (t.trainer_rng.size() > 65536 || t.mapper_rng.size() > 65536) return "an rng state longer than 64 KiB";
  }
  return "";
}

// ---------------------------------------------------------------------------------------
// Whole file.

std::string encode_checkpoint(const MapCheckpoint& c) {
  std::vector<std::vector<uchar>> pngs;
  for (const auto& v : c.views) pngs.push_back(encode_png(v.image_bgr));
  ByteWriter w;
  w.bytes(kMagic, sizeof kMagic);
  w.pod<std::uint32_t>(MapCheckpoint::kVersion);
  w.pod<std::uint64_t>(0);  // total size, patched below
  w.pod<std::uint64_t>(0);  // preamble hash, patched below
  const bool view_states = !c.views.empty() && c.views.front().state.has_value();
  const bool exposures = !c.views.empty() && c.views.front().exposure.has_value();
  w.pod<std::uint32_t>(static_cast<std::uint32_t>(4 + c.views.size() + (c.training ? 1 : 0) + (view_states ? 1 : 0) +
                                                  (exposures ? 1 : 0)));
  w.section("HEAD", encode_header(c));
  w.section("META", c.metadata_json);
  write_model(w, c.model);
  for (const auto& png : pngs) w.section("IMG ", std::string_view(reinterpret_cast<const char*>(png.data()), png.size()));
  w.section("DPTS", encode_depth_points(c.views));
  if (c.training) w.section("TRST", encode_training(*c.training, c.model.size()));
  if (view_states) w.section("VSTA", encode_view_states(c.views));
  if (exposures) w.section("EXPO", encode_exposures(c.views));
  std::string& out = w.str();
  write_pod<std::uint64_t>(&out, kSizeOffset, out.size() + kChecksumSize);
  write_pod<std::uint64_t>(&out, kPreambleHashOffset, fnv1a64(out.data(), kPreambleHashOffset));
  const std::uint64_t sum = fnv1a64(out.data(), out.size());
  w.pod<std::uint64_t>(sum);
  return std::move(out);
}

// Magic, version, size and checksums: everything that tells "not ours", "newer", "truncated"
// and "corrupt" apart, before any section is looked at.
void check_envelope(const std::string& path, const std::string& d) {
  auto fail = [&](const std::string& m) { throw InputError(path, 0, m); };
  if (std::memcmp(d.data(), kMagic, std::min(d.size(), sizeof kMagic)) != 0)
    fail("not an odgs checkpoint (bad magic)");
  if (d.size() < kSizeOffset) fail("truncated checkpoint: only " + std::to_string(d.size()) + " bytes");
  const auto version = read_pod<std::uint32_t>(d.data() + kVersionOffset);
  if (version > static_cast<std::uint32_t>(MapCheckpoint::kVersion))
    fail("checkpoint version " + std::to_string(version) + " is newer than this build reads (" +
         std::to_string(MapCheckpoint::kVersion) + ")");
  if (version == 0) fail("corrupt checkpoint: version 0");
  if (d.size() < kPreambleSize) fail("truncated checkpoint: only " + std::to_string(d.size()) + " bytes");
  if (fnv1a64(d.data(), kPreambleHashOffset) != read_pod<std::uint64_t>(d.data() + kPreambleHashOffset))
    fail("corrupt checkpoint: damaged file header");
  const auto total = read_pod<std::uint64_t>(d.data() + kSizeOffset);
  if (d.size() < total)
    fail("truncated checkpoint: " + std::to_string(d.size()) + " of " + std::to_string(total) + " bytes");
  if (d.size() > total) fail("corrupt checkpoint: " + std::to_string(d.size() - total) + " bytes after its end");
  if (total < kPreambleSize + kChecksumSize) fail("corrupt checkpoint: impossible size " + std::to_string(total));
  const std::size_t body_end = d.size() - kChecksumSize;
  if (fnv1a64(d.data(), body_end) != read_pod<std::uint64_t>(d.data() + body_end))
    fail("corrupt checkpoint: checksum mismatch");
}

struct Sections {
  std::vector<std::string_view> head, meta, gaus, images, depth_points, training, view_states, exposures;
};

Sections split_sections(std::string_view body) {
  ByteReader r(body, "file");
  const auto count = r.pod<std::uint32_t>("section count");
  Sections s;
  for (std::uint32_t i = 0; i < count; ++i) {
    const std::string_view tag = r.take(4, "section tag");
    const auto length = r.pod<std::uint64_t>("section length");
    const std::string_view data = r.take(length, "section");
    if (tag == "HEAD") s.head.push_back(data);
    else if (tag == "META") s.meta.push_back(data);
    else if (tag == "GAUS") s.gaus.push_back(data);
    else if (tag == "IMG ") s.images.push_back(data);
    else if (tag == "DPTS") s.depth_points.push_back(data);
    else if (tag == "TRST") s.training.push_back(data);
    else if (tag == "VSTA") s.view_states.push_back(data);
    else if (tag == "EXPO") s.exposures.push_back(data);
    // other tags: sections a later version-1 writer added; skipped on purpose
  }
  if (r.left() != 0) throw FormatError(std::to_string(r.left()) + " bytes after the last section");
  if (s.head.size() != 1 || s.meta.size() != 1 || s.gaus.size() != 1)
    throw FormatError("needs exactly one HEAD, META and GAUS section");
  if (s.depth_points.size() > 1) throw FormatError("more than one DPTS section");
  if (s.training.size() > 1 || s.view_states.size() > 1 || s.exposures.size() > 1)
    throw FormatError("more than one TRST, VSTA or EXPO section");
  return s;
}

MapCheckpoint decode_body(std::string_view body) {
  const Sections s = split_sections(body);
  MapCheckpoint c;
  decode_header(s.head[0], &c);
  if (s.images.size() != c.views.size())
    throw FormatError(std::to_string(c.views.size()) + " views but " + std::to_string(s.images.size()) + " images");
  // Sizes first: the PNG decoder must only ever see bounded sizes.
  for (std::size_t i = 0; i < c.views.size(); ++i)
    if (std::string e = check_view(c.views[i], i); !e.empty()) throw FormatError(e);
  c.metadata_json = std::string(s.meta[0]);
  c.model = decode_model(s.gaus[0]);
  for (std::size_t i = 0; i < c.views.size(); ++i) c.views[i].image_bgr = decode_png(s.images[i], c.views[i], i);
  if (!s.depth_points.empty()) decode_depth_points(s.depth_points[0], &c.views);
  if (!s.training.empty()) c.training = decode_training(s.training[0], c.model.size());
  if (!s.view_states.empty()) decode_view_states(s.view_states[0], &c.views);
  if (!s.exposures.empty()) decode_exposures(s.exposures[0], &c.views);
  if (std::string e = check_checkpoint(c); !e.empty()) throw FormatError(e);
  return c;
}

std::string read_file_bytes(const std::string& path) {
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) throw InputError(path, 0, std::string("cannot open checkpoint: ") + std::strerror(errno));
  struct stat st {};
  if (::fstat(fd, &st) != 0 || !S_ISREG(st.st_mode)) {
    ::close(fd);
    throw InputError(path, 0, "cannot read checkpoint: not a regular file");
  }
  std::string data(static_cast<std::size_t>(st.st_size), '\0');
  std::size_t done = 0;
  while (done < data.size()) {
    const ssize_t n = ::read(fd, &data[done], data.size() - done);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) break;  // the file shrank under us: the size check reports it as truncated
    done += static_cast<std::size_t>(n);
  }
  ::close(fd);
  data.resize(done);
  return data;
}

}  // namespace

void save_checkpoint(const std::string& path, const MapCheckpoint& ckpt) {
  if (const std::string e = check_checkpoint(ckpt); !e.empty())
    throw std::invalid_argument("save_checkpoint " + path + ": " + e);
  write_file_atomic(path, encode_checkpoint(ckpt));  // also removes temp files of killed saves
}

MapCheckpoint load_checkpoint(const std::string& path) {
  const std::string data = read_file_bytes(path);
  check_envelope(path, data);
  try {
    return decode_body(std::string_view(data).substr(kPreambleSize, data.size() - kPreambleSize - kChecksumSize));
  } catch (const FormatError& e) {
    throw InputError(path, 0, std::string("corrupt checkpoint: ") + e.what());
  }
}

}  // namespace odgs::splat
