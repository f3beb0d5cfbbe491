// SPDX-License-Identifier: MIT
// PosixFileSystem: the spool's file-system operations on a real POSIX (Linux) file system.
//
// Durability rules followed here: data is fsynced before it is renamed into place, the directory
// is fsynced after, and a failed fsync is reported and never retried (after a failed fsync the
// kernel may already have dropped the dirty pages, so a second fsync that "succeeds" proves
// nothing). Symbolic links are never followed in the last component of a path.
#include "bluenoise/service/file_system.h"

#include <dirent.h>
#include <fcntl.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <sys/statvfs.h>
#include <sys/syscall.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <cmath>
#include <cstdint>
#include <functional>
#include <string>
#include <system_error>
#include <utility>

#include "bluenoise/errors.h"
#include "bluenoise/service/crash_point.h"
#include "bluenoise/unique_fd.h"

#ifndef RENAME_NOREPLACE
#define RENAME_NOREPLACE (1 << 0)
#endif

namespace bluenoise::service {
namespace {

std::string quoted(std::string_view path) {
  // (Built by append: GCC 12 warns falsely (-Wrestrict) about "'" + std::string.)
  std::string out;
  out.reserve(path.size() + 2);
  out.append(1, '\'').append(path).append(1, '\'');
  return out;
}

std::string errno_text(int err) { return std::system_category().message(err); }

bool is_disk_full(int err) { return err == ENOSPC || err == EDQUOT; }

/// Throws bluenoise::Error for `err` while doing `action` ("cannot <action> '<path>': ...").
/// ENOSPC/EDQUOT are Temporary (disk full, retry later); everything else is `code`.
[[noreturn]] void fail(int err, std::string_view action, std::string_view path,
                       ErrorCode code = ErrorCode::Io) {
  std::string message = "cannot " + std::string(action) + " " + quoted(path) + ": ";
  if (is_disk_full(err)) {
    throw Error(ErrorCode::Temporary, message + "disk full (" + errno_text(err) + ")");
  }
  throw Error(code, message + errno_text(err));
}

/// Like fail(), but a missing file (ENOENT) is ErrorCode::InputMissing.
[[noreturn]] void fail_missing_is_input(int err, std::string_view action, std::string_view path) {
  fail(err, action, path, err == ENOENT ? ErrorCode::InputMissing : ErrorCode::Io);
}

std::string_view base_name(std::string_view path) {
  while (path.size() > 1 && path.back() == '/') path.remove_suffix(1);
  const std::size_t slash = path.rfind('/');
  return slash == std::string_view::npos ? path : path.substr(slash + 1);
}

int open_retry(const char* path, int flags, mode_t mode = 0) {
  int fd = -1;
  do {
    fd = ::open(path, flags, mode);
  } while (fd < 0 && errno == EINTR);
  return fd;
}

/// fsync of a directory so that entries created, renamed or removed in it are durable.
void fsync_dir(const std::string& dir) {
  unique_fd fd(open_retry(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC));
  if (fd.get() < 0) fail(errno, "open directory", dir);
  if (::fsync(fd.get()) != 0) fail(errno, "fsync directory", dir);
  if (const int err = fd.close_checked(); err != 0) fail(err, "close directory", dir);
}

void fsync_dirs(const std::string& a, const std::string& b) {
  fsync_dir(a);
  if (b != a) fsync_dir(b);
}

/// renameat2(RENAME_NOREPLACE). Returns 0 or errno; EINVAL/ENOSYS mean "not supported here".
int rename_noreplace_at(int from_dir, const char* from, int to_dir, const char* to) {
#ifdef SYS_renameat2
  if (::syscall(SYS_renameat2, from_dir, from, to_dir, to, RENAME_NOREPLACE) == 0) return 0;
  return errno;
#else
  (void)from_dir;
  (void)from;
  (void)to_dir;
  (void)to;
  return ENOSYS;
#endif
}

int rename_noreplace(const char* from, const char* to) {
  return rename_noreplace_at(AT_FDCWD, from, AT_FDCWD, to);
}

bool unsupported(int err) { return err == EINVAL || err == ENOSYS; }

EntryKind kind_of(mode_t mode) {
  if (S_ISREG(mode)) return EntryKind::Regular;
  if (S_ISDIR(mode)) return EntryKind::Directory;
  if (S_ISLNK(mode)) return EntryKind::Symlink;
  return EntryKind::Other;
}

/// Unique temp-file names within this process; the pid separates processes.
std::atomic<std::uint64_t> temp_counter{0};

/// Removes a temp file (relative to a directory descriptor) on scope exit unless disarmed.
class TempFileGuard {
 public:
  TempFileGuard(int dir_fd, std::string name) : dir_fd_(dir_fd), name_(std::move(name)) {}
  TempFileGuard(const TempFileGuard&) = delete;
  TempFileGuard& operator=(const TempFileGuard&) = delete;
  ~TempFileGuard() {
    if (armed_) ::unlinkat(dir_fd_, name_.c_str(), 0);
  }
  void disarm() { armed_ = false; }

