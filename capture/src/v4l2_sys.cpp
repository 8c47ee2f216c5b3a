#include "odgs/capture/v4l2_sys.h"

#include <fcntl.h>
#include <sys/ioctl.h>
#include <sys/mman.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstdlib>
#include <filesystem>
#include <system_error>
#include <thread>

#include "odgs/capture/clock.h"

namespace odgs {
namespace fs = std::filesystem;

double V4l2Sys::now() { return monotonic_now(); }

void V4l2Sys::sleep(double seconds) {
  if (seconds > 0) std::this_thread::sleep_for(std::chrono::duration<double>(seconds));
}

std::vector<std::string> V4l2Sys::video_nodes(const std::string& dev_dir) {
  std::vector<std::pair<long, std::string>> found;
  std::error_code ec;
  for (fs::directory_iterator it(dev_dir, ec), end; !ec && it != end; it.increment(ec)) {
    const std::string name = it->path().filename().string();
    if (name.rfind("video", 0) != 0 || name.size() == 5) continue;
    const std::string digits = name.substr(5);
    if (!std::all_of(digits.begin(), digits.end(), [](char c) { return c >= '0' && c <= '9'; })) continue;
    found.emplace_back(std::strtol(digits.c_str(), nullptr, 10), it->path().string());
  }
  std::sort(found.begin(), found.end());
  std::vector<std::string> out;
  for (auto& f : found) out.push_back(f.second);
  return out;
}

std::vector<std::pair<std::string, std::string>> V4l2Sys::by_id_links(const std::string& dev_dir) {
  std::vector<std::pair<std::string, std::string>> out;
  std::error_code ec;
  const fs::path dir = fs::path(dev_dir) / "v4l" / "by-id";
  for (fs::directory_iterator it(dir, ec), end; !ec && it != end; it.increment(ec)) {
    std::error_code ec2;
    const fs::path target = fs::canonical(it->path(), ec2);
    if (!ec2) out.emplace_back(it->path().string(), target.string());
  }
  std::sort(out.begin(), out.end());
  return out;
}

int KernelV4l2Sys::open(const std::string& path, int flags) { return ::open(path.c_str(), flags); }
int KernelV4l2Sys::close(int fd) { return ::close(fd); }

int KernelV4l2Sys::ioctl(int fd, unsigned long request, void* arg) {
  int r;
  do {
    r = ::ioctl(fd, request, arg);
  } while (r == -1 && errno == EINTR);
  return r;
}

void* KernelV4l2Sys::mmap(std::size_t length, int prot, int flags, int fd, off_t offset) {
  return ::mmap(nullptr, length, prot, flags, fd, offset);
}
int KernelV4l2Sys::munmap(void* address, std::size_t length) { return ::munmap(address, length); }
int KernelV4l2Sys::poll(struct pollfd* fds, nfds_t count, int timeout_ms) { return ::poll(fds, count, timeout_ms); }

}  // namespace odgs
