// SPDX-License-Identifier: MIT
// Ownership of a POSIX file descriptor: closed exactly once, on destruction or reset(). Movable,
// not copyable. A negative value means "no descriptor".
#pragma once

#include <unistd.h>

#include <cerrno>
#include <utility>

namespace bluenoise {

class unique_fd {
 public:
  unique_fd() = default;
  explicit unique_fd(int fd) : fd_(fd) {}
  unique_fd(const unique_fd&) = delete;
  unique_fd& operator=(const unique_fd&) = delete;
  unique_fd(unique_fd&& other) noexcept : fd_(other.release()) {}
  unique_fd& operator=(unique_fd&& other) noexcept {
    reset(other.release());
    return *this;
  }
  ~unique_fd() { reset(); }

  /// The descriptor, still owned (-1 when none).
  [[nodiscard]] int get() const { return fd_; }
  /// Gives up ownership without closing; returns the descriptor (-1 when none).
  [[nodiscard]] int release() { return std::exchange(fd_, -1); }
  /// Closes the owned descriptor (a close error is ignored) and takes `fd` instead.
  void reset(int fd = -1) {
    if (fd_ >= 0 && fd_ != fd) ::close(fd_);
    fd_ = fd;
  }
  /// Closes now and returns 0 or the errno of close(2). Never retried: on Linux the descriptor
  /// is gone even when close fails.
  int close_checked() {
    const int fd = release();
    if (fd < 0) return 0;
    return ::close(fd) == 0 ? 0 : errno;
  }

 private:
  int fd_ = -1;
};

}  // namespace bluenoise
