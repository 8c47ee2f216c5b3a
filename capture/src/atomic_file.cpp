#include <fcntl.h>
#include <unistd.h>

#include <signal.h>

#include <atomic>
#include <climits>
#include <cstdio>
#include <cstdlib>
#include <cerrno>
#include <cstring>
#include <filesystem>
#include <string>
#include <vector>

#include "odgs/capture/error.h"
#include "odgs/capture/file_ops.h"
#include "odgs/capture/log_io.h"

namespace odgs {

namespace {
FileOps& current_file_ops() {
  static FileOps ops{&::write, &::fsync, &std::rename};
  return ops;
}
}  // namespace

const FileOps& file_ops() { return current_file_ops(); }
ScopedFileOps::ScopedFileOps(const FileOps& ops) : saved_(current_file_ops()) { current_file_ops() = ops; }
ScopedFileOps::~ScopedFileOps() { current_file_ops() = saved_; }

// Temp files are named ".<name>.tmp.<pid>.<counter>" next to the target; a write killed
// mid-way (kill -9, power cut) leaves one behind. Those whose writer is gone are removed; a
// live pid may be writing right now, so its files stay (as do this process's own: another
// thread may be writing).
void remove_stale_temp_files(const std::string& path) {
  namespace fs = std::filesystem;
  const fs::path target(path);
  const fs::path dir = target.has_parent_path() ? target.parent_path() : fs::path(".");
  const std::string prefix = "." + target.filename().string() + ".tmp.";
  std::vector<fs::path> stale;
  std::error_code ec;
  for (fs::directory_iterator it(dir, ec), end; !ec && it != end; it.increment(ec)) {
    const std::string name = it->path().filename().string();
    if (name.compare(0, prefix.size(), prefix) != 0) continue;
    const char* p = name.c_str() + prefix.size();
    char* after = nullptr;
    errno = 0;
    const long pid = std::strtol(p, &after, 10);
    if (errno != 0 || after == p || *after != '.' || pid <= 0 || pid > INT_MAX || pid == ::getpid()) continue;
    if (::kill(static_cast<pid_t>(pid), 0) == 0 || errno != ESRCH) continue;  // alive (or not ours to judge)
    stale.push_back(it->path());
  }
  for (const auto& f : stale) fs::remove(f, ec);  // best effort: a leftover only costs disk space
}

void write_file_atomic(const std::string& path, const std::string& data) {
  namespace fs = std::filesystem;
  remove_stale_temp_files(path);
  const FileOps ops = file_ops();
  const fs::path target(path);
  const fs::path dir = target.has_parent_path() ? target.parent_path() : fs::path(".");
  // pid + a process-wide counter: two threads saving the same path must not share a
  // temp file (they would truncate each other's data and one rename would fail).
  static std::atomic<unsigned long long> counter{0};
  const std::string tmp = (dir / ("." + target.filename().string() + ".tmp." + std::to_string(::getpid()) + "." +
                                  std::to_string(counter.fetch_add(1))))
                              .string();
  const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) throw InputError(path, 0, "cannot write (temp file " + tmp + "): " + std::strerror(errno));
  std::size_t done = 0;
  while (done < data.size()) {
    const ssize_t n = ops.write(fd, data.data() + done, data.size() - done);
    if (n < 0) {
      if (errno == EINTR) continue;
      const int e = errno;
      ::close(fd);
      ::unlink(tmp.c_str());
      throw InputError(path, 0, "write failed (temp file " + tmp + "): " + std::strerror(e));
    }
    done += static_cast<std::size_t>(n);
  }
  // Close also when fsync fails (the descriptor would leak otherwise); report the first error.
  const int synced = ops.fsync(fd);
  const int sync_errno = errno;
  const int closed = ::close(fd);
  if (synced != 0 || closed != 0) {
    const int e = synced != 0 ? sync_errno : errno;
    ::unlink(tmp.c_str());
    throw InputError(path, 0, "fsync/close failed (temp file " + tmp + "): " + std::strerror(e));
  }
  if (ops.rename(tmp.c_str(), path.c_str()) != 0) {
    const int e = errno;
    ::unlink(tmp.c_str());
    throw InputError(path, 0, std::string("rename failed: ") + std::strerror(e));
  }
  // Persist the directory entry too, so a power cut cannot lose the rename.
  const int dfd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (dfd >= 0) {
    ::fsync(dfd);
    ::close(dfd);
  }
}

}  // namespace odgs
