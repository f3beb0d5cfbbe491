// SPDX-License-Identifier: MIT
// The service's job life cycle on a spool, without threads or real time: discovery (scan and
// inotify hints), claims, poison detection, running, commit/defer/release, recovery of dead
// instances' claims, deferred-job promotion and the status heartbeat. The server (server.h)
// drives it from an event loop and runs jobs on oneTBB; tests drive it directly with an
// in-memory file system and a manual clock.
//
// Thread safety: run(), complete() and release() may be called from worker threads while the
// owner thread calls the rest.
#pragma once

#include <atomic>
#include <deque>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <string_view>
#include <unordered_set>
#include <vector>

#include "bluenoise/service/clock.h"
#include "bluenoise/service/config.h"
#include "bluenoise/service/event_log.h"
#include "bluenoise/service/job_runner.h"
#include "bluenoise/service/spool.h"

namespace bluenoise::service {

/// A job this instance has claimed and will run.
struct Claim {
  std::string name;  ///< file name in the spool ("part-42.json")
  int attempt = 1;
  JobTimes times;
};

/// What this instance has done since it started.
struct SchedulerCounters {
  std::size_t succeeded = 0, failed = 0, rejected = 0, deferred = 0, released = 0;
  std::size_t recovered = 0;  ///< dead instances' claims rolled forward or released
  std::size_t poisoned = 0;
  std::size_t duplicates = 0;  ///< claims whose result was already committed
};

class Scheduler {
 public:
  Scheduler(FileSystem& fs, const Clock& clock, const ServiceConfig& config, EventLog& log,
            std::string spool_root);
  ~Scheduler();

  /// Creates the layout, takes this instance's lock (throws bluenoise::Error if the spool is not
  /// writable or the instance id is taken), recovers claims left by dead instances (and by an
  /// earlier run with the same instance id), removes stale temp files and scans the inbox.
  void start();

  /// Clean exit: writes the final status.json ("stopped"), removes this instance's empty claim
  /// folder and its lock.
  void stop();

  [[nodiscard]] const std::string& instance() const { return worker_.instance; }
  [[nodiscard]] Spool& spool() { return spool_; }

  /// Full inbox listing into the pending queue (start, inotify overflow, rescan timer).
  void rescan();
  /// An inotify hint that `name` appeared in the inbox.
  void notice(const std::string& name);
  [[nodiscard]] bool has_pending() const;

  /// Claims up to `capacity` runnable jobs. Entries that are not jobs (bad names, symlinks,
  /// special files), jobs whose result is already committed, and poison jobs are settled here
  /// and not returned. A suspect (a job with crashed attempts, fewer than max_attempts) runs
  /// alone: it is claimed only when nothing is in flight, and nothing else is claimed until it
  /// ends; so a job that was merely in flight beside a poison job is not charged again.
  [[nodiscard]] std::vector<Claim> claim(std::size_t capacity);

  /// Runs a claimed job (parse, validate, sample, write outputs). Thread-safe.
  [[nodiscard]] JobRun run(const Claim& claim, CancelFlag cancel);
  /// Commits a finished run: the result with no-replace, then the job file to done/, failed/
  /// or rejected/; or, for a transient failure, defers it with backoff. Thread-safe.
  void complete(const Claim& claim, const JobRun& run);
  /// Gives a claim back to the inbox without counting the attempt (drain). Thread-safe.
  void release(const Claim& claim);
  /// The run to commit for a job stopped by its timeout.
  [[nodiscard]] JobRun timed_out(const Claim& claim, double timeout_s) const;

  /// Timers: due deferred jobs back to the inbox, dead instances' claims recovered, inbox
  /// rescan, status heartbeat. `state` goes into status.json ("running", "draining").
  void maintain(std::string_view state);
  /// Recovers the claims of instances whose lock is free; returns how many.
  std::size_t recover_dead_instances();
  /// Rewrites status.json (and the metrics file when configured).
  void write_status(std::string_view state);
  /// Earliest time at which maintain() has something to do.
  [[nodiscard]] double next_timer() const;

  /// Test and run-to-completion helper: claims and runs jobs one at a time on this thread
  /// until none is left; returns how many were run.
  std::size_t process_available();

  [[nodiscard]] SchedulerCounters counters() const;

  /// Recreates spool folders deleted while serving; true if some were missing and are back.
  /// Logs spool_folder_recreated, or spool_folder_missing (and the status reports the spool as
  /// not ok, which healthcheck treats as unhealthy) when they cannot be recreated.
  bool repair_layout();
  /// True once after repair_layout() recreated the inbox (the server re-arms its watch).
  bool take_inbox_recreated();

