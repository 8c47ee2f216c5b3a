#include "output_dir.h"

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <filesystem>

#include "odgs/capture/error.h"

namespace odgs::runtime {

void prepare_output_dir(const std::string& dir) {
  namespace fs = std::filesystem;
  std::error_code ec;
  if (fs::exists(dir, ec) && !fs::is_directory(dir, ec))
    throw InputError(dir, 0, "the output path exists and is not a folder");
  fs::create_directories(dir, ec);
  if (ec) throw InputError(dir, 0, "cannot create the output folder: " + ec.message());
  if (!fs::is_directory(dir, ec)) throw InputError(dir, 0, "the output path exists and is not a folder");
  const std::string probe = (fs::path(dir) / (".odgs_write_probe." + std::to_string(::getpid()))).string();
  const int fd = ::open(probe.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) throw InputError(dir, 0, std::string("the output folder is not writable: ") + std::strerror(errno));
  const bool ok = ::write(fd, "odgs", 4) == 4 && ::fsync(fd) == 0;
  const int err = errno;
  ::close(fd);
  ::unlink(probe.c_str());
  if (!ok) throw InputError(dir, 0, std::string("cannot write to the output folder: ") + std::strerror(err));
}

void remove_stale_outputs(const std::string& dir, const std::vector<std::string>& names) {
  std::error_code ec;
  for (const auto& n : names) std::filesystem::remove(std::filesystem::path(dir) / n, ec);
}

}  // namespace odgs::runtime
