// SPDX-License-Identifier: MIT
// PosixFileSystem: the spool's file-system operations on a real POSIX (Linux) file system.
//
// Durability rules followed here: data is fsynced before it is renamed into place, the directory
// is fsynced after, and a failed fsync is reported and never retried (after a failed fsync the
// kernel may already have dropped the dirty pages, so a second fsync that "succeeds" proves
// nothing). Symbolic links are never followed in the last component of a path.
#include <dirent.h>
#include <fcntl.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <sys/statvfs.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <functional>
#include <string>

#include "bluenoise/errors.h"
#include "bluenoise/service/crash_point.h"
#include "bluenoise/service/file_system.h"
#include "posix_file_ops.h"

namespace bluenoise::service {
namespace {

class PosixFileLock final : public FileLock {
 public:
  explicit PosixFileLock(int fd) : fd_(fd) {}
  PosixFileLock(const PosixFileLock&) = delete;
  PosixFileLock& operator=(const PosixFileLock&) = delete;
  ~PosixFileLock() override { ::close(fd_); }  // closing the last descriptor releases the flock

 private:
  int fd_;
};

}  // namespace

std::vector<DirEntry> PosixFileSystem::list(const std::string& dir) {
  std::vector<DirEntry> entries;
  const int raw = open_retry(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (raw < 0) {
    if (errno == ENOENT) return entries;
    fail(errno, "list directory", dir);
  }
  DIR* d = ::fdopendir(raw);
  if (d == nullptr) {
    const int err = errno;
    ::close(raw);
    fail(err, "list directory", dir);
  }
  for (;;) {
    errno = 0;
    const dirent* entry = ::readdir(d);
    if (entry == nullptr) {
      if (errno != 0) {
        const int err = errno;
        ::closedir(d);
        fail(err, "list directory", dir);
      }
      break;
    }
    const std::string_view name = entry->d_name;
    if (name == "." || name == "..") continue;
    struct stat st {};
    if (::fstatat(::dirfd(d), entry->d_name, &st, AT_SYMLINK_NOFOLLOW) != 0) {
      if (errno == ENOENT) continue;  // removed (or renamed away) since readdir: not there
      const int err = errno;
      ::closedir(d);
      fail(err, "inspect", join(dir, name));
    }
    entries.push_back({std::string(name), kind_of(st.st_mode)});
  }
  ::closedir(d);
  std::sort(entries.begin(), entries.end(),
            [](const DirEntry& x, const DirEntry& y) { return x.name < y.name; });
  return entries;
}

EntryKind PosixFileSystem::kind(const std::string& path) {
  struct stat st {};
  if (::lstat(path.c_str(), &st) != 0) {
    if (errno == ENOENT || errno == ENOTDIR) return EntryKind::Missing;
    fail(errno, "inspect", path);
  }
  return kind_of(st.st_mode);
}

void PosixFileSystem::make_dirs(const std::string& dir) {
  if (dir.empty()) throw Error(ErrorCode::Io, "cannot create a directory with an empty name");
  std::string prefix;
  if (dir.front() == '/') prefix = "/";
  std::size_t pos = 0;
  while (pos < dir.size()) {
    std::size_t end = dir.find('/', pos);
    if (end == std::string::npos) end = dir.size();
    const std::string_view component = std::string_view(dir).substr(pos, end - pos);
    pos = end + 1;
    if (component.empty()) continue;  // "a//b", leading or trailing '/'
    const std::string parent = prefix.empty() ? "." : prefix;
    prefix = join(prefix, component);
    for (int attempt = 0;; ++attempt) {
      // stat, not lstat: like mkdir -p, an existing link to a directory is fine (a spool or
      // root below a symlinked ancestor). Job paths are confined separately, component by
      // component, in job_runner.cpp.
      struct stat st {};
      if (::stat(prefix.c_str(), &st) == 0) {
        if (S_ISDIR(st.st_mode)) break;
        throw Error(ErrorCode::Io, "cannot create directory " + quoted(dir) + ": " +
                                       quoted(prefix) + " exists and is not a directory");
      }
      if (errno != ENOENT) fail(errno, "create directory", prefix);
      if (::mkdir(prefix.c_str(), 0755) == 0) {
        fsync_dir(parent);
        break;
      }
      // EEXIST: created concurrently; look again what it is (once).
      if (errno != EEXIST || attempt > 0) fail(errno, "create directory", prefix);
    }
  }
}

std::string PosixFileSystem::read(const std::string& path, std::size_t max_bytes) {
  // O_NONBLOCK: opening a FIFO must not wait for a writer; it is rejected by fstat below.
  unique_fd fd(open_retry(path.c_str(), O_RDONLY | O_NOFOLLOW | O_CLOEXEC | O_NONBLOCK));
  if (fd.get() < 0) {
    const int err = errno;
    if (err == ELOOP) {
      throw Error(ErrorCode::InvalidInput,
                  quoted(path) + " is a symbolic link, not a regular file");
    }
    if (err == ENXIO) {  // a socket or a device without a driver
      throw Error(ErrorCode::InvalidInput, quoted(path) + " is not a regular file");
    }
    fail_missing_is_input(err, "open", path);
  }
  return read_open_file(fd, path, max_bytes);
}

bool PosixFileSystem::write_atomic(const std::string& path, std::string_view bytes,
                                   bool no_replace) {
  const std::string dir = parent_dir(path);
  const std::string base(base_name(path));
  if (base.empty() || base == "." || base == ".." || base == "/") {
    throw Error(ErrorCode::CannotCreateOutput,
                "cannot write " + quoted(path) + ": not a file name");
  }
  unique_fd dir_fd(open_retry(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC));
  if (dir_fd.get() < 0) {
    const int err = errno;
    if (err == ENOENT || err == ENOTDIR) {
      throw Error(ErrorCode::CannotCreateOutput, "cannot write " + quoted(path) + ": directory " +
                                                     quoted(dir) + " does not exist (" +
                                                     errno_text(err) + ")");
    }
    fail(err, "open directory " + quoted(dir) + " for", path);
  }
  return write_atomic_at(dir_fd.get(), dir, base, path, bytes, no_replace);
}

bool PosixFileSystem::rename(const std::string& from, const std::string& to, bool no_replace) {
  int err = 0;
  if (!no_replace) {
    err = ::rename(from.c_str(), to.c_str()) == 0 ? 0 : errno;
  } else {
    err = rename_noreplace(from.c_str(), to.c_str());
    if (unsupported(err)) {
      err = ::link(from.c_str(), to.c_str()) == 0 ? 0 : errno;
      if (err == EPERM && kind(from) == EntryKind::Directory) {
        // Directories cannot be hard-linked: check, then rename (best effort, not atomic; a
        // non-empty existing directory still makes rename fail with ENOTEMPTY).
        if (kind(to) != EntryKind::Missing) return false;
        err = ::rename(from.c_str(), to.c_str()) == 0 ? 0 : errno;
        if (err == ENOTEMPTY) err = EEXIST;
      } else if (err == 0 && ::unlink(from.c_str()) != 0) {
        err = errno;
        // ENOENT: someone else moved `from` meanwhile; they won, so undo our link.
        ::unlink(to.c_str());
        if (err == ENOENT) return false;
        fail(err, "remove", from);
      }
    }
  }
  if (err == EEXIST && no_replace) return false;
  if (err == ENOENT && kind(from) == EntryKind::Missing) return false;
  if (err != 0) fail(err, "rename " + quoted(from) + " to", to);
  fsync_dirs(parent_dir(from), parent_dir(to));
  return true;
}

void PosixFileSystem::remove(const std::string& path) {
  if (::unlink(path.c_str()) == 0) return;
  int err = errno;
  if (err == ENOENT) return;
  if (err == EISDIR || err == EPERM) {
    if (::rmdir(path.c_str()) == 0) return;
    if (errno == ENOENT) return;
    if (errno != ENOTDIR) err = errno;  // ENOTDIR: it was not a directory; report unlink's error
  }
  fail(err, "remove", path);
}

void PosixFileSystem::remove_tree(const std::string& path) { remove_tree_at(AT_FDCWD, path, path); }

double PosixFileSystem::mtime(const std::string& path) {
  struct stat st {};
  if (::lstat(path.c_str(), &st) != 0) fail_missing_is_input(errno, "inspect", path);
  return static_cast<double>(st.st_mtim.tv_sec) + static_cast<double>(st.st_mtim.tv_nsec) * 1e-9;
}

void PosixFileSystem::set_mtime(const std::string& path, double seconds) {
  if (!std::isfinite(seconds)) {
    throw Error(ErrorCode::Internal,
                "cannot set the modification time of " + quoted(path) + ": time is not finite");
  }
  const double whole = std::floor(seconds);
  auto nanos = static_cast<long>(std::llround((seconds - whole) * 1e9));
  auto secs = static_cast<time_t>(whole);
  if (nanos >= 1'000'000'000L) {
    nanos -= 1'000'000'000L;
    ++secs;
  }
  struct timespec times[2] = {};
  times[0].tv_sec = 0;
  times[0].tv_nsec = UTIME_OMIT;  // access time unchanged
  times[1].tv_sec = secs;
  times[1].tv_nsec = nanos;
  if (::utimensat(AT_FDCWD, path.c_str(), times, AT_SYMLINK_NOFOLLOW) != 0) {
    fail_missing_is_input(errno, "set the modification time of", path);
  }
}

std::unique_ptr<FileLock> PosixFileSystem::try_lock(const std::string& path) {
  // Lock files are removed by whoever holds them (recovery of a dead instance), so a lock taken
  // on a file that was unlinked after we opened it protects nothing: check that the path still
  // names the locked file, and start again if not.
  for (;;) {
    unique_fd fd(open_retry(path.c_str(), O_RDWR | O_CREAT | O_NOFOLLOW | O_CLOEXEC, 0644));
    if (fd.get() < 0) fail(errno, "open lock file", path);
    int rc = 0;
    do {
      rc = ::flock(fd.get(), LOCK_EX | LOCK_NB);
    } while (rc != 0 && errno == EINTR);
    if (rc != 0) {
      if (errno == EWOULDBLOCK) return nullptr;
      fail(errno, "lock", path);
    }
    struct stat locked {
    }, named{};
    if (::fstat(fd.get(), &locked) != 0) fail(errno, "stat lock file", path);
    if (::lstat(path.c_str(), &named) == 0 && named.st_ino == locked.st_ino &&
        named.st_dev == locked.st_dev)
      return std::make_unique<PosixFileLock>(fd.release());
  }
}

std::uint64_t PosixFileSystem::free_bytes(const std::string& dir) {
  struct statvfs st {};
  int rc = 0;
  do {
    rc = ::statvfs(dir.c_str(), &st);
  } while (rc != 0 && errno == EINTR);
  if (rc != 0) fail_missing_is_input(errno, "query free space of", dir);
  return static_cast<std::uint64_t>(st.f_bavail) * static_cast<std::uint64_t>(st.f_frsize);
}

std::string PosixFileSystem::read_beneath(const std::string& root, const std::string& relative,
                                          std::size_t max_bytes, FileIdentity* identity) {
  const std::vector<std::string> parts = split_beneath(root, relative);
  const unique_fd dir = open_parent_beneath(root, relative, parts, false, false);
  const std::string path = join(root, relative);
  unique_fd fd;
  do {
    fd.reset(
        ::openat(dir.get(), parts.back().c_str(), O_RDONLY | O_NOFOLLOW | O_CLOEXEC | O_NONBLOCK));
  } while (fd.get() < 0 && errno == EINTR);
  if (fd.get() < 0) {
    const int err = errno;
    if (err == ELOOP) beneath_fail(BeneathProblem::Symlink, root, relative, parts.back());
    if (err == ENOENT) beneath_fail(BeneathProblem::Missing, root, relative, parts.back());
    if (err == ENXIO) beneath_fail(BeneathProblem::NotRegular, root, relative, parts.back());
    fail(err, "open", path);
  }
  struct stat st {};
  if (::fstat(fd.get(), &st) != 0) fail(errno, "inspect", path);
  if (!S_ISREG(st.st_mode)) beneath_fail(BeneathProblem::NotRegular, root, relative, parts.back());
  if (identity != nullptr) *identity = {st.st_dev, st.st_ino};
  return read_open_file(fd, path, max_bytes);
}

void PosixFileSystem::write_beneath(const std::string& root, const std::string& relative,
                                    std::string_view bytes) {
  const std::vector<std::string> parts = split_beneath(root, relative);
  make_dirs(root);
  const unique_fd dir = open_parent_beneath(root, relative, parts, true, false);
  const std::string path = join(root, relative);
  switch (kind_at(dir.get(), parts.back(), path)) {
    case EntryKind::Missing:
    case EntryKind::Regular:
      break;
    case EntryKind::Symlink:
      beneath_fail(BeneathProblem::Symlink, root, relative, parts.back());
    default:
      beneath_fail(BeneathProblem::NotRegular, root, relative, parts.back());
  }
  write_atomic_at(dir.get(), parent_dir(path), parts.back(), path, bytes, false);
}

void PosixFileSystem::remove_beneath(const std::string& root, const std::string& relative) {
  const std::vector<std::string> parts = split_beneath(root, relative);
  const unique_fd dir = open_parent_beneath(root, relative, parts, false, true);
  if (dir.get() < 0) return;
  if (::unlinkat(dir.get(), parts.back().c_str(), 0) != 0 && errno != ENOENT)
    fail(errno, "remove", join(root, relative));
}

void PosixFileSystem::remove_temps_beneath(const std::string& root, const std::string& relative) {
  const std::vector<std::string> parts = split_beneath(root, relative);
  unique_fd dir = open_parent_beneath(root, relative, parts, false, true);
  if (dir.get() < 0) return;
  const std::string shown = parent_dir(join(root, relative));
  DIR* d = ::fdopendir(dir.get());
  if (d == nullptr) fail(errno, "list directory", shown);
  const int fd = dir.release();  // owned by `d` now
  const std::string prefix = temp_file_prefix(parts.back());
  std::vector<std::string> temps;
  for (;;) {
    errno = 0;
    const dirent* entry = ::readdir(d);
    if (entry == nullptr) break;
    if (std::string_view(entry->d_name).starts_with(prefix)) temps.emplace_back(entry->d_name);
  }
  for (const std::string& name : temps)
    if (kind_at(fd, name, join(shown, name)) == EntryKind::Regular) ::unlinkat(fd, name.c_str(), 0);
  ::closedir(d);
}

std::optional<FileIdentity> PosixFileSystem::identity_beneath(const std::string& root,
                                                              const std::string& relative) {
  const std::vector<std::string> parts = split_beneath(root, relative);
  const unique_fd dir = open_parent_beneath(root, relative, parts, false, true);
  if (dir.get() < 0) return std::nullopt;
  struct stat st {};
  if (::fstatat(dir.get(), parts.back().c_str(), &st, AT_SYMLINK_NOFOLLOW) != 0) {
    if (errno == ENOENT) return std::nullopt;
    fail(errno, "inspect", join(root, relative));
  }
  return FileIdentity{st.st_dev, st.st_ino};
}

}  // namespace bluenoise::service
