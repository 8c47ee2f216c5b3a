// data.csv / frames.csv parsing for EuRoC camera folders (OpenCV-free).
#include <algorithm>
#include <charconv>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>

#include "odgs/capture/error.h"
#include "odgs/capture/euroc.h"

namespace odgs {
namespace fs = std::filesystem;

namespace {

std::string trim(const std::string& s) {
  const auto b = s.find_first_not_of(" \t\r");
  if (b == std::string::npos) return "";
  const auto e = s.find_last_not_of(" \t\r");
  return s.substr(b, e - b + 1);
}

std::vector<std::string> split_csv(const std::string& line) {
  std::vector<std::string> out;
  std::stringstream ss(line);
  std::string field;
  while (std::getline(ss, field, ',')) out.push_back(trim(field));
  return out;
}

std::int64_t parse_int64(const std::string& file, int line, const std::string& text, const char* what) {
  // from_chars: no exceptions ("-" alone and 19-digit values above INT64_MAX made std::stoll
  // throw past the InputError contract: found by fuzzing).
  std::int64_t v = 0;
  const auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), v);
  if (text.empty() || ec != std::errc() || end != text.data() + text.size())
    throw InputError(file, line, std::string(what) + " '" + text + "' is not an integer" +
                                     (ec == std::errc::result_out_of_range ? " (out of range)" : ""));
  return v;
}

}  // namespace

std::string find_euroc_camera_dir(const std::string& root, const std::string& camera) {
  const fs::path r(root);
  std::error_code ec;
  if (!fs::exists(r, ec)) throw InputError(root, 0, "recording folder does not exist");
  for (const fs::path& c : {r / "mav0" / camera, r / camera, r})
    if (fs::is_regular_file(c / "data.csv", ec)) return c.string();
  throw InputError(root, 0, "not a EuRoC/ASL folder: no mav0/" + camera + "/data.csv");
}

std::vector<EurocEntry> read_euroc_csv(const std::string& cam_dir) {
  const std::string csv = cam_dir + "/data.csv";
  std::ifstream in(csv);
  if (!in) throw InputError(csv, 0, "cannot open");
  std::vector<EurocEntry> entries;
  std::string line;
  int n = 0;
  std::int64_t last = -1;
  while (std::getline(in, line)) {
    ++n;
    const std::string t = trim(line);
    if (t.empty() || t[0] == '#') continue;
    const auto f = split_csv(t);
    if (f.size() < 2) throw InputError(csv, n, "expected 'timestamp [ns],filename'");
    EurocEntry e;
    e.timestamp_ns = parse_int64(csv, n, f[0], "timestamp");
    if (e.timestamp_ns <= last) throw InputError(csv, n, "timestamps must increase");
    last = e.timestamp_ns;
    e.filename = f[1];
    // A plain name inside data/: "../x" or "a/b" would read files from elsewhere.
    if (e.filename.empty() || e.filename.find('/') != std::string::npos || e.filename == "." || e.filename == "..")
      throw InputError(csv, n, "filename '" + e.filename + "' must be a plain file name inside data/");
    e.path = cam_dir + "/data/" + f[1];
    e.line = n;
    std::error_code ec;  // the non-throwing form: a 4000-character name is ENAMETOOLONG (found by fuzzing)
    if (!fs::is_regular_file(e.path, ec)) throw InputError(csv, n, "listed image is missing: " + e.path);
    entries.push_back(e);
  }
  if (entries.empty()) throw InputError(csv, 0, "no frames listed");

  const std::string fcsv = cam_dir + "/frames.csv";
  std::ifstream fin(fcsv);
  if (fin) {
    std::map<std::int64_t, std::size_t> index;
    for (std::size_t i = 0; i < entries.size(); ++i) index[entries[i].timestamp_ns] = i;
    n = 0;
    while (std::getline(fin, line)) {
      ++n;
      const std::string t = trim(line);
      if (t.empty() || t[0] == '#') continue;
      const auto f = split_csv(t);
      if (f.size() != 4) throw InputError(fcsv, n, "expected 'timestamp [ns],sequence,lost_before,reconnected'");
      const auto it = index.find(parse_int64(fcsv, n, f[0], "timestamp"));
      if (it == index.end()) continue;  // frames.csv may run ahead of data.csv after a crash
      EurocEntry& e = entries[it->second];
      e.sequence = parse_int64(fcsv, n, f[1], "sequence");
      e.lost_before = parse_int64(fcsv, n, f[2], "lost_before");
      e.reconnected = parse_int64(fcsv, n, f[3], "reconnected") != 0;
    }
  }
  return entries;
}

}  // namespace odgs
