#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <filesystem>
#include <sstream>

#include "odgs/capture/error.h"
#include "odgs/capture/euroc.h"

namespace odgs {
namespace fs = std::filesystem;

void write_text_atomic(const std::string& path, const std::string& text) {
  const std::string tmp = path + ".tmp." + std::to_string(::getpid());
  {
    std::ofstream f(tmp, std::ios::binary | std::ios::trunc);
    if (!f) throw InputError(tmp, 0, std::string("cannot create: ") + std::strerror(errno));
    f << text;
    f.flush();
    if (!f) throw InputError(tmp, 0, "write failed");
  }
  std::error_code ec;
  fs::rename(tmp, path, ec);
  if (ec) throw InputError(path, 0, "cannot rename temp file: " + ec.message());
}

EurocWriter::EurocWriter(const std::string& root, const std::string& camera) {
  const fs::path cam = fs::path(root) / "mav0" / camera;
  if (fs::exists(cam / "data.csv")) throw InputError((cam / "data.csv").string(), 0, "a recording already exists here");
  std::error_code ec;
  fs::create_directories(cam / "data", ec);
  if (ec) throw InputError((cam / "data").string(), 0, "cannot create directory: " + ec.message());
  cam_dir_ = cam.string();
  data_csv_.open(cam / "data.csv", std::ios::trunc);
  frames_csv_.open(cam / "frames.csv", std::ios::trunc);
  if (!data_csv_ || !frames_csv_) throw InputError(cam_dir_, 0, "cannot create data.csv / frames.csv");
  data_csv_ << "#timestamp [ns],filename\n";
  frames_csv_ << "#timestamp [ns],sequence,lost_before,reconnected\n";
  data_csv_.flush();
  frames_csv_.flush();
}

EurocWriter::~EurocWriter() = default;

std::string EurocWriter::add(const std::uint8_t* data, std::size_t size, std::int64_t timestamp_ns,
                             const std::string& ext, std::int64_t sequence, std::int64_t lost_before, bool reconnected) {
  if (timestamp_ns < 0) throw InputError(cam_dir_, 0, "negative timestamp");
  if (timestamp_ns < last_ns_) throw InputError(cam_dir_, 0, "timestamps went backwards while recording");
  if (timestamp_ns == last_ns_) ++timestamp_ns;
  last_ns_ = timestamp_ns;
  const std::string name = std::to_string(timestamp_ns) + ext;
  const std::string path = cam_dir_ + "/data/" + name;
  const int fd = ::open(path.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) throw InputError(path, 0, std::string("cannot create: ") + std::strerror(errno));
  std::size_t done = 0;
  while (done < size) {
    const ssize_t n = ::write(fd, data + done, size - done);
    if (n < 0) {
      if (errno == EINTR) continue;
      const int e = errno;
      ::close(fd);
      throw InputError(path, 0, std::string("write failed: ") + std::strerror(e));
    }
    done += static_cast<std::size_t>(n);
  }
  if (::close(fd) != 0) throw InputError(path, 0, std::string("close failed: ") + std::strerror(errno));
  data_csv_ << timestamp_ns << ',' << name << '\n';
  data_csv_.flush();
  frames_csv_ << timestamp_ns << ',' << sequence << ',' << lost_before << ',' << (reconnected ? 1 : 0) << '\n';
  frames_csv_.flush();
  if (!data_csv_ || !frames_csv_) throw InputError(cam_dir_ + "/data.csv", 0, "write failed (disk full?)");
  ++frames_;
  return name;
}

void EurocWriter::finish(const std::string& yaml_body) {
  data_csv_.close();
  frames_csv_.close();
  std::ostringstream os;
  os << "# Written by odgs record. data.csv holds capture timestamps (CLOCK_MONOTONIC, ns).\n"
     << "sensor_type: camera\n"
     << "frames: " << frames_ << "\n"
     << yaml_body;
  write_text_atomic(cam_dir_ + "/sensor.yaml", os.str());
}

}  // namespace odgs
