// SPDX-License-Identifier: MIT
#include "file_bytes.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <new>
#include <stdexcept>
#include <system_error>
#include <utility>

#include "bluenoise/errors.h"
#include "bluenoise/unique_fd.h"

namespace bluenoise::detail {

namespace {

std::string errno_text(int e) { return std::generic_category().message(e); }

ErrorCode write_error_code(int e) {
  return (e == ENOSPC || e == EDQUOT) ? ErrorCode::Temporary : ErrorCode::Io;
}

}  // namespace

std::string read_whole_file(const std::filesystem::path& path) {
  const std::string name = path.string();
  // O_NONBLOCK: opening a FIFO must not hang; it is rejected below as not a regular file.
  unique_fd fd(::open(path.c_str(), O_RDONLY | O_CLOEXEC | O_NONBLOCK));
  if (fd.get() < 0) {
    const int e = errno;
    throw Error(ErrorCode::InputMissing, "cannot open '" + name + "': " + errno_text(e));
  }
  struct stat st {};
  if (::fstat(fd.get(), &st) != 0) {
    const int e = errno;
    throw Error(ErrorCode::Io, "cannot read '" + name + "': " + errno_text(e));
  }
  if (S_ISDIR(st.st_mode))
    throw Error(ErrorCode::InputMissing, "cannot open '" + name + "': " + errno_text(EISDIR));
  if (!S_ISREG(st.st_mode))
    throw Error(ErrorCode::InputMissing, "cannot open '" + name + "': not a regular file");
  std::string bytes;
  try {
    bytes.resize(static_cast<std::size_t>(st.st_size));
    std::size_t used = 0;
    while (true) {
      if (used == bytes.size()) bytes.resize(bytes.size() + 65536);  // the file grew
      const ssize_t n = ::read(fd.get(), bytes.data() + used, bytes.size() - used);
      if (n < 0) {
        if (errno == EINTR) continue;
        const int e = errno;
        throw Error(ErrorCode::Io, "cannot read '" + name + "': " + errno_text(e));
      }
      if (n == 0) break;
      used += static_cast<std::size_t>(n);
    }
    bytes.resize(used);
  } catch (const std::bad_alloc&) {
    throw Error(ErrorCode::InvalidInput, "'" + name + "': file too large to read into memory");
  } catch (const std::length_error&) {
    throw Error(ErrorCode::InvalidInput, "'" + name + "': file too large to read into memory");
  }
  return bytes;
}

void write_whole_file(const std::filesystem::path& path, std::string_view bytes) {
  const std::string name = path.string();
  unique_fd fd(::open(path.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644));
  if (fd.get() < 0) {
    const int e = errno;
    throw Error((e == ENOSPC || e == EDQUOT) ? ErrorCode::Temporary : ErrorCode::CannotCreateOutput,
                "cannot create '" + name + "': " + errno_text(e));
  }
  // Only a regular file we truncated is removed on failure (never a device such as /dev/full).
  struct stat st {};
  const bool regular = ::fstat(fd.get(), &st) == 0 && S_ISREG(st.st_mode);
  auto give_up = [&](int e) {
    fd.reset();
    if (regular) ::unlink(path.c_str());
    throw Error(write_error_code(e), "cannot write '" + name + "': " + errno_text(e));
  };
  std::size_t done = 0;
  while (done < bytes.size()) {
    const ssize_t n = ::write(fd.get(), bytes.data() + done, bytes.size() - done);
    if (n < 0) {
      if (errno == EINTR) continue;
      give_up(errno);
    }
    done += static_cast<std::size_t>(n);
  }
  if (const int e = fd.close_checked(); e != 0) {
    if (regular) ::unlink(path.c_str());
    throw Error(write_error_code(e), "cannot write '" + name + "': " + errno_text(e));
  }
}

}  // namespace bluenoise::detail
