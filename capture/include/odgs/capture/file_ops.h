#pragma once
// The system calls write_file_atomic makes, behind one replaceable table, so that tests can
// inject the faults a robot meets (disk full on the n-th write, EIO from fsync, a rename that
// fails) and check that the previous file survives. Production code never replaces them.
#include <sys/types.h>

#include <cstddef>

namespace odgs {

struct FileOps {
  ssize_t (*write)(int fd, const void* data, std::size_t size);
  int (*fsync)(int fd);
  int (*rename)(const char* from, const char* to);
};

// The table in use (the real calls unless a ScopedFileOps is alive).
const FileOps& file_ops();

// Replaces the table for its lifetime (tests only; not for use while other threads write files).
class ScopedFileOps {
 public:
  explicit ScopedFileOps(const FileOps& ops);
  ~ScopedFileOps();
  ScopedFileOps(const ScopedFileOps&) = delete;
  ScopedFileOps& operator=(const ScopedFileOps&) = delete;

 private:
  FileOps saved_;
};

}  // namespace odgs
