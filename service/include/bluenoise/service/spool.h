// SPDX-License-Identifier: MIT
// The spool directory tree (docs/design.md §5) and its state transitions, on a FileSystem:
//
//   inbox/J.json                 producers rename complete job files in here
//   claimed/<instance>/J.json    rename(inbox/J, claimed/I/J) is the claim
//   work/J/attempt-<n>/          one folder per attempt; a crashed attempt leaves its folder
//                                without "deferred.json", which is how crashes are counted
//   deferred/J.json              transient failure; the file's mtime is the time it is due again
//   done/ failed/ rejected/      terminal states of the job file
//   results/J.json               the result JSON; written with no-replace, so a job commits at
//                                most once; present iff the job is in a terminal state (or about
//                                to move there, which recovery rolls forward)
//   instances/<instance>.lock    flock held while an instance lives
//   instances/<instance>.status.json   that instance's heartbeat (healthcheck reads these)
//   status.json                  the heartbeat of whichever instance wrote last (kept for
//                                older tools; healthcheck does not trust it)
//   outputs/<sha256>.json        which job owns an output path (sha256 of the relative path),
//                                taken before the job computes, so that two jobs never write
//                                the same file
//
// A job file whose name is over kMaxSpoolNameBytes is claimed under a shortened name
// (spool_name()), so that every name below (results, temp files) stays under NAME_MAX; such a
// name is never a job id, so it is rejected as not_a_job under the short name. A job file whose
// id was committed before is a duplicate: it is rejected (duplicate_job) under
// duplicate_name(), and the original's job file and result are kept.
//
// "J.json" is the job file's name; the result has the same name under results/. Files in the
// inbox that are not job files (bad names, symlinks, FIFOs) are rejected under their own name.
#pragma once

#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "bluenoise/service/failure.h"
#include "bluenoise/service/file_system.h"

namespace bluenoise::service {

/// One inbox entry the scheduler should look at.
struct InboxEntry {
  std::string name;
  EntryKind kind = EntryKind::Regular;
};

class Spool {
 public:
  Spool(FileSystem& fs, std::string root);

  /// Creates every folder of the layout; throws bluenoise::Error if it cannot (the service
  /// then exits non-zero with the reason).
  void create_layout();
  /// The layout's folders that are missing (deleted while serving); empty when all are there.
  [[nodiscard]] std::vector<std::string> missing_folders();

  [[nodiscard]] const std::string& root() const { return root_; }
  [[nodiscard]] std::string inbox() const { return join(root_, "inbox"); }
  [[nodiscard]] std::string claimed(std::string_view instance) const;
  [[nodiscard]] std::string work(std::string_view name) const;
  [[nodiscard]] std::string deferred() const { return join(root_, "deferred"); }
  [[nodiscard]] std::string results() const { return join(root_, "results"); }
  [[nodiscard]] std::string instances() const { return join(root_, "instances"); }
  [[nodiscard]] std::string status_file() const { return join(root_, "status.json"); }
  [[nodiscard]] std::string instance_status_file(std::string_view instance) const;
  [[nodiscard]] std::string owners() const { return join(root_, "outputs"); }
  [[nodiscard]] std::string terminal(Disposition d) const;  ///< done/, failed/, rejected/
  [[nodiscard]] std::string result_file(std::string_view name) const;
  [[nodiscard]] std::string lock_file(std::string_view instance) const;

  /// Inbox entries worth looking at: everything except dot-files and directories (producers'
  /// staging), sorted by name. Symlinks and special files are returned so they can be rejected
  /// (moved, never followed).
  [[nodiscard]] std::vector<InboxEntry> scan_inbox();

  /// rename(inbox/name, claimed/instance/as) with no-replace; false if another instance was
  /// faster (or this instance holds a job of that name already).
  bool claim(std::string_view instance, std::string_view name, std::string_view as);
  /// inbox/name -> deferred/name, due at `due` (a resubmission of a job in flight).
  bool defer_from_inbox(std::string_view name, double due);
  /// Instances other than `instance` whose claim folder holds `name`.
  [[nodiscard]] std::vector<std::string> other_claimants(std::string_view instance,
                                                         std::string_view name);
  /// Whether a job file `name` waits or runs anywhere (inbox, deferred, any claim folder).
  [[nodiscard]] bool job_pending(std::string_view name);

  /// Attempt bookkeeping under work/<name>/.
  struct Attempts {
    int crashed = 0;   ///< attempt folders without a deferred.json (the worker died)
    int deferred = 0;  ///< attempts that ended in a transient failure
    int next = 1;      ///< number of the next attempt
    std::vector<std::string> crashed_names;
  };
  [[nodiscard]] Attempts attempts(std::string_view name);
  /// Creates work/<name>/attempt-<n>/; returns its path.
  std::string begin_attempt(std::string_view name, int attempt, std::string_view claim_json);
  /// Marks an attempt as deferred (not a crash).
  void mark_deferred(std::string_view name, int attempt, std::string_view reason_json);
  /// Forgets an attempt that was given back (drain): it is not counted.
  void drop_attempt(std::string_view name, int attempt);
  /// Removes work/<name>/ after a commit.
  void clear_work(std::string_view name);

  /// Publishes the result with no-replace; false if a result was already committed.
  bool commit_result(std::string_view name, std::string_view result_json);
  /// The committed result's status, if there is one ("succeeded", "failed", "rejected").
  [[nodiscard]] std::optional<std::string> committed_status(std::string_view name);
  /// Moves the job file from claimed/<instance>/ to its terminal folder (under `as`, or its own
  /// name).
  void finish(std::string_view instance, std::string_view name, Disposition d,
              std::string_view as = {});
  /// Whether the terminal folder for `status` holds a job file `name` (the original of a
  /// committed job).
  [[nodiscard]] bool terminal_has(std::string_view status, std::string_view name);
  /// claimed/<instance>/name -> deferred/name, due at `due` (seconds since the epoch).
  void defer(std::string_view instance, std::string_view name, double due);
  /// claimed/<instance>/name -> inbox/name.
  void release(std::string_view instance, std::string_view name);
  /// Moves deferred jobs whose due time has come back to the inbox; returns how many, and sets
  /// next_due to the earliest remaining due time (or leaves it).
  std::size_t promote_deferred(double now, double& next_due);

  /// Job files per folder: inbox, claimed (all instances), deferred, done, failed, rejected.
  [[nodiscard]] nlohmann::json counts();

 private:
  FileSystem& fs_;
  std::string root_;
};

/// Names in the spool are at most this long (the rest of NAME_MAX is for temp-file suffixes).
inline constexpr std::size_t kMaxSpoolNameBytes = 200;
/// The name an inbox file is claimed under: itself, or for a name over kMaxSpoolNameBytes its
/// first 150 bytes, "~", 16 hex digits of the name's sha256 and ".json".
[[nodiscard]] std::string spool_name(std::string_view inbox_name);
/// The name a duplicate of committed job `name` is rejected under: "<id>.dup-<12 hex digits of
/// the duplicate's sha256>.json" (the same bytes resubmitted twice get the same name).
[[nodiscard]] std::string duplicate_name(std::string_view name, std::string_view bytes);

/// Disposition for a committed result's status string.
[[nodiscard]] Disposition disposition_of_status(std::string_view status);

}  // namespace bluenoise::service
