// SPDX-License-Identifier: MIT
// The file-system operations the spool needs, behind an interface so the watcher and runner
// logic can be tested against an in-memory file system and clock (tests/memory_file_system.h).
// Paths are plain strings joined with '/'. Every failure throws bluenoise::Error naming the
// path: ErrorCode::Temporary for ENOSPC/EDQUOT (disk full: retry later), ErrorCode::InputMissing
// for a missing file, ErrorCode::Io otherwise.
#pragma once

#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "bluenoise/errors.h"

namespace bluenoise::service {

/// What lstat says (symbolic links are never followed).
enum class EntryKind { Missing, Regular, Directory, Symlink, Other };

struct DirEntry {
  std::string name;
  EntryKind kind = EntryKind::Other;
};

/// Why a path below a root could not be resolved (BeneathError::problem).
enum class BeneathProblem {
  Missing,       ///< a component does not exist
  Symlink,       ///< a component is a symbolic link (never followed)
  NotDirectory,  ///< a middle component is not a directory
  NotRegular,    ///< the last component exists and is not a regular file
  Escape,        ///< an empty, "." or ".." component
};

/// Thrown by the *_beneath operations for a path that cannot be resolved below its root without
/// leaving it; `component` is the offending part of the relative path. Other failures (I/O, disk
/// full) throw bluenoise::Error as everywhere else.
class BeneathError : public Error {
 public:
  BeneathError(BeneathProblem problem, std::string component, const std::string& message)
      : Error(
            problem == BeneathProblem::Missing ? ErrorCode::InputMissing : ErrorCode::InvalidInput,
            message),
        problem_(problem),
        component_(std::move(component)) {}
  [[nodiscard]] BeneathProblem problem() const { return problem_; }
  [[nodiscard]] const std::string& component() const { return component_; }

 private:
  BeneathProblem problem_;
  std::string component_;
};

/// Which file a path named (st_dev, st_ino): equal identities are the same file, hard links too.
struct FileIdentity {
  std::uint64_t device = 0;
  std::uint64_t inode = 0;
  friend bool operator==(const FileIdentity&, const FileIdentity&) = default;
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

  // --- Paths confined below a root (job inputs and outputs) ----------------------------------
  // `relative` is split at '/'; every component is resolved from the descriptor of the one
  // before it and never followed if it is a symbolic link, so a folder swapped for a link while
  // the operation runs cannot lead it out of `root` (the root itself may be reached through
  // links: it is configuration). Problems with the path throw BeneathError. The defaults here
  // check each component with kind() and then use the plain operations, which is exact for a
  // file system nobody else changes meanwhile (the tests' MemoryFileSystem); PosixFileSystem
  // overrides them with openat(O_NOFOLLOW) walks.

  /// read() of root/relative; `identity`, when given, receives the file's identity.
  [[nodiscard]] virtual std::string read_beneath(const std::string& root,
                                                 const std::string& relative, std::size_t max_bytes,
                                                 FileIdentity* identity);
  /// write_atomic(root/relative, bytes, no_replace = false), creating missing folders; the temp
  /// file is created, fsynced and renamed inside the resolved folder. A symlink or a
  /// non-regular file at the destination is refused.
  virtual void write_beneath(const std::string& root, const std::string& relative,
                             std::string_view bytes);
  /// Removes the file root/relative if it is there (a missing file or folder is fine).
  virtual void remove_beneath(const std::string& root, const std::string& relative);
  /// Removes the temp files write_beneath() of root/relative may have left (a crashed worker).
  virtual void remove_temps_beneath(const std::string& root, const std::string& relative);
  /// The identity of root/relative; nullopt if it (or a folder on the way) does not exist.
  [[nodiscard]] virtual std::optional<FileIdentity> identity_beneath(const std::string& root,
                                                                     const std::string& relative);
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
  std::string read_beneath(const std::string& root, const std::string& relative,
                           std::size_t max_bytes, FileIdentity* identity) override;
  void write_beneath(const std::string& root, const std::string& relative,
                     std::string_view bytes) override;
  void remove_beneath(const std::string& root, const std::string& relative) override;
  void remove_temps_beneath(const std::string& root, const std::string& relative) override;
  std::optional<FileIdentity> identity_beneath(const std::string& root,
                                               const std::string& relative) override;
};

/// The name prefix of write_atomic()'s temp files for a destination named `base`: "." + base
/// (cut to 200 bytes so that the temp name stays under NAME_MAX) + ".tmp-".
[[nodiscard]] std::string temp_file_prefix(std::string_view base);

/// "a/b" + "c" -> "a/b/c" (no normalisation).
[[nodiscard]] std::string join(std::string_view a, std::string_view b);
/// Directory part of a path ("a/b/c" -> "a/b", "c" -> ".").
[[nodiscard]] std::string parent_dir(std::string_view path);

}  // namespace bluenoise::service
