#pragma once
// The only way the V4L2 backend reaches the kernel: open/close/ioctl/mmap/munmap/poll,
// plus the clock and sleep it uses while recovering. Production uses KernelV4l2Sys; tests
// inject a scripted fake device (tests/capture/fake_v4l2_device.h). Calls follow the
// syscall convention: -1 (MAP_FAILED for mmap) and errno on failure.
#include <poll.h>
#include <sys/types.h>

#include <cstddef>
#include <string>
#include <utility>
#include <vector>

namespace odgs {

class V4l2Sys {
 public:
  virtual ~V4l2Sys() = default;
  virtual int open(const std::string& path, int flags) = 0;
  virtual int close(int fd) = 0;
  virtual int ioctl(int fd, unsigned long request, void* arg) = 0;
  virtual void* mmap(std::size_t length, int prot, int flags, int fd, off_t offset) = 0;
  virtual int munmap(void* address, std::size_t length) = 0;
  virtual int poll(struct pollfd* fds, nfds_t count, int timeout_ms) = 0;
  // CLOCK_MONOTONIC seconds and a sleep on the same clock (a fake advances its own time).
  virtual double now();
  virtual void sleep(double seconds);
  // Video nodes in `dev_dir` ("/dev/video0", ...) in numeric order, and the
  // /dev/v4l/by-id links with the node each one points to.
  virtual std::vector<std::string> video_nodes(const std::string& dev_dir);
  virtual std::vector<std::pair<std::string, std::string>> by_id_links(const std::string& dev_dir);
};

// Real syscalls (ioctl retried on EINTR).
class KernelV4l2Sys final : public V4l2Sys {
 public:
  int open(const std::string& path, int flags) override;
  int close(int fd) override;
  int ioctl(int fd, unsigned long request, void* arg) override;
  void* mmap(std::size_t length, int prot, int flags, int fd, off_t offset) override;
  int munmap(void* address, std::size_t length) override;
  int poll(struct pollfd* fds, nfds_t count, int timeout_ms) override;
};

}  // namespace odgs
