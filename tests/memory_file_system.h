// SPDX-License-Identifier: MIT
// An in-memory FileSystem for tests of the spool, watcher and scheduler logic: same contract as
// PosixFileSystem (file_system.h), no disk, deterministic mtimes from a Clock, and fault
// injection (disk full, I/O errors) that a real file system cannot provide on demand.
//
// Paths are normalised lexically ("a//b/./c" == "a/b/c", ".." pops a component); relative paths
// hang below "." and absolute ones below "/", both of which always exist. Symbolic links are
// never followed (a symlink in the middle of a path behaves like a non-directory).
#pragma once

#include <cstdint>
#include <map>
#include <memory>
#include <mutex>
#include <set>
#include <string>
#include <string_view>
#include <vector>

#include "bluenoise/errors.h"
#include "bluenoise/service/clock.h"
#include "bluenoise/service/file_system.h"

namespace bluenoise::service {

class MemoryFileSystem final : public FileSystem {
 public:
  /// `clock` gives the mtime of everything created or written; it must outlive this object.
  explicit MemoryFileSystem(const Clock& clock);
  ~MemoryFileSystem() override;
  MemoryFileSystem(const MemoryFileSystem&) = delete;
  MemoryFileSystem& operator=(const MemoryFileSystem&) = delete;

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

  // --- Test helpers -----------------------------------------------------------------------
  /// Creates a symbolic link entry (listed as EntryKind::Symlink; read() throws InvalidInput).
  /// The parent directory must exist and `path` must not.
  void add_symlink(const std::string& path, const std::string& target);
  /// Creates a FIFO-like entry (listed as EntryKind::Other; read() throws InvalidInput).
  void add_special(const std::string& path);
  /// What free_bytes() reports from now on (default: 1 TiB). Writes do not consult it.
  void set_free_bytes(std::uint64_t bytes);
  /// From now on write_atomic() of a path whose text starts with `path_prefix` throws
  /// bluenoise::Error(code) before changing anything (Temporary = disk full, Io = I/O error).
  /// An empty prefix turns the fault off.
  void fail_writes_with(ErrorCode code, std::string path_prefix);
  /// Number of FileSystem calls (the overrides above) made so far.
  [[nodiscard]] std::uint64_t operation_count() const;
  /// Every non-directory entry below `dir`, recursively, as paths relative to `dir`, sorted.
  [[nodiscard]] std::vector<std::string> files_under(const std::string& dir) const;
  /// The bytes of a regular file (no size limit); throws like read().
  [[nodiscard]] std::string contents(const std::string& path) const;

 private:
  struct Node {
    EntryKind kind = EntryKind::Regular;
    std::string bytes;   // Regular
    std::string target;  // Symlink
    double mtime = 0.0;
  };
  struct LockTable {
    std::mutex mutex;
    std::set<std::string> held;
  };

  [[nodiscard]] EntryKind kind_locked(const std::string& norm) const;
  [[nodiscard]] const Node& regular_locked(const std::string& norm, const std::string& shown) const;
  void require_parent_dir_locked(const std::string& norm, const std::string& shown,
                                 ErrorCode code) const;
  void count();

  const Clock& clock_;
  mutable std::mutex mutex_;
  std::map<std::string, Node> nodes_;  // by normalised path; "." and "/" are implicit
  std::uint64_t free_bytes_ = std::uint64_t{1} << 40;
  ErrorCode fail_code_ = ErrorCode::Io;
  std::string fail_prefix_;
  std::uint64_t operations_ = 0;
  std::shared_ptr<LockTable> locks_ = std::make_shared<LockTable>();
};

}  // namespace bluenoise::service
