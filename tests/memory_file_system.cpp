// SPDX-License-Identifier: MIT
#include "memory_file_system.h"

#include <algorithm>
#include <utility>

namespace bluenoise::service {
namespace {

std::string quoted(std::string_view path) {
  // (Built by append: GCC 12 warns falsely (-Wrestrict) about "'" + std::string.)
  std::string out;
  out.reserve(path.size() + 2);
  out.append(1, '\'').append(path).append(1, '\'');
  return out;
}

[[noreturn]] void fail(ErrorCode code, std::string_view action, std::string_view path,
                       std::string_view why) {
  throw Error(code, "cannot " + std::string(action) + " " + quoted(path) + ": " + std::string(why));
}

/// Lexical normalisation: no empty or "." components, ".." pops, "" -> ".", root stays "/".
std::string normalise(std::string_view path) {
  const bool absolute = !path.empty() && path.front() == '/';
  std::vector<std::string_view> parts;
  std::size_t pos = 0;
  while (pos <= path.size()) {
    std::size_t end = path.find('/', pos);
    if (end == std::string_view::npos) end = path.size();
    const std::string_view part = path.substr(pos, end - pos);
    pos = end + 1;
    if (part.empty() || part == ".") continue;
    if (part == "..") {
      if (!parts.empty() && parts.back() != "..") {
        parts.pop_back();
      } else if (!absolute) {
        parts.push_back(part);
      }
      continue;
    }
    parts.push_back(part);
  }
  std::string out = absolute ? "/" : "";
  for (std::size_t i = 0; i < parts.size(); ++i) {
    if (i > 0) out += '/';
    out += parts[i];
  }
  if (out.empty()) out = ".";
  return out;
}

bool is_root(const std::string& norm) { return norm == "." || norm == "/"; }

std::string parent_of(const std::string& norm) {
  if (is_root(norm)) return norm;
  const std::size_t slash = norm.rfind('/');
  if (slash == std::string::npos) return ".";
  if (slash == 0) return "/";
  return norm.substr(0, slash);
}

std::string name_of(const std::string& norm) {
  const std::size_t slash = norm.rfind('/');
  return slash == std::string::npos ? norm : norm.substr(slash + 1);
}

/// Prefix that every descendant key of `norm` starts with.
std::string child_prefix(const std::string& norm) {
  if (norm == ".") return "";
  if (norm == "/") return "/";
  return norm + "/";
}

bool is_descendant(const std::string& key, const std::string& norm) {
  if (norm == ".") return !key.empty() && key.front() != '/' && key != ".";
  if (norm == "/") return key.size() > 1 && key.front() == '/';
  return key.size() > norm.size() + 1 && key.compare(0, norm.size(), norm) == 0 &&
         key[norm.size()] == '/';
}

class MemoryFileLock final : public FileLock {
 public:
  MemoryFileLock(std::shared_ptr<void> table, std::mutex* mutex, std::set<std::string>* held,
                 std::string key)
      : table_(std::move(table)), mutex_(mutex), held_(held), key_(std::move(key)) {}
  MemoryFileLock(const MemoryFileLock&) = delete;
  MemoryFileLock& operator=(const MemoryFileLock&) = delete;
  ~MemoryFileLock() override {
    const std::lock_guard<std::mutex> lock(*mutex_);
    held_->erase(key_);
  }

