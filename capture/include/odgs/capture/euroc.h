#pragma once
// EuRoC/ASL camera folders, our recording format (capture.md §4):
//   ROOT/mav0/cam0/data.csv        "#timestamp [ns],filename", one row per image
//   ROOT/mav0/cam0/data/<ns>.jpg   the camera's MJPEG bytes, unchanged (or .png)
//   ROOT/mav0/cam0/frames.csv      ours, optional: "#timestamp [ns],sequence,lost_before,reconnected"
//   ROOT/mav0/cam0/sensor.yaml     image size, format, device, clock offset
// Written incrementally (a crash keeps every row written so far). OpenCV-free.
#include <cstdint>
#include <fstream>
#include <string>
#include <vector>

namespace odgs {

class EurocWriter {
 public:
  // Creates ROOT/mav0/<camera>/data/. Throws InputError when ROOT/mav0/<camera> already
  // holds a data.csv (never overwrite a recording).
  explicit EurocWriter(const std::string& root, const std::string& camera = "cam0");
  ~EurocWriter();
  // Stores `size` bytes unchanged as data/<ns><ext>. Returns the file name. Timestamps must
  // not decrease; equal ones are bumped by 1 ns so file names stay unique.
  std::string add(const std::uint8_t* data, std::size_t size, std::int64_t timestamp_ns, const std::string& ext,
                  std::int64_t sequence = -1, std::int64_t lost_before = 0, bool reconnected = false);
  // Writes sensor.yaml (atomically) with `yaml_body` appended to the standard header.
  void finish(const std::string& yaml_body);
  std::int64_t frames() const { return frames_; }
  const std::string& camera_dir() const { return cam_dir_; }

 private:
  std::string cam_dir_;
  std::ofstream data_csv_, frames_csv_;
  std::int64_t last_ns_ = -1;
  std::int64_t frames_ = 0;
};

struct EurocEntry {
  std::int64_t timestamp_ns = 0;
  std::string filename;   // as in data.csv
  std::string path;       // cam_dir/data/filename
  int line = 0;           // line in data.csv
  std::int64_t sequence = -1;     // from frames.csv when present
  std::int64_t lost_before = 0;
  bool reconnected = false;
};

// Finds the camera folder: ROOT/mav0/cam0, ROOT/cam0 or ROOT itself (the one holding data.csv).
std::string find_euroc_camera_dir(const std::string& root, const std::string& camera = "cam0");
// Parses data.csv (and frames.csv when present). Throws InputError naming file:line for
// bad rows, decreasing timestamps and listed images that are missing.
std::vector<EurocEntry> read_euroc_csv(const std::string& cam_dir);

// Small text file written via temp file + rename (OpenCV-free twin of write_file_atomic).
void write_text_atomic(const std::string& path, const std::string& text);

}  // namespace odgs