 private:
  int dir_fd_;
  std::string name_;
  bool armed_ = true;
};

/// Recursively empties and removes the directory `name` inside `parent_fd` (or at `name` when
/// parent_fd is AT_FDCWD), never following symbolic links. `shown` is the path for messages.
void remove_tree_at(int parent_fd, const std::string& name, const std::string& shown) {
  struct stat st {};
  if (::fstatat(parent_fd, name.c_str(), &st, AT_SYMLINK_NOFOLLOW) != 0) {
    if (errno == ENOENT) return;
    fail(errno, "inspect", shown);
  }
  if (!S_ISDIR(st.st_mode)) {
    if (::unlinkat(parent_fd, name.c_str(), 0) != 0 && errno != ENOENT)
      fail(errno, "remove", shown);
    return;
  }
  int raw = -1;
  do {
    raw = ::openat(parent_fd, name.c_str(), O_RDONLY | O_DIRECTORY | O_NOFOLLOW | O_CLOEXEC);
  } while (raw < 0 && errno == EINTR);
  if (raw < 0) {
    if (errno == ENOENT) return;
    fail(errno, "open directory", shown);
  }
  DIR* dir = ::fdopendir(raw);
  if (dir == nullptr) {
    const int err = errno;
    ::close(raw);
    fail(err, "open directory", shown);
  }
  std::vector<std::string> names;
  for (;;) {
    errno = 0;
    const dirent* entry = ::readdir(dir);
    if (entry == nullptr) {
      if (errno != 0) {
        const int err = errno;
        ::closedir(dir);
        fail(err, "read directory", shown);
      }
      break;
    }
    const std::string_view child = entry->d_name;
    if (child != "." && child != "..") names.emplace_back(child);
  }
  try {
    for (const std::string& child : names) remove_tree_at(::dirfd(dir), child, join(shown, child));
  } catch (...) {
    ::closedir(dir);
    throw;
  }
  ::closedir(dir);
  if (::unlinkat(parent_fd, name.c_str(), AT_REMOVEDIR) != 0 && errno != ENOENT) {
    fail(errno, "remove directory", shown);
  }
}

class PosixFileLock final : public FileLock {
 public:
  explicit PosixFileLock(int fd) : fd_(fd) {}
  PosixFileLock(const PosixFileLock&) = delete;
  PosixFileLock& operator=(const PosixFileLock&) = delete;
  ~PosixFileLock() override { ::close(fd_); }  // closing the last descriptor releases the flock

