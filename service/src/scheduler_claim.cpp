// SPDX-License-Identifier: MIT
// Scheduler::claim() and its steps: from an inbox entry to a claim that runs, or to an entry
// settled (not a job, a duplicate, poison) or deferred (a resubmission of a running job).
#include <algorithm>
#include <optional>
#include <string>
#include <vector>

#include "bluenoise/errors.h"
#include "bluenoise/service/crash_point.h"
#include "bluenoise/service/job.h"
#include "bluenoise/service/scheduler.h"

namespace bluenoise::service {
namespace {

/// A worker that died while writing a job's output left the temp file of write_atomic next to
/// it (the sweep at start covers only the spool). The job's next claim removes it: the job is
/// claimed here, so nobody else writes there. Best effort: a job that does not parse has no
/// outputs, and its run reports the real problem. The folders are resolved below the output
/// root without following links (FileSystem::remove_temps_beneath).
void remove_stale_output_temps(FileSystem& fs, const ServiceConfig& config,
                               const std::string& job_path, const std::string& name) {
  try {
    const JobSpec job = parse_job(fs.read(job_path, config.job.json.max_bytes), name, config.job);
    for (const std::string& relative : {job.samples_out, job.mesh_out})
      if (!relative.empty()) fs.remove_temps_beneath(config.output_root, relative);
  } catch (const std::exception&) {
  }
}

/// "inbox/<first 60 bytes of name>..." for messages about names that may be very long.
std::string shown_name(const std::string& name) {
  return name.size() <= 60 ? name
                           : name.substr(0, 60) + "... (" + std::to_string(name.size()) + " bytes)";
}

}  // namespace

std::vector<Claim> Scheduler::claim(std::size_t capacity) {
  std::vector<Claim> claims;
  if (!has_pending()) return claims;  // nothing waiting, or paused after a spool failure
  while (claims.size() < capacity) {
    const std::optional<std::string> next = next_pending();
    if (!next) break;
    // Over-long names are claimed under a shortened one, so that every spool name (results,
    // temp files) stays under NAME_MAX; such a name is never a job id.
    const std::string name = spool_name(*next);
    int attempt_begun = 0;
    try {
      if (claim_one(*next, name, attempt_begun, claims) == ClaimStep::Stop) break;
    } catch (const Error& e) {
      // The spool refused a step of the claim (full, or an I/O error): give the job back and
      // pause claiming, rather than dying with the jobs that run beside it.
      hand_back(name, attempt_begun, e, "claim");
      break;
    }
  }
  return claims;
}

Scheduler::ClaimStep Scheduler::claim_one(const std::string& inbox_name, const std::string& name,
                                          int& attempt_begun, std::vector<Claim>& claims) {
  const EntryKind kind = fs_.kind(join(spool_.inbox(), inbox_name));
  if (kind == EntryKind::Missing || kind == EntryKind::Directory) return ClaimStep::Next;
  if (in_flight_here(name)) {  // resubmitted while it runs here: it waits until this run ends
    defer_resubmission(name, "this instance");
    return ClaimStep::Next;
  }
  // A job with crashed attempts may be what killed the worker, or it may only have been in
  // flight beside the job that did: it runs alone, so only the culprit is charged again.
  const int crashed_before = spool_.attempts(name).crashed;
  const bool suspect = crashed_before > 0 && crashed_before < config_.max_attempts;
  if (suspect && any_in_flight()) {
    hold_suspect(name);
    return ClaimStep::Stop;
  }
  if (!spool_.claim(instance(), inbox_name, name)) return ClaimStep::Next;  // another was faster
  // The same id claimed by another live instance: resubmitted while that one runs it. Its
  // attempt is not a crash, and running it twice would break the committed checksum; the
  // copy waits in deferred/ (a committed id then makes it a duplicate).
  if (kind == EntryKind::Regular && name == inbox_name && running_elsewhere(name)) {
    spool_.defer(instance(), name, clock_.now() + config_.backoff_initial_s);
    note_resubmission_deferred(name, "another instance");
    return ClaimStep::Next;
  }
  // The mtime after the rename (which keeps it): before it, another instance may take it.
  std::optional<double> enqueued;
  if (kind == EntryKind::Regular) enqueued = fs_.mtime(join(spool_.claimed(instance()), name));
  crash_point("after_claim", name);
  const JobTimes times{enqueued, clock_.now()};
  if (settle_if_not_a_job(inbox_name, name, kind, times)) return ClaimStep::Next;
  if (spool_.committed_status(name)) {  // committed before: never run twice
    roll_forward(instance(), name);
    std::scoped_lock lock(mutex_);
    ++counters_.duplicates;
    return ClaimStep::Next;
  }
  const Spool::Attempts attempts = spool_.attempts(name);
  if (attempts.crashed > 0)
    remove_stale_output_temps(fs_, config_, join(spool_.claimed(instance()), name), name);
  if (settle_if_poison(name, attempts, times)) return ClaimStep::Next;
  attempt_begun = attempts.next;
  claims.push_back(begin_claim(name, attempts.next, times, suspect));
  if (!suspect) return ClaimStep::Next;
  log_.info("job_runs_alone", {{"job", name}, {"crashed_attempts", attempts.crashed}});
  return ClaimStep::Stop;
}

bool Scheduler::in_flight_here(const std::string& name) const {
  std::scoped_lock lock(mutex_);
  return in_flight_.count(name) > 0;
}

bool Scheduler::any_in_flight() const {
  std::scoped_lock lock(mutex_);
  return !in_flight_.empty();
}

bool Scheduler::running_elsewhere(const std::string& name) {
  bool busy_elsewhere = false;
  for (const std::string& owner : spool_.other_claimants(instance(), name))
    if (!fs_.try_lock(spool_.lock_file(owner))) busy_elsewhere = true;
  return busy_elsewhere;
}

bool Scheduler::settle_if_not_a_job(const std::string& inbox_name, const std::string& name,
                                    EntryKind kind, const JobTimes& times) {
  if (kind != EntryKind::Regular) {
    settle_without_running(
        name,
        {FailureKind::NotAJob,
         "inbox/" + shown_name(inbox_name) + " is not a regular file (" +
             (kind == EntryKind::Symlink ? "a symbolic link, not followed" : "a special file") +
             ")"},
        1, times);
    return true;
  }
  if (!job_id_from_file_name(name)) {
    settle_without_running(
        name,
        {FailureKind::NotAJob, "inbox/" + shown_name(inbox_name) +
                                   ": not a job file name (want <job_id>.json with job_id "
                                   "made of [A-Za-z0-9._-], at most 128 characters)"},
        1, times);
    return true;
  }
  return false;
}

bool Scheduler::settle_if_poison(const std::string& name, const Spool::Attempts& attempts,
                                 const JobTimes& times) {
  if (attempts.crashed < config_.max_attempts) return false;
  std::string list;
  for (const std::string& a : attempts.crashed_names) list += (list.empty() ? "" : ", ") + a;
  settle_without_running(
      name,
      {FailureKind::Poison, name + ": the worker died during " + std::to_string(attempts.crashed) +
                                " attempts (" + list + " under work/" + name +
                                "/); max_attempts is " + std::to_string(config_.max_attempts)},
      attempts.next, times);
  std::scoped_lock lock(mutex_);
  ++counters_.poisoned;
  return true;
}

Claim Scheduler::begin_claim(const std::string& name, int attempt, const JobTimes& times,
                             bool suspect) {
  Claim c{name, attempt, times};
  spool_.begin_attempt(name, c.attempt,
                       nlohmann::json{{"instance", instance()},
                                      {"pid", worker_.pid},
                                      {"host", worker_.host},
                                      {"claimed", rfc3339(times.claimed)}}
                           .dump());
  crash_point("after_attempt_dir", name);
  log_.info("job_claimed",
            {{"job", name},
             {"attempt", c.attempt},
             {"queue_wait_ms",
              times.enqueued ? std::max(0.0, times.claimed - *times.enqueued) * 1e3 : 0.0}});
  std::scoped_lock lock(mutex_);
  in_flight_[name] = c;
  if (suspect) solo_ = name;
  return c;
}

}  // namespace bluenoise::service
