// SPDX-License-Identifier: MIT
// The POSIX steps under PosixFileSystem (posix_file_ops.h): errors from errno, atomic writes
// (temp file, fsync, rename, directory fsync), no-replace renames, tree removal, and the walk
// below a root through directory descriptors.
#include "posix_file_ops.h"

#include <dirent.h>
#include <fcntl.h>
#include <sys/stat.h>
#include <sys/syscall.h>
#include <unistd.h>

#include <atomic>
#include <cstdint>
#include <utility>

#include "bluenoise/service/crash_point.h"

#ifndef RENAME_NOREPLACE
#define RENAME_NOREPLACE (1 << 0)
#endif

namespace bluenoise::service {

std::string quoted(std::string_view path) {
  // (Built by append: GCC 12 warns falsely (-Wrestrict) about "'" + std::string.)
  std::string out;
  out.reserve(path.size() + 2);
  out.append(1, '\'').append(path).append(1, '\'');
  return out;
}

[[noreturn]] void fail(int err, std::string_view action, std::string_view path, ErrorCode code) {
  std::string message = "cannot " + std::string(action) + " " + quoted(path) + ": ";
  if (is_disk_full(err)) {
    throw Error(ErrorCode::Temporary, message + "disk full (" + errno_text(err) + ")");
  }
  throw Error(code, message + errno_text(err));
}

[[noreturn]] void fail_missing_is_input(int err, std::string_view action, std::string_view path) {
  fail(err, action, path, err == ENOENT ? ErrorCode::InputMissing : ErrorCode::Io);
}

std::string_view base_name(std::string_view path) {
  while (path.size() > 1 && path.back() == '/') path.remove_suffix(1);
  const std::size_t slash = path.rfind('/');
  return slash == std::string_view::npos ? path : path.substr(slash + 1);
}

int open_retry(const char* path, int flags, mode_t mode) {
  int fd = -1;
  do {
    fd = ::open(path, flags, mode);
  } while (fd < 0 && errno == EINTR);
  return fd;
}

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

EntryKind kind_of(mode_t mode) {
  if (S_ISREG(mode)) return EntryKind::Regular;
  if (S_ISDIR(mode)) return EntryKind::Directory;
  if (S_ISLNK(mode)) return EntryKind::Symlink;
  return EntryKind::Other;
}

namespace {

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

}  // namespace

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

EntryKind kind_at(int dir_fd, const std::string& name, const std::string& shown) {
  struct stat st {};
  if (::fstatat(dir_fd, name.c_str(), &st, AT_SYMLINK_NOFOLLOW) != 0) {
    if (errno == ENOENT || errno == ENOTDIR) return EntryKind::Missing;
    fail(errno, "inspect", shown);
  }
  return kind_of(st.st_mode);
}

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

}  // namespace bluenoise::service
