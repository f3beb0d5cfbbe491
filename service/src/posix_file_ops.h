// SPDX-License-Identifier: MIT
// The POSIX building blocks of PosixFileSystem (internal to the service library). Durability
// rules: data is fsynced before it is renamed into place, the directory is fsynced after, and
// a failed fsync is reported and never retried. Symbolic links are never followed in the last
// component of a path, nor anywhere below a root in the *_beneath walk.
#pragma once

#include <sys/types.h>

#include <cerrno>
#include <cstddef>
#include <string>
#include <string_view>
#include <system_error>
#include <vector>

#include "bluenoise/errors.h"
#include "bluenoise/service/file_system.h"
#include "bluenoise/unique_fd.h"

namespace bluenoise::service {

/// A path as quoted in messages: 'path'.
[[nodiscard]] std::string quoted(std::string_view path);
[[nodiscard]] inline std::string errno_text(int err) { return std::system_category().message(err); }
[[nodiscard]] inline bool is_disk_full(int err) { return err == ENOSPC || err == EDQUOT; }
/// EINVAL/ENOSYS from renameat2: the call is not supported here.
[[nodiscard]] inline bool unsupported(int err) { return err == EINVAL || err == ENOSYS; }

/// Throws bluenoise::Error for `err` while doing `action` ("cannot <action> '<path>': ...").
/// ENOSPC/EDQUOT are Temporary (disk full, retry later); everything else is `code`.
[[noreturn]] void fail(int err, std::string_view action, std::string_view path,
                       ErrorCode code = ErrorCode::Io);
/// Like fail(), but a missing file (ENOENT) is ErrorCode::InputMissing.
[[noreturn]] void fail_missing_is_input(int err, std::string_view action, std::string_view path);
/// Throws BeneathError for `component` of root/relative.
[[noreturn]] void beneath_fail(BeneathProblem problem, const std::string& root,
                               const std::string& relative, const std::string& component);

/// The last component of `path` (trailing slashes ignored).
[[nodiscard]] std::string_view base_name(std::string_view path);
/// open(2), retried on EINTR; returns the descriptor or -1 (errno set).
[[nodiscard]] int open_retry(const char* path, int flags, mode_t mode = 0);
[[nodiscard]] EntryKind kind_of(mode_t mode);

/// fsync of a directory so that entries created, renamed or removed in it are durable.
void fsync_dir(const std::string& dir);
/// fsync_dir() of both (once when they are the same).
void fsync_dirs(const std::string& a, const std::string& b);
/// renameat2(RENAME_NOREPLACE). Returns 0 or errno; see unsupported().
[[nodiscard]] int rename_noreplace_at(int from_dir, const char* from, int to_dir, const char* to);
[[nodiscard]] int rename_noreplace(const char* from, const char* to);

/// Recursively empties and removes the directory `name` inside `parent_fd` (or at `name` when
/// parent_fd is AT_FDCWD), never following symbolic links. `shown` is the path for messages.
void remove_tree_at(int parent_fd, const std::string& name, const std::string& shown);
/// write_atomic() inside the open directory `dir_fd` (shown as `dir`): the temp file is created,
/// written, fsynced and renamed relative to the descriptor, so the directory cannot be swapped
/// for another one (or a link) between those steps. `path` is the destination for messages.
bool write_atomic_at(int dir_fd, const std::string& dir, const std::string& base,
                     const std::string& path, std::string_view bytes, bool no_replace);

/// "a/b/c" -> {"a", "b", "c"}; an empty, "." or ".." component throws BeneathError(Escape).
[[nodiscard]] std::vector<std::string> split_beneath(const std::string& root,
                                                     const std::string& relative);
/// What the entry `name` in `dir_fd` is, without following it (Missing if it is not there).
[[nodiscard]] EntryKind kind_at(int dir_fd, const std::string& name, const std::string& shown);
/// Opens `root` (following links) and then every component of `parts` but the last with
/// openat(O_NOFOLLOW | O_DIRECTORY), creating missing folders when `create`. Returns the folder
/// holding the last component, or an empty unique_fd when a folder is missing and `missing_ok`.
[[nodiscard]] unique_fd open_parent_beneath(const std::string& root, const std::string& relative,
                                            const std::vector<std::string>& parts, bool create,
                                            bool missing_ok);
/// Reads the open regular file `fd` (named `path` in messages) like FileSystem::read().
[[nodiscard]] std::string read_open_file(unique_fd& fd, const std::string& path,
                                         std::size_t max_bytes);

}  // namespace bluenoise::service
