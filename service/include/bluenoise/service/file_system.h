// SPDX-License-Identifier: MIT
// The file-system operations the spool needs, behind an interface so the watcher and runner
// logic can be tested against an in-memory file system and clock (tests/memory_file_system.h).
// Paths are plain strings joined with '/'. Every failure throws bluenoise::Error naming the
// path: ErrorCode::Temporary for ENOSPC/EDQUOT (disk full: retry later), ErrorCode::InputMissing
// for a missing file, ErrorCode::Io otherwise.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

namespace bluenoise::service {

/// What lstat says (symbolic links are never followed).
enum class EntryKind { Missing, Regular, Directory, Symlink, Other };

struct DirEntry {
  std::string name;
  EntryKind kind = EntryKind::Other;
};

/// An exclusive advisory lock; released when destroyed.
class FileLock {
 public:
  virtual ~FileLock() = default;
};

class FileSystem {
 public:
  virtual ~FileSystem() = default;

  /// Entries of `dir` except "." and "..", sorted by name. A missing directory is empty.
  [[nodiscard]] virtual std::vector<DirEntry> list(const std::string& dir) = 0;
  [[nodiscard]] virtual EntryKind kind(const std::string& path) = 0;
  /// mkdir -p (existing directories are fine; an existing non-directory throws).
  virtual void make_dirs(const std::string& dir) = 0;

  /// Reads a regular file without following a symlink in its last component. Throws
  /// InvalidInput if it is larger than max_bytes or not a regular file, Temporary if it changed
  /// (size, mtime or ctime) while it was being read.
  [[nodiscard]] virtual std::string read(const std::string& path, std::size_t max_bytes) = 0;

  /// Durable atomic publication: writes a temp file in the destination directory, fsyncs it,
  /// renames it over `path` (or, with no_replace, links it and fails if `path` exists), then
  /// fsyncs the directory. Returns false only when no_replace and `path` already existed; the
  /// destination is then untouched. On failure nothing is left behind.
  virtual bool write_atomic(const std::string& path, std::string_view bytes, bool no_replace) = 0;

  /// rename(2), then fsync of both directories. Returns false if `from` does not exist (another
  /// instance won the race) or, with no_replace, if `to` exists.
  virtual bool rename(const std::string& from, const std::string& to, bool no_replace) = 0;
  /// Removes a file or an empty directory; a missing path is fine.
  virtual void remove(const std::string& path) = 0;
  /// rm -r (never follows symlinks).
  virtual void remove_tree(const std::string& path) = 0;

  /// Modification time in seconds since the epoch (the spool keeps due times of deferred jobs
  /// and enqueue times there).
  [[nodiscard]] virtual double mtime(const std::string& path) = 0;
  virtual void set_mtime(const std::string& path, double seconds) = 0;

  /// Takes an exclusive lock on `path` (creating it) without blocking; nullptr if another
  /// process or object holds it.
  [[nodiscard]] virtual std::unique_ptr<FileLock> try_lock(const std::string& path) = 0;

  /// Bytes available to an unprivileged user on the file system holding `dir`.
  [[nodiscard]] virtual std::uint64_t free_bytes(const std::string& dir) = 0;
};

/// The real thing: POSIX calls, O_NOFOLLOW, fsync, flock, renameat2(RENAME_NOREPLACE) or link.
class PosixFileSystem final : public FileSystem {
 public:
  std::vector<DirEntry> list(const std::string& dir) override;
  EntryKind kind(const std::string& path) override;
  void make_dirs(const std::string& dir) override;
  std::string read(const std::string& path, std::size_t max_bytes) override;
  bool write_atomic(const std::string& path, std::string_view bytes, bool no_replace) override;
  bool rename(const std::string& from, const std::string& to, bool no_replace) override;
  void remove(const std::string& path) override;
  void remove_tree(const std::string& path) override;
  double mtime(const std::string& path) override;
  void set_mtime(const std::string& path, double seconds) override;
  std::unique_ptr<FileLock> try_lock(const std::string& path) override;
  std::uint64_t free_bytes(const std::string& dir) override;
};

/// "a/b" + "c" -> "a/b/c" (no normalisation).
[[nodiscard]] std::string join(std::string_view a, std::string_view b);
/// Directory part of a path ("a/b/c" -> "a/b", "c" -> ".").
[[nodiscard]] std::string parent_dir(std::string_view path);

}  // namespace bluenoise::service