 private:
  int fd_;
};

/// write_atomic() inside the open directory `dir_fd` (shown as `dir`): the temp file is created,
/// written, fsynced and renamed relative to the descriptor, so the directory cannot be swapped
/// for another one (or a link) between those steps. `path` is the destination for messages.
bool write_atomic_at(int dir_fd, const std::string& dir, const std::string& base,
                     const std::string& path, std::string_view bytes, bool no_replace) {
  // 1. Create a fresh temp file next to the destination.
  unique_fd fd;
  std::string temp;
  for (int attempt = 0;; ++attempt) {
    temp = temp_file_prefix(base) + std::to_string(::getpid()) + "-" +
           std::to_string(temp_counter.fetch_add(1));
    do {
      fd.reset(::openat(dir_fd, temp.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_NOFOLLOW | O_CLOEXEC,
                        0644));
    } while (fd.get() < 0 && errno == EINTR);
    if (fd.get() >= 0) break;
    const int err = errno;
    if (err == EEXIST && attempt < 16) continue;  // a stale temp of an earlier process
    if (err == ENOENT || err == ENOTDIR) {
      throw Error(ErrorCode::CannotCreateOutput, "cannot write " + quoted(path) + ": directory " +
                                                     quoted(dir) + " does not exist (" +
                                                     errno_text(err) + ")");
    }
    fail(err, "create temporary file " + quoted(join(dir, temp)) + " for", path);
  }
  TempFileGuard guard(dir_fd, temp);

  // 2. Write everything, 3. fsync (never retried), 4. close (errors count).
  std::size_t done = 0;
  // Test builds write in two halves so that a crash point can stop in between.
  const std::size_t half = kCrashPointsBuilt ? bytes.size() / 2 : 0;
  while (done < bytes.size()) {
    if (done >= half) crash_point_in_write(WritePhase::HalfWritten);
    const std::size_t chunk = done < half ? half - done : bytes.size() - done;
    const ssize_t n = ::write(fd.get(), bytes.data() + done, chunk);
    if (n < 0) {
      if (errno == EINTR) continue;
      fail(errno, "write", path);
    }
    if (n == 0) fail(EIO, "write", path);
    done += static_cast<std::size_t>(n);
  }
  if (::fsync(fd.get()) != 0) fail(errno, "fsync", path);
  if (const int err = fd.close_checked(); err != 0) fail(err, "close", path);

  // 5. Publish.
  crash_point_in_write(WritePhase::BeforeRename);
  const auto rename_failed = [&](int err) {
    fail(err, "rename " + quoted(join(dir, temp)) + " to", path,
         err == ENOENT || err == ENOTDIR ? ErrorCode::CannotCreateOutput : ErrorCode::Io);
  };
  if (!no_replace) {
    if (::renameat(dir_fd, temp.c_str(), dir_fd, base.c_str()) != 0) rename_failed(errno);
    guard.disarm();
  } else {
    int err = rename_noreplace_at(dir_fd, temp.c_str(), dir_fd, base.c_str());
    if (unsupported(err)) {
      // No renameat2 here (old kernel, NFS...): link(2) fails with EEXIST atomically too.
      err = ::linkat(dir_fd, temp.c_str(), dir_fd, base.c_str(), 0) == 0 ? 0 : errno;
      if (err == 0) {
        ::unlinkat(dir_fd, temp.c_str(), 0);  // before the directory fsync: durable too
        guard.disarm();
      }
    } else if (err == 0) {
      guard.disarm();
    }
    if (err == EEXIST) return false;  // guard removes the temp file
    if (err != 0) rename_failed(err);
  }

  // 6. Make the new directory entry durable.
  if (::fsync(dir_fd) != 0) {
    const int err = errno;
    // A no-replace publication is undone so that "nothing is left behind" holds and a retry can
    // commit again; a replacing one cannot be undone (the old file is gone already).
    if (no_replace) ::unlinkat(dir_fd, base.c_str(), 0);
    fail(err, "fsync directory", dir);
  }
  return true;
}

/// "a/b/c" -> {"a", "b", "c"}; an empty, "." or ".." component throws BeneathError(Escape).
std::vector<std::string> split_beneath(const std::string& root, const std::string& relative) {
  std::vector<std::string> parts;
  std::size_t begin = 0;
  while (begin <= relative.size()) {
    const std::size_t end = std::min(relative.find('/', begin), relative.size());
    parts.push_back(relative.substr(begin, end - begin));
    const std::string& part = parts.back();
    if (part.empty() || part == "." || part == "..")
      throw BeneathError(
          BeneathProblem::Escape, part,
          quoted(join(root, relative)) + ": empty, '.' and '..' components are not allowed");
    begin = end + 1;
  }
  return parts;
}

[[noreturn]] void beneath_fail(BeneathProblem problem, const std::string& root,
                               const std::string& relative, const std::string& component) {
  const std::string shown = quoted(join(root, relative));
  switch (problem) {
    case BeneathProblem::Missing:
      throw BeneathError(problem, component, shown + " does not exist");
    case BeneathProblem::Symlink:
      throw BeneathError(problem, component,
                         shown + " goes through a symbolic link (" + quoted(component) +
                             "), which is not followed");
    case BeneathProblem::NotDirectory:
      throw BeneathError(problem, component,
                         shown + ": " + quoted(component) + " is not a directory");
    case BeneathProblem::NotRegular:
    case BeneathProblem::Escape:
      break;
  }
  throw BeneathError(problem, component, shown + " is not a regular file");
}

/// What the entry `name` in `dir_fd` is, without following it (Missing if it is not there).
EntryKind kind_at(int dir_fd, const std::string& name, const std::string& shown) {
  struct stat st {};
  if (::fstatat(dir_fd, name.c_str(), &st, AT_SYMLINK_NOFOLLOW) != 0) {
    if (errno == ENOENT || errno == ENOTDIR) return EntryKind::Missing;
    fail(errno, "inspect", shown);
  }
  return kind_of(st.st_mode);
}

/// Opens `root` (following links) and then every component of `parts` but the last with
/// openat(O_NOFOLLOW | O_DIRECTORY), creating missing folders when `create`. Returns the folder
/// holding the last component, or an empty unique_fd when a folder is missing and `missing_ok`.
unique_fd open_parent_beneath(const std::string& root, const std::string& relative,
                              const std::vector<std::string>& parts, bool create, bool missing_ok) {
  unique_fd dir(open_retry(root.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC));
  if (dir.get() < 0) {
    if (errno == ENOENT && missing_ok) return unique_fd();
    if (errno == ENOENT) beneath_fail(BeneathProblem::Missing, root, relative, root);
    fail(errno, "open directory", root);
  }
  std::string shown = root;
  for (std::size_t i = 0; i + 1 < parts.size(); ++i) {
    const std::string& name = parts[i];
    shown = join(shown, name);
    for (int attempt = 0;; ++attempt) {
      int next = -1;
      do {
        next = ::openat(dir.get(), name.c_str(), O_RDONLY | O_DIRECTORY | O_NOFOLLOW | O_CLOEXEC);
      } while (next < 0 && errno == EINTR);
      if (next >= 0) {
        dir.reset(next);
        break;
      }
      const int err = errno;
      if (err == ELOOP || err == ENOTDIR) {
        const EntryKind kind = kind_at(dir.get(), name, shown);
        if (kind == EntryKind::Missing && attempt == 0) continue;  // replaced meanwhile
        beneath_fail(
            kind == EntryKind::Symlink ? BeneathProblem::Symlink : BeneathProblem::NotDirectory,
            root, relative, name);
      }
      if (err != ENOENT) fail(err, "open directory", shown);
      if (!create) {
        if (missing_ok) return unique_fd();
        beneath_fail(BeneathProblem::Missing, root, relative, name);
      }
      if (attempt > 2) fail(err, "create directory", shown);
      if (::mkdirat(dir.get(), name.c_str(), 0755) == 0) {
        if (::fsync(dir.get()) != 0) fail(errno, "fsync directory", parent_dir(shown));
      } else if (errno != EEXIST) {
        fail(errno, "create directory", shown, ErrorCode::CannotCreateOutput);
      }
    }
  }
  return dir;
}

/// Reads the open regular file `fd` (named `path` in messages) like FileSystem::read().
std::string read_open_file(unique_fd& fd, const std::string& path, std::size_t max_bytes) {
  struct stat st {};
  if (::fstat(fd.get(), &st) != 0) fail(errno, "inspect", path);
  if (!S_ISREG(st.st_mode)) {
    throw Error(ErrorCode::InvalidInput, quoted(path) + " is not a regular file");
  }
  const auto too_large = [&] {
    return Error(ErrorCode::InvalidInput,
                 quoted(path) + " is larger than " + std::to_string(max_bytes) + " bytes");
  };
  if (static_cast<std::uint64_t>(st.st_size) > max_bytes) throw too_large();
  // Read up to max_bytes + 1 so that a file that grew after fstat is still caught.
  const std::size_t cap = max_bytes == SIZE_MAX ? max_bytes : max_bytes + 1;
  std::string data;
  data.resize(static_cast<std::size_t>(st.st_size) + 1);
  std::size_t used = 0;
  for (;;) {
    if (used == data.size()) {
      if (used > max_bytes) throw too_large();
      data.resize(std::min(cap, std::max<std::size_t>(used * 2, 4096)));
    }
    const ssize_t n = ::read(fd.get(), data.data() + used, data.size() - used);
    if (n < 0) {
      if (errno == EINTR) continue;
      fail(errno, "read", path);
    }
    if (n == 0) break;
    used += static_cast<std::size_t>(n);
  }
  if (used > max_bytes) throw too_large();
  // A file rewritten in place while it was read gives a torn copy that may even parse. Renames
  // never tear (the open file keeps the old inode); in-place writes change size or times.
  struct stat after {};
  if (::fstat(fd.get(), &after) != 0) fail(errno, "inspect", path);
  if (after.st_size != st.st_size || static_cast<std::size_t>(after.st_size) != used ||
      after.st_mtim.tv_sec != st.st_mtim.tv_sec || after.st_mtim.tv_nsec != st.st_mtim.tv_nsec ||
      after.st_ctim.tv_sec != st.st_ctim.tv_sec || after.st_ctim.tv_nsec != st.st_ctim.tv_nsec) {
    throw Error(ErrorCode::Temporary,
                quoted(path) +
                    " changed while it was being read (written in place?); write it "
                    "elsewhere and rename it into place");
  }
  data.resize(used);
  return data;
}

}  // namespace

std::string join(std::string_view a, std::string_view b) {
  if (a.empty()) return std::string(b);
  if (b.empty()) return std::string(a);
  std::string out(a);
  if (out.back() != '/') out += '/';
  out += b;
  return out;
}

std::string parent_dir(std::string_view path) {
  while (path.size() > 1 && path.back() == '/') path.remove_suffix(1);
  const std::size_t slash = path.rfind('/');
  if (slash == std::string_view::npos) return ".";
  std::string_view dir = path.substr(0, slash);
  while (dir.size() > 1 && dir.back() == '/') dir.remove_suffix(1);
  return dir.empty() ? "/" : std::string(dir);
}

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

// --- The defaults: component checks with kind(), then the plain operations ------------------

namespace {

/// Checks every component of root/relative with kind(); returns the full path. Middle folders
/// that are missing are created when `create`; otherwise a missing one returns "" if
/// `missing_ok`. The last component must be a regular file (`last_must_exist`) or missing.
std::string walk_beneath(FileSystem& fs, const std::string& root, const std::string& relative,
                         bool create, bool missing_ok, bool last_must_exist) {
  const std::vector<std::string> parts = split_beneath(root, relative);
  std::string path = root;
  for (std::size_t i = 0; i < parts.size(); ++i) {
    path = join(path, parts[i]);
    const bool last = i + 1 == parts.size();
    const EntryKind kind = fs.kind(path);
    if (kind == EntryKind::Symlink) beneath_fail(BeneathProblem::Symlink, root, relative, parts[i]);
    if (kind == EntryKind::Missing) {
      if (last && !last_must_exist) break;
      if (!last && create) {
        fs.make_dirs(path);
        continue;
      }
      if (missing_ok) return "";
      beneath_fail(BeneathProblem::Missing, root, relative, parts[i]);
    }
    if (last ? kind != EntryKind::Regular : kind != EntryKind::Directory)
      beneath_fail(last ? BeneathProblem::NotRegular : BeneathProblem::NotDirectory, root, relative,
                   parts[i]);
  }
  return path;
}

}  // namespace

std::string FileSystem::read_beneath(const std::string& root, const std::string& relative,
                                     std::size_t max_bytes, FileIdentity* identity) {
  const std::string path = walk_beneath(*this, root, relative, false, false, true);
  if (identity != nullptr) *identity = {0, std::hash<std::string>{}(path)};
  return read(path, max_bytes);
}

void FileSystem::write_beneath(const std::string& root, const std::string& relative,
                               std::string_view bytes) {
  make_dirs(root);
  write_atomic(walk_beneath(*this, root, relative, true, false, false), bytes, false);
}

void FileSystem::remove_beneath(const std::string& root, const std::string& relative) {
  try {
    const std::string path = walk_beneath(*this, root, relative, false, true, false);
    if (!path.empty() && kind(path) == EntryKind::Regular) remove(path);
  } catch (const BeneathError&) {
  }
}

void FileSystem::remove_temps_beneath(const std::string& root, const std::string& relative) {
  std::string path;
  try {
    path = walk_beneath(*this, root, relative, false, true, false);
  } catch (const BeneathError&) {
    return;
  }
  if (path.empty()) return;
  const std::string dir = parent_dir(path);
  const std::string prefix = temp_file_prefix(relative.substr(relative.rfind('/') + 1));
  for (const DirEntry& e : list(dir))
    if (e.kind == EntryKind::Regular && e.name.starts_with(prefix)) remove(join(dir, e.name));
}

std::optional<FileIdentity> FileSystem::identity_beneath(const std::string& root,
                                                         const std::string& relative) {
  std::string path;
  try {
    path = walk_beneath(*this, root, relative, false, true, false);
  } catch (const BeneathError& e) {
    if (e.problem() == BeneathProblem::NotRegular) return FileIdentity{1, 0};  // not a file
    return std::nullopt;
  }
  if (path.empty() || kind(path) == EntryKind::Missing) return std::nullopt;
  return FileIdentity{0, std::hash<std::string>{}(path)};
}

std::string temp_file_prefix(std::string_view base) {
  std::string prefix = ".";
  prefix.append(base.substr(0, 200)).append(".tmp-");
  return prefix;
}

}  // namespace bluenoise::service
