// SPDX-License-Identifier: MIT
#include "bluenoise/service/spool.h"

#include <array>
#include <charconv>

#include "bluenoise/service/crash_point.h"
#include "bluenoise/service/sha256.h"

namespace bluenoise::service {
namespace {

constexpr std::string_view kAttemptPrefix = "attempt-";
constexpr std::string_view kDeferredMarker = "deferred.json";

std::string attempt_dir(std::string_view work, int attempt) {
  return join(work, std::string(kAttemptPrefix) + std::to_string(attempt));
}

/// "attempt-12" -> 12; 0 for anything else.
int attempt_number(std::string_view name) {
  if (!name.starts_with(kAttemptPrefix)) return 0;
  int n = 0;
  const char* begin = name.data() + kAttemptPrefix.size();
  const char* end = name.data() + name.size();
  const auto [ptr, ec] = std::from_chars(begin, end, n);
  return ec == std::errc{} && ptr == end && n > 0 ? n : 0;
}

std::size_t count_files(FileSystem& fs, const std::string& dir) {
  std::size_t n = 0;
  for (const DirEntry& e : fs.list(dir))
    if (!e.name.starts_with('.') && e.kind != EntryKind::Directory) ++n;
  return n;
}

}  // namespace

Spool::Spool(FileSystem& fs, std::string root) : fs_(fs), root_(std::move(root)) {}

constexpr std::array<const char*, 10> kLayout = {"inbox",     "claimed", "work",     "deferred",
                                                 "done",      "failed",  "rejected", "results",
                                                 "instances", "outputs"};

void Spool::create_layout() {
  for (const char* sub : kLayout) fs_.make_dirs(join(root_, sub));
}

std::vector<std::string> Spool::missing_folders() {
  std::vector<std::string> missing;
  for (const char* sub : kLayout)
    if (fs_.kind(join(root_, sub)) != EntryKind::Directory) missing.emplace_back(sub);
  return missing;
}

std::string Spool::instance_status_file(std::string_view instance) const {
  return join(instances(), std::string(instance) + ".status.json");
}

std::string Spool::claimed(std::string_view instance) const {
  return join(join(root_, "claimed"), instance);
}
std::string Spool::work(std::string_view name) const { return join(join(root_, "work"), name); }
std::string Spool::result_file(std::string_view name) const { return join(results(), name); }
std::string Spool::lock_file(std::string_view instance) const {
  return join(instances(), std::string(instance) + ".lock");
}

std::string Spool::terminal(Disposition d) const {
  switch (d) {
    case Disposition::Done:
      return join(root_, "done");
    case Disposition::Failed:
      return join(root_, "failed");
    case Disposition::Rejected:
      return join(root_, "rejected");
    case Disposition::Deferred:
      return deferred();
  }
  return join(root_, "failed");
}

std::vector<InboxEntry> Spool::scan_inbox() {
  std::vector<InboxEntry> entries;
  for (DirEntry& e : fs_.list(inbox())) {
    if (e.name.starts_with('.') || e.kind == EntryKind::Directory || e.kind == EntryKind::Missing)
      continue;
    entries.push_back({std::move(e.name), e.kind});
  }
  return entries;
}

bool Spool::claim(std::string_view instance, std::string_view name, std::string_view as) {
  return fs_.rename(join(inbox(), name), join(claimed(instance), as), true);
}

bool Spool::defer_from_inbox(std::string_view name, double due) {
  const std::string from = join(inbox(), name);
  fs_.set_mtime(from, due);
  return fs_.rename(from, join(deferred(), name), true);
}

std::vector<std::string> Spool::other_claimants(std::string_view instance, std::string_view name) {
  std::vector<std::string> owners;
  for (const DirEntry& e : fs_.list(join(root_, "claimed")))
    if (e.kind == EntryKind::Directory && e.name != instance &&
        fs_.kind(join(claimed(e.name), name)) != EntryKind::Missing)
      owners.push_back(e.name);
  return owners;
}

bool Spool::job_pending(std::string_view name) {
  if (fs_.kind(join(inbox(), name)) != EntryKind::Missing) return true;
  if (fs_.kind(join(deferred(), name)) != EntryKind::Missing) return true;
  for (const DirEntry& e : fs_.list(join(root_, "claimed")))
    if (e.kind == EntryKind::Directory &&
        fs_.kind(join(claimed(e.name), name)) != EntryKind::Missing)
      return true;
  return false;
}

bool Spool::terminal_has(std::string_view status, std::string_view name) {
  return fs_.kind(join(terminal(disposition_of_status(status)), name)) != EntryKind::Missing;
}

Spool::Attempts Spool::attempts(std::string_view name) {
  Attempts a;
  const std::string dir = work(name);
  for (const DirEntry& e : fs_.list(dir)) {
    const int n = attempt_number(e.name);
    if (n == 0 || e.kind != EntryKind::Directory) continue;
    a.next = std::max(a.next, n + 1);
    if (fs_.kind(join(join(dir, e.name), kDeferredMarker)) == EntryKind::Regular) {
      ++a.deferred;
    } else {
      ++a.crashed;
      a.crashed_names.push_back(e.name);
    }
  }
  return a;
}

std::string Spool::begin_attempt(std::string_view name, int attempt, std::string_view claim_json) {
  const std::string dir = attempt_dir(work(name), attempt);
  fs_.make_dirs(dir);
  fs_.write_atomic(join(dir, "claim.json"), claim_json, false);
  return dir;
}

void Spool::mark_deferred(std::string_view name, int attempt, std::string_view reason_json) {
  fs_.write_atomic(join(attempt_dir(work(name), attempt), kDeferredMarker), reason_json, false);
}

void Spool::drop_attempt(std::string_view name, int attempt) {
  fs_.remove_tree(attempt_dir(work(name), attempt));
  if (fs_.list(work(name)).empty()) fs_.remove(work(name));
}

void Spool::clear_work(std::string_view name) { fs_.remove_tree(work(name)); }

bool Spool::commit_result(std::string_view name, std::string_view result_json) {
  const bool committed = [&] {
    const CrashPointsInWrite crash_in_write("", "before_result_rename", name);
    return fs_.write_atomic(result_file(name), result_json, true);
  }();
  if (committed) crash_point("after_result_rename", name);
  return committed;
}

std::optional<std::string> Spool::committed_status(std::string_view name) {
  const std::string path = result_file(name);
  if (fs_.kind(path) != EntryKind::Regular) return std::nullopt;
  const nlohmann::json result = nlohmann::json::parse(fs_.read(path, 64u << 20), nullptr, false);
  if (result.is_object() && result.contains("status") && result["status"].is_string())
    return result["status"].get<std::string>();
  return "failed";  // a committed result we cannot read still ends the job
}

void Spool::finish(std::string_view instance, std::string_view name, Disposition d,
                   std::string_view as) {
  crash_point("before_job_move", name);
  fs_.rename(join(claimed(instance), name), join(terminal(d), as.empty() ? name : as), false);
}

void Spool::defer(std::string_view instance, std::string_view name, double due) {
  const std::string from = join(claimed(instance), name);
  fs_.set_mtime(from, due);
  fs_.rename(from, join(deferred(), name), false);
}

void Spool::release(std::string_view instance, std::string_view name) {
  fs_.rename(join(claimed(instance), name), join(inbox(), name), false);
}

std::size_t Spool::promote_deferred(double now, double& next_due) {
  std::size_t moved = 0;
  for (const DirEntry& e : fs_.list(deferred())) {
    if (e.name.starts_with('.') || e.kind != EntryKind::Regular) continue;
    const std::string path = join(deferred(), e.name);
    const double due = fs_.mtime(path);
    if (due <= now) {
      if (fs_.rename(path, join(inbox(), e.name), false)) ++moved;
    } else {
      next_due = std::min(next_due, due);
    }
  }
  return moved;
}

nlohmann::json Spool::counts() {
  std::size_t claimed_jobs = 0;
  for (const DirEntry& e : fs_.list(join(root_, "claimed")))
    if (e.kind == EntryKind::Directory) claimed_jobs += count_files(fs_, claimed(e.name));
  return {{"inbox", count_files(fs_, inbox())},
          {"claimed", claimed_jobs},
          {"deferred", count_files(fs_, deferred())},
          {"done", count_files(fs_, terminal(Disposition::Done))},
          {"failed", count_files(fs_, terminal(Disposition::Failed))},
          {"rejected", count_files(fs_, terminal(Disposition::Rejected))}};
}

std::string spool_name(std::string_view inbox_name) {
  if (inbox_name.size() <= kMaxSpoolNameBytes) return std::string(inbox_name);
  std::string name(inbox_name.substr(0, 150));
  name.append("~").append(sha256_hex(inbox_name).substr(0, 16)).append(".json");
  return name;
}

std::string duplicate_name(std::string_view name, std::string_view bytes) {
  std::string_view id = name;
  if (id.ends_with(".json")) id.remove_suffix(5);
  std::string out(id);
  out.append(".dup-").append(sha256_hex(bytes).substr(0, 12)).append(".json");
  return out;
}

Disposition disposition_of_status(std::string_view status) {
  if (status == "succeeded") return Disposition::Done;
  if (status == "rejected") return Disposition::Rejected;
  return Disposition::Failed;
}

}  // namespace bluenoise::service