 private:
  enum class ClaimStep { Next, Stop };  ///< after one inbox entry: try the next one, or stop
  /// One step of claim(): settles, defers or claims the inbox entry `inbox_name` (spool name
  /// `name`), appending a claim to `claims`; `attempt_begun` is set once an attempt folder may
  /// exist (for hand_back()).
  ClaimStep claim_one(const std::string& inbox_name, const std::string& name, int& attempt_begun,
                      std::vector<Claim>& claims);
  [[nodiscard]] bool in_flight_here(const std::string& name) const;
  [[nodiscard]] bool any_in_flight() const;
  /// Another live instance (its lock is held) has claimed the same name.
  [[nodiscard]] bool running_elsewhere(const std::string& name);
  /// Settles a claimed entry that is not a regular file or has no job name; true if it did.
  bool settle_if_not_a_job(const std::string& inbox_name, const std::string& name, EntryKind kind,
                           const JobTimes& times);
  /// Settles as poison a job whose crashed attempts reached max_attempts; true if it did.
  bool settle_if_poison(const std::string& name, const Spool::Attempts& attempts,
                        const JobTimes& times);
  /// Starts the attempt folder and records the claim as in flight.
  Claim begin_claim(const std::string& name, int attempt, const JobTimes& times, bool suspect);
  void settle_without_running(const std::string& name, const JobFailure& failure, int attempt,
                              const JobTimes& times);
  void commit_terminal(const std::string& name, const JobRun& run);
  void roll_forward(const std::string& instance, const std::string& name);
  /// Rejects claimed/<owner>/name, a resubmission of a committed job, as duplicate_job under
  /// duplicate_name() (spool.h), keeping the original's job file and result.
  /// Claims the job's output paths in outputs/ (spool.h); throws JobError(BadJob) when another
  /// job that succeeded, or still waits or runs, owns one.
  void reserve_outputs(const std::string& name, const std::vector<std::string>& outputs);
  /// Drops the output claims of a job that did not succeed.
  void release_outputs(const std::string& name);
  void reject_duplicate(const std::string& owner, const std::string& name,
                        const std::string& status);
  /// A job resubmitted while it runs (here or in another live instance) waits in deferred/.
  void defer_resubmission(const std::string& name, const char* where);
  void note_resubmission_deferred(const std::string& name, const char* where);
  void sweep_temp_files();
  /// Gives back a claim whose bookkeeping the spool refused (`step` failed with `error`):
  /// defers it without counting the attempt and pauses claiming for backoff_initial_s.
  void hand_back(const std::string& name, int attempt, const Error& error, std::string_view step);
  void retry_stranded();
  [[nodiscard]] std::optional<std::string> next_pending();
  /// Keeps a suspect (a job with crashed attempts) first in line until nothing is in flight.
  void hold_suspect(const std::string& name);
  /// Removes a claim from in_flight_ (and ends a solo run); the caller holds mutex_.
  void erase_in_flight(const std::string& name);
  void record_stage(std::string_view stage, double ms);
  [[nodiscard]] nlohmann::json in_flight_json() const;

  FileSystem& fs_;
  const Clock& clock_;
  const ServiceConfig& config_;
  EventLog& log_;
  Spool spool_;
  WorkerInfo worker_;
  std::unique_ptr<FileLock> lock_;
  double started_at_ = 0.0;

  mutable std::mutex pending_mutex_;  // roll_forward() may notice() from a worker thread
  std::deque<std::string> pending_;
  std::unordered_set<std::string> pending_set_;
  std::optional<std::string> held_suspect_;  // claimed next, once nothing is in flight

  double next_rescan_ = 0.0, next_recovery_ = 0.0, next_heartbeat_ = 0.0;
  double next_deferred_ = 0.0;

  mutable std::mutex mutex_;  // guards the members below
  SchedulerCounters counters_;
  std::map<std::string, Claim> in_flight_;
  std::string solo_;  // a suspect in flight: nothing else is claimed until it ends
  // Claims that could not be handed back (a full or failing spool): job file name -> attempt
  // folder to drop (0: none). retry_stranded() tries again from maintain().
  std::map<std::string, int> stranded_;
  double claims_paused_until_ = 0.0;
  std::atomic<bool> spool_ok_{true};
  std::map<std::string, std::vector<std::string>> reserved_;  // job -> its outputs/ records
  std::atomic<bool> inbox_recreated_{false};  // after a spool failure, claiming waits a backoff
  // Per pipeline stage: total milliseconds and runs (status_writer.h's StageTotals).
  std::map<std::string, std::pair<double, std::size_t>, std::less<>> stage_totals_;
};

/// A new instance id: <host>-<pid>-<random hex>.
[[nodiscard]] std::string make_instance_id();

}  // namespace bluenoise::service
