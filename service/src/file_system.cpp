// SPDX-License-Identifier: MIT
// What every FileSystem shares: path joining, temp-file names, and the default *_beneath()
// operations (component checks with kind(), then the plain operations), which the in-memory
// file system of the tests uses; PosixFileSystem overrides them (posix_file_system.cpp).
#include "bluenoise/service/file_system.h"

#include <string>

#include "bluenoise/errors.h"
#include "posix_file_ops.h"  // split_beneath(), beneath_fail()

namespace bluenoise::service {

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