 private:
  std::shared_ptr<void> table_;  // keeps the lock table alive even if the file system is gone
  std::mutex* mutex_;
  std::set<std::string>* held_;
  std::string key_;
};

}  // namespace

MemoryFileSystem::MemoryFileSystem(const Clock& clock) : clock_(clock) {}
MemoryFileSystem::~MemoryFileSystem() = default;

void MemoryFileSystem::count() { ++operations_; }

EntryKind MemoryFileSystem::kind_locked(const std::string& norm) const {
  if (is_root(norm)) return EntryKind::Directory;
  const auto it = nodes_.find(norm);
  return it == nodes_.end() ? EntryKind::Missing : it->second.kind;
}

const MemoryFileSystem::Node& MemoryFileSystem::regular_locked(const std::string& norm,
                                                               const std::string& shown) const {
  const EntryKind k = kind_locked(norm);
  if (k == EntryKind::Missing) fail(ErrorCode::InputMissing, "open", shown, "No such file");
  if (k == EntryKind::Symlink) {
    throw Error(ErrorCode::InvalidInput, quoted(shown) + " is a symbolic link, not a regular file");
  }
  if (k != EntryKind::Regular) {
    throw Error(ErrorCode::InvalidInput, quoted(shown) + " is not a regular file");
  }
  return nodes_.at(norm);
}

void MemoryFileSystem::require_parent_dir_locked(const std::string& norm, const std::string& shown,
                                                 ErrorCode code) const {
  const std::string parent = parent_of(norm);
  const EntryKind k = kind_locked(parent);
  if (k == EntryKind::Missing) {
    fail(code, "create", shown, "directory " + quoted(parent) + " does not exist");
  }
  if (k != EntryKind::Directory) {
    fail(code, "create", shown, quoted(parent) + " is not a directory");
  }
}

std::vector<DirEntry> MemoryFileSystem::list(const std::string& dir) {
  const std::lock_guard<std::mutex> lock(mutex_);
  count();
  const std::string norm = normalise(dir);
  std::vector<DirEntry> out;
  const EntryKind k = kind_locked(norm);
  if (k == EntryKind::Missing) return out;
  if (k != EntryKind::Directory) fail(ErrorCode::Io, "list directory", dir, "Not a directory");
  for (const auto& [key, node] : nodes_) {
    if (is_descendant(key, norm) && parent_of(key) == norm) {
      out.push_back({name_of(key), node.kind});
    }
  }
  std::sort(out.begin(), out.end(),
            [](const DirEntry& a, const DirEntry& b) { return a.name < b.name; });
  return out;
}

EntryKind MemoryFileSystem::kind(const std::string& path) {
  const std::lock_guard<std::mutex> lock(mutex_);
  count();
  return kind_locked(normalise(path));
}

void MemoryFileSystem::make_dirs(const std::string& dir) {
  const std::lock_guard<std::mutex> lock(mutex_);
  count();
  if (dir.empty()) throw Error(ErrorCode::Io, "cannot create a directory with an empty name");
  const std::string norm = normalise(dir);
  // Every ancestor, outermost first.
  std::vector<std::string> chain;
  for (std::string p = norm; !is_root(p); p = parent_of(p)) chain.push_back(p);
  std::reverse(chain.begin(), chain.end());
  for (const std::string& p : chain) {
    const EntryKind k = kind_locked(p);
    if (k == EntryKind::Directory) continue;
    if (k == EntryKind::Symlink) {
      throw Error(ErrorCode::Io, "cannot create directory " + quoted(dir) + ": " + quoted(p) +
                                     " is a symbolic link");
    }
    if (k != EntryKind::Missing) {
      throw Error(ErrorCode::Io, "cannot create directory " + quoted(dir) + ": " + quoted(p) +
                                     " exists and is not a directory");
    }
    Node node;
    node.kind = EntryKind::Directory;
    node.mtime = clock_.now();
    nodes_.emplace(p, std::move(node));
  }
}

std::string MemoryFileSystem::read(const std::string& path, std::size_t max_bytes) {
  const std::lock_guard<std::mutex> lock(mutex_);
  count();
  const Node& node = regular_locked(normalise(path), path);
  if (node.bytes.size() > max_bytes) {
    throw Error(ErrorCode::InvalidInput,
                quoted(path) + " is larger than " + std::to_string(max_bytes) + " bytes");
  }
  return node.bytes;
}

bool MemoryFileSystem::write_atomic(const std::string& path, std::string_view bytes,
                                    bool no_replace) {
  const std::lock_guard<std::mutex> lock(mutex_);
  count();
  if (!fail_prefix_.empty() && path.compare(0, fail_prefix_.size(), fail_prefix_) == 0) {
    fail(fail_code_, "write", path,
         fail_code_ == ErrorCode::Temporary ? "disk full (injected fault)" : "injected fault");
  }
  const std::string norm = normalise(path);
  if (is_root(norm)) fail(ErrorCode::CannotCreateOutput, "write", path, "not a file name");
  require_parent_dir_locked(norm, path, ErrorCode::CannotCreateOutput);
  const EntryKind existing = kind_locked(norm);
  if (existing != EntryKind::Missing && no_replace) return false;
  if (existing == EntryKind::Directory) fail(ErrorCode::Io, "write", path, "Is a directory");
  Node node;
  node.kind = EntryKind::Regular;
  node.bytes = std::string(bytes);
  node.mtime = clock_.now();
  nodes_[norm] = std::move(node);
  return true;
}

bool MemoryFileSystem::rename(const std::string& from, const std::string& to, bool no_replace) {
  const std::lock_guard<std::mutex> lock(mutex_);
  count();
  const std::string src = normalise(from);
  const std::string dst = normalise(to);
  const std::string action = "rename " + quoted(from) + " to";
  const EntryKind src_kind = kind_locked(src);
  if (src_kind == EntryKind::Missing) return false;
  if (is_root(src) || is_root(dst)) fail(ErrorCode::Io, action, to, "Device or resource busy");
  const EntryKind dst_kind = kind_locked(dst);
  if (no_replace && dst_kind != EntryKind::Missing) return false;
  if (src == dst) return true;
  if (is_descendant(dst, src)) fail(ErrorCode::Io, action, to, "Invalid argument");
  const EntryKind parent_kind = kind_locked(parent_of(dst));
  if (parent_kind == EntryKind::Missing)
    fail(ErrorCode::Io, action, to, "No such file or directory");
  if (parent_kind != EntryKind::Directory) fail(ErrorCode::Io, action, to, "Not a directory");
  if (dst_kind != EntryKind::Missing) {
    const bool src_dir = src_kind == EntryKind::Directory;
    const bool dst_dir = dst_kind == EntryKind::Directory;
    if (src_dir && !dst_dir) fail(ErrorCode::Io, action, to, "Not a directory");
    if (!src_dir && dst_dir) fail(ErrorCode::Io, action, to, "Is a directory");
    if (dst_dir) {
      for (const auto& entry : nodes_) {
        if (is_descendant(entry.first, dst)) fail(ErrorCode::Io, action, to, "Directory not empty");
      }
    }
    nodes_.erase(dst);
  }
  // Move the node and, for a directory, everything below it; mtimes are kept.
  std::vector<std::pair<std::string, Node>> moved;
  for (auto it = nodes_.begin(); it != nodes_.end();) {
    if (it->first == src || is_descendant(it->first, src)) {
      moved.emplace_back(dst + it->first.substr(src.size()), std::move(it->second));
      it = nodes_.erase(it);
    } else {
      ++it;
    }
  }
  for (auto& [key, node] : moved) nodes_[key] = std::move(node);
  return true;
}

void MemoryFileSystem::remove(const std::string& path) {
  const std::lock_guard<std::mutex> lock(mutex_);
  count();
  const std::string norm = normalise(path);
  const EntryKind k = kind_locked(norm);
  if (k == EntryKind::Missing) return;
  if (is_root(norm)) fail(ErrorCode::Io, "remove", path, "Device or resource busy");
  if (k == EntryKind::Directory) {
    for (const auto& entry : nodes_) {
      if (is_descendant(entry.first, norm))
        fail(ErrorCode::Io, "remove", path, "Directory not empty");
    }
  }
  nodes_.erase(norm);
}

void MemoryFileSystem::remove_tree(const std::string& path) {
  const std::lock_guard<std::mutex> lock(mutex_);
  count();
  const std::string norm = normalise(path);
  if (is_root(norm)) fail(ErrorCode::Io, "remove", path, "Device or resource busy");
  for (auto it = nodes_.begin(); it != nodes_.end();) {
    if (it->first == norm || is_descendant(it->first, norm)) {
      it = nodes_.erase(it);
    } else {
      ++it;
    }
  }
}

double MemoryFileSystem::mtime(const std::string& path) {
  const std::lock_guard<std::mutex> lock(mutex_);
  count();
  const std::string norm = normalise(path);
  if (is_root(norm)) return 0.0;
  const auto it = nodes_.find(norm);
  if (it == nodes_.end())
    fail(ErrorCode::InputMissing, "inspect", path, "No such file or directory");
  return it->second.mtime;
}

void MemoryFileSystem::set_mtime(const std::string& path, double seconds) {
  const std::lock_guard<std::mutex> lock(mutex_);
  count();
  const auto it = nodes_.find(normalise(path));
  if (it == nodes_.end()) {
    fail(ErrorCode::InputMissing, "set the modification time of", path,
         "No such file or directory");
  }
  it->second.mtime = seconds;
}

std::unique_ptr<FileLock> MemoryFileSystem::try_lock(const std::string& path) {
  const std::lock_guard<std::mutex> lock(mutex_);
  count();
  const std::string norm = normalise(path);
  const EntryKind k = kind_locked(norm);
  if (k == EntryKind::Missing) {
    require_parent_dir_locked(norm, path, ErrorCode::Io);
    Node node;
    node.kind = EntryKind::Regular;
    node.mtime = clock_.now();
    nodes_.emplace(norm, std::move(node));
  } else if (k != EntryKind::Regular) {
    fail(ErrorCode::Io, "open lock file", path, "not a regular file");
  }
  const std::lock_guard<std::mutex> table_lock(locks_->mutex);
  if (!locks_->held.insert(norm).second) return nullptr;
  return std::make_unique<MemoryFileLock>(locks_, &locks_->mutex, &locks_->held, norm);
}

std::uint64_t MemoryFileSystem::free_bytes(const std::string& dir) {
  const std::lock_guard<std::mutex> lock(mutex_);
  count();
  const std::string norm = normalise(dir);
  if (kind_locked(norm) == EntryKind::Missing) {
    fail(ErrorCode::InputMissing, "query free space of", dir, "No such file or directory");
  }
  return free_bytes_;
}

void MemoryFileSystem::add_symlink(const std::string& path, const std::string& target) {
  const std::lock_guard<std::mutex> lock(mutex_);
  const std::string norm = normalise(path);
  require_parent_dir_locked(norm, path, ErrorCode::Io);
  if (kind_locked(norm) != EntryKind::Missing) fail(ErrorCode::Io, "create", path, "File exists");
  Node node;
  node.kind = EntryKind::Symlink;
  node.target = target;
  node.mtime = clock_.now();
  nodes_.emplace(norm, std::move(node));
}

void MemoryFileSystem::add_special(const std::string& path) {
  const std::lock_guard<std::mutex> lock(mutex_);
  const std::string norm = normalise(path);
  require_parent_dir_locked(norm, path, ErrorCode::Io);
  if (kind_locked(norm) != EntryKind::Missing) fail(ErrorCode::Io, "create", path, "File exists");
  Node node;
  node.kind = EntryKind::Other;
  node.mtime = clock_.now();
  nodes_.emplace(norm, std::move(node));
}

void MemoryFileSystem::set_free_bytes(std::uint64_t bytes) {
  const std::lock_guard<std::mutex> lock(mutex_);
  free_bytes_ = bytes;
}

void MemoryFileSystem::fail_writes_with(ErrorCode code, std::string path_prefix) {
  const std::lock_guard<std::mutex> lock(mutex_);
  fail_code_ = code;
  fail_prefix_ = std::move(path_prefix);
}

std::uint64_t MemoryFileSystem::operation_count() const {
  const std::lock_guard<std::mutex> lock(mutex_);
  return operations_;
}

std::vector<std::string> MemoryFileSystem::files_under(const std::string& dir) const {
  const std::lock_guard<std::mutex> lock(mutex_);
  const std::string norm = normalise(dir);
  const std::string prefix = child_prefix(norm);
  std::vector<std::string> out;
  for (const auto& [key, node] : nodes_) {
    if (node.kind != EntryKind::Directory && is_descendant(key, norm)) {
      out.push_back(key.substr(prefix.size()));
    }
  }
  std::sort(out.begin(), out.end());
  return out;
}

std::string MemoryFileSystem::contents(const std::string& path) const {
  const std::lock_guard<std::mutex> lock(mutex_);
  return regular_locked(normalise(path), path).bytes;
}

}  // namespace bluenoise::service
