// SPDX-License-Identifier: MIT
#include "bluenoise/service/scheduler.h"

#include <fmt/format.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <optional>
#include <random>
#include <set>
#include <thread>

#include "bluenoise/errors.h"
#include "bluenoise/service/crash_point.h"
#include "bluenoise/service/job.h"
#include "bluenoise/service/sha256.h"
#include "status_writer.h"

namespace bluenoise::service {
namespace {

constexpr double kNever = std::numeric_limits<double>::infinity();

bool is_temp_file(std::string_view name) {
  return name.starts_with('.') && name.find(".tmp-") != std::string_view::npos;
}

}  // namespace

std::string make_instance_id() {
  char host[65] = {};
  gethostname(host, sizeof host - 1);
  std::string id;
  for (const char* c = host; *c != '\0'; ++c)
    id += (std::isalnum(static_cast<unsigned char>(*c)) || *c == '-' || *c == '.') ? *c : '_';
  std::random_device device;
  char suffix[16];
  std::snprintf(suffix, sizeof suffix, "%06x", device() & 0xffffffu);
  return (id.empty() ? "host" : id) + "-" + std::to_string(getpid()) + "-" + suffix;
}

Scheduler::Scheduler(FileSystem& fs, const Clock& clock, const ServiceConfig& config, EventLog& log,
                     std::string spool_root)
    : fs_(fs),
      clock_(clock),
      config_(config),
      log_(log),
      spool_(fs, std::move(spool_root)),
      worker_(this_worker(config.instance_id.empty() ? make_instance_id() : config.instance_id)) {}

Scheduler::~Scheduler() = default;

void Scheduler::start() {
  spool_.create_layout();
  try {
    fs_.make_dirs(config_.output_root);
  } catch (const Error& e) {
    // Not fatal: each job then fails with cannot_create_output and says why.
    log_.error("output_root_unavailable", {{"path", config_.output_root}, {"message", e.what()}});
  }
  // The lock before the claim folder: another instance's recovery removes the claim folder of
  // an instance whose lock is free. It also holds that lock for a moment while it recovers an
  // earlier run of this id, so a busy lock is retried for a second before it means "running".
  for (int tries = 0; !lock_ && tries < 50; ++tries) {
    lock_ = fs_.try_lock(spool_.lock_file(instance()));
    if (!lock_) std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  if (!lock_)
    throw Error(ErrorCode::Usage,
                "instance id '" + instance() + "' is already running on " + spool_.root());
  fs_.make_dirs(spool_.claimed(instance()));
  started_at_ = clock_.now();
  log_.info("instance_started", {{"instance", instance()},
                                 {"spool", spool_.root()},
                                 {"pid", worker_.pid},
                                 {"version", worker_.version}});
  // An earlier run under the same id died with these claims.
  for (const DirEntry& e : fs_.list(spool_.claimed(instance())))
    if (e.kind != EntryKind::Directory && !e.name.starts_with('.'))
      roll_forward(instance(), e.name);
  recover_dead_instances();
  sweep_temp_files();
  double due = kNever;
  spool_.promote_deferred(started_at_, due);
  next_deferred_ = due;
  rescan();
  const double now = clock_.now();
  next_recovery_ = now + config_.stale_check_interval_s;
  next_heartbeat_ = now;  // first status.json right away
}

void Scheduler::stop() {
  write_status("stopped");
  if (fs_.list(spool_.claimed(instance())).empty()) fs_.remove(spool_.claimed(instance()));
  // A clean exit leaves nothing in instances/: healthcheck then finds no running instance.
  fs_.remove(spool_.instance_status_file(instance()));
  fs_.remove(spool_.lock_file(instance()));
  lock_.reset();
  log_.info("instance_stopped", {{"instance", instance()}});
}

void Scheduler::sweep_temp_files() {
  for (const std::string& dir :
       {spool_.root(), spool_.results(), spool_.inbox(), spool_.owners(), spool_.instances()})
    for (const DirEntry& e : fs_.list(dir))
      if (e.kind == EntryKind::Regular && is_temp_file(e.name)) fs_.remove(join(dir, e.name));
}

void Scheduler::rescan() {
  const std::vector<InboxEntry> entries = spool_.scan_inbox();
  std::scoped_lock lock(pending_mutex_);
  for (const InboxEntry& e : entries)
    if (pending_set_.insert(e.name).second) pending_.push_back(e.name);
  next_rescan_ = clock_.now() + config_.rescan_interval_s;
}

void Scheduler::notice(const std::string& name) {
  if (name.starts_with('.')) return;
  std::scoped_lock lock(pending_mutex_);
  if (pending_set_.insert(name).second) pending_.push_back(name);
}

bool Scheduler::has_pending() const {
  bool busy = false;
  {
    std::scoped_lock lock(mutex_);
    if (clock_.now() < claims_paused_until_) return false;
    if (!solo_.empty()) return false;  // a suspect runs alone
    busy = !in_flight_.empty();
  }
  std::scoped_lock lock(pending_mutex_);
  if (held_suspect_) return !busy;  // it waits for the jobs in flight, and the queue behind it
  return !pending_.empty();
}

std::optional<std::string> Scheduler::next_pending() {
  std::scoped_lock lock(pending_mutex_);
  if (held_suspect_) {
    std::string name = std::move(*held_suspect_);
    held_suspect_.reset();
    pending_set_.erase(name);
    return name;
  }
  if (pending_.empty()) return std::nullopt;
  std::string name = std::move(pending_.front());
  pending_.pop_front();
  pending_set_.erase(name);
  return name;
}

void Scheduler::hold_suspect(const std::string& name) {
  std::scoped_lock lock(pending_mutex_);
  held_suspect_ = name;
  pending_set_.insert(name);
}

void Scheduler::erase_in_flight(const std::string& name) {
  in_flight_.erase(name);
  if (solo_ == name) solo_.clear();
}

void Scheduler::hand_back(const std::string& name, int attempt, const Error& error,
                          std::string_view step) {
  const double backoff = config_.backoff_initial_s;
  log_.warn("job_deferred", {{"job", name},
                             {"attempt", attempt},
                             {"code", failure_code(failure_kind(error.code()))},
                             {"message", std::string(step) + " failed: " + error.what()},
                             {"retry_in_s", backoff}});
  {
    std::scoped_lock lock(mutex_);
    erase_in_flight(name);
    stranded_[name] = attempt;
    claims_paused_until_ = clock_.now() + backoff;
  }
  retry_stranded();
}

void Scheduler::retry_stranded() {
  std::map<std::string, int> stranded;
  {
    std::scoped_lock lock(mutex_);
    stranded.swap(stranded_);
  }
  for (const auto& [name, attempt] : stranded) {
    try {
      // Not a crash: the attempt folder goes, so it does not count towards max_attempts. Then
      // deferred/ (a rename: it needs no free space), or the inbox if even that fails.
      if (attempt > 0) spool_.drop_attempt(name, attempt);
      if (fs_.kind(join(spool_.claimed(instance()), name)) != EntryKind::Missing) {
        const double due = clock_.now() + config_.backoff_initial_s;
        try {
          spool_.defer(instance(), name, due);
        } catch (const Error&) {
          spool_.release(instance(), name);
        }
        std::scoped_lock lock(mutex_);
        ++counters_.deferred;
        next_deferred_ = std::min(next_deferred_, due);
      }
    } catch (const Error&) {
      std::scoped_lock lock(mutex_);
      stranded_.emplace(name, attempt);
    }
  }
}

JobRun Scheduler::run(const Claim& claim, CancelFlag cancel) {
  log_.info("job_started", {{"job", claim.name}, {"attempt", claim.attempt}});
  const JobContext context{
      .fs = fs_,
      .config = config_,
      .worker = worker_,
      .clock = clock_,
      .cancel = cancel,
      .spool_root = spool_.root(),
      .on_stage =
          [&](std::string_view stage, double ms) {
            log_.info("job_stage", {{"job", claim.name}, {"stage", stage}, {"ms", ms}});
            record_stage(stage, ms);
          },
      .on_progress =
          [&](std::string_view line) {
            log_.info("job_progress", {{"job", claim.name}, {"message", line}});
          },
      .reserve_outputs =
          [this](const std::string& name, const std::vector<std::string>& outputs) {
            reserve_outputs(name, outputs);
          },
  };
  return run_job(context, join(spool_.claimed(instance()), claim.name), claim.name, claim.attempt,
                 claim.times);
}

void Scheduler::complete(const Claim& claim, const JobRun& run) {
  try {
    if (run.disposition == Disposition::Deferred) {
      const Spool::Attempts attempts = spool_.attempts(claim.name);
      const double backoff =
          std::min(config_.backoff_max_s,
                   config_.backoff_initial_s * std::pow(2.0, std::max(0, attempts.deferred)));
      const double due = clock_.now() + backoff;
      spool_.mark_deferred(claim.name, claim.attempt, json_text(run.result));
      spool_.defer(instance(), claim.name, due);
      log_.warn("job_deferred", {{"job", claim.name},
                                 {"attempt", claim.attempt},
                                 {"code", failure_code(run.failure->kind)},
                                 {"message", run.failure->message},
                                 {"retry_in_s", backoff}});
      std::scoped_lock lock(mutex_);
      ++counters_.deferred;
      next_deferred_ = std::min(next_deferred_, due);
      erase_in_flight(claim.name);
      return;
    }
    commit_terminal(claim.name, run);
  } catch (const std::exception& e) {
    log_.error("commit_failed", {{"job", claim.name}, {"message", e.what()}});
    // A spool folder deleted while serving (results/, say) is recreated and the commit tried
    // once more at once; commit_terminal() is safe to repeat (no-replace result, then moves).
    try {
      if (repair_layout()) {
        commit_terminal(claim.name, run);
        std::scoped_lock lock(mutex_);
        erase_in_flight(claim.name);
        return;
      }
    } catch (const std::exception&) {
    }
    // Still failing (disk full, I/O): the job is deferred, through hand_back() when even the
    // deferral marker cannot be written.
    const double due = clock_.now() + config_.backoff_initial_s;
    try {
      spool_.mark_deferred(claim.name, claim.attempt,
                           json_text(nlohmann::json{{"commit_error", e.what()}}));
      spool_.defer(instance(), claim.name, due);
    } catch (const Error& again) {
      hand_back(claim.name, claim.attempt, again, "commit");
      return;
    }
    log_.warn("job_deferred", {{"job", claim.name},
                               {"attempt", claim.attempt},
                               {"code", "commit_failed"},
                               {"message", std::string("commit failed: ") + e.what()},
                               {"retry_in_s", config_.backoff_initial_s}});
    std::scoped_lock lock(mutex_);
    ++counters_.deferred;
    next_deferred_ = std::min(next_deferred_, due);
  }
  std::scoped_lock lock(mutex_);
  erase_in_flight(claim.name);
}

bool Scheduler::repair_layout() {
  const std::vector<std::string> missing = spool_.missing_folders();
  if (missing.empty()) {
    spool_ok_ = true;
    return false;
  }
  try {
    spool_.create_layout();
    fs_.make_dirs(spool_.claimed(instance()));
  } catch (const Error& e) {
    spool_ok_ = false;
    log_.error("spool_folder_missing", {{"folders", missing}, {"message", e.what()}});
    return false;
  }
  spool_ok_ = true;
  log_.warn("spool_folder_recreated", {{"folders", missing}});
  if (std::find(missing.begin(), missing.end(), "inbox") != missing.end()) {
    inbox_recreated_ = true;
  }
  return true;
}

bool Scheduler::take_inbox_recreated() { return inbox_recreated_.exchange(false); }

void Scheduler::reserve_outputs(const std::string& name, const std::vector<std::string>& outputs) {
  for (const std::string& relative : outputs) {
    const std::string record = join(spool_.owners(), sha256_hex(relative) + ".json");
    const std::string mine = nlohmann::json{{"job", name}, {"path", relative}}.dump() + "\n";
    for (int attempt = 0; attempt < 3; ++attempt) {
      if (fs_.write_atomic(record, mine, true)) break;
      std::string owner;
      try {
        const nlohmann::json doc =
            nlohmann::json::parse(fs_.read(record, 64 * 1024), nullptr, false);
        if (doc.is_object() && doc.contains("job") && doc["job"].is_string())
          owner = doc["job"].get<std::string>();
      } catch (const Error&) {
        continue;  // removed meanwhile: try again
      }
      if (owner == name) break;  // an earlier attempt of this job
      const std::optional<std::string> status =
          owner.empty() ? std::nullopt : spool_.committed_status(owner);
      if ((status && *status == "succeeded") || (!owner.empty() && spool_.job_pending(owner)))
        throw JobError(FailureKind::BadJob, name + ": output '" + relative + "' belongs to job " +
                                                owner +
                                                (status ? " (committed)" : " (not finished yet)") +
                                                "; two jobs may not write the same output");
      // The owner failed or is gone: its claim is stale.
      fs_.write_atomic(record, mine, false);
      break;
    }
    std::scoped_lock lock(mutex_);
    reserved_[name].push_back(record);
  }
}

void Scheduler::release_outputs(const std::string& name) {
  std::vector<std::string> records;
  {
    std::scoped_lock lock(mutex_);
    const auto it = reserved_.find(name);
    if (it == reserved_.end()) return;
    records = std::move(it->second);
    reserved_.erase(it);
  }
  for (const std::string& record : records) {
    try {
      const nlohmann::json doc = nlohmann::json::parse(fs_.read(record, 64 * 1024), nullptr, false);
      if (doc.is_object() && doc.value("job", "") == name) fs_.remove(record);
    } catch (const Error&) {
    }
  }
}

void Scheduler::commit_terminal(const std::string& name, const JobRun& run) {
  if (!spool_.commit_result(name, json_text(run.result))) {
    log_.warn("result_exists", {{"job", name}});
    roll_forward(instance(), name);
    return;
  }
  // work/ before the move: a job file still in claimed/ is rolled forward, which clears work/
  // again; once it is in done/ nothing would remove a work/ folder a crash left behind.
  spool_.clear_work(name);
  if (run.disposition != Disposition::Done) {
    release_outputs(name);  // a job that did not succeed leaves no outputs to own
  } else {
    std::scoped_lock lock(mutex_);
    reserved_.erase(name);
  }
  spool_.finish(instance(), name, run.disposition);
  nlohmann::json fields = {{"job", name},
                           {"status", run.result.value("status", "")},
                           {"attempt", run.result.value("attempt", 0)},
                           {"samples", run.samples}};
  if (run.result.contains("timings_ms"))
    fields["ms"] = run.result["timings_ms"].value("total", 0.0);
  if (run.failure) {
    fields["code"] = failure_code(run.failure->kind);
    fields["message"] = run.failure->message;
    log_.warn("job_failed", fields);
  } else {
    log_.info("job_committed", fields);
  }
  std::scoped_lock lock(mutex_);
  switch (run.disposition) {
    case Disposition::Done:
      ++counters_.succeeded;
      break;
    case Disposition::Rejected:
      ++counters_.rejected;
      break;
    default:
      ++counters_.failed;
      break;
  }
}

void Scheduler::settle_without_running(const std::string& name, const JobFailure& failure,
                                       int attempt, const JobTimes& times) {
  JobRun run;
  run.disposition = disposition(failure.kind);
  run.failure = failure;
  run.job_id = job_id_from_file_name(name).value_or(name);
  run.result = failure_result(run.job_id, failure, attempt, worker_, times, clock_.now());
  if (!spool_.commit_result(name, json_text(run.result))) {
    roll_forward(instance(), name);
    return;
  }
  spool_.finish(instance(), name, run.disposition);
  log_.warn("job_failed", {{"job", name},
                           {"status", run.result["status"]},
                           {"code", failure_code(failure.kind)},
                           {"message", failure.message}});
  std::scoped_lock lock(mutex_);
  if (run.disposition == Disposition::Rejected)
    ++counters_.rejected;
  else
    ++counters_.failed;
}

void Scheduler::release(const Claim& claim) {
  spool_.drop_attempt(claim.name, claim.attempt);
  spool_.release(instance(), claim.name);
  log_.info("job_released", {{"job", claim.name}, {"attempt", claim.attempt}});
  std::scoped_lock lock(mutex_);
  ++counters_.released;
  erase_in_flight(claim.name);
}

JobRun Scheduler::timed_out(const Claim& claim, double timeout_s) const {
  JobRun run;
  run.disposition = Disposition::Failed;
  run.failure = JobFailure{
      FailureKind::Timeout,
      claim.name + ": stopped after limits.timeout_s = " + fmt::format("{}", timeout_s) + " s"};
  run.job_id = job_id_from_file_name(claim.name).value_or(claim.name);
  // The job ran from its claim until now: the result says so (timings and timestamps).
  const double now = clock_.now();
  run.result = failure_result(run.job_id, *run.failure, claim.attempt, worker_, claim.times, now);
  const double ms = std::max(0.0, now - claim.times.claimed) * 1e3;
  run.result["timings_ms"]["run"] = ms;
  run.result["timings_ms"]["total"] = ms;
  run.result["timestamps"]["started"] = rfc3339(claim.times.claimed);
  return run;
}

/// A claim whose result is committed moves to the result's folder; otherwise it goes back to
/// the inbox (its attempt folder stays and counts as a crash).
void Scheduler::roll_forward(const std::string& owner, const std::string& name) {
  const std::optional<std::string> status = spool_.committed_status(name);
  if (status && spool_.terminal_has(*status, name)) {
    // The original's job file is in its terminal folder already: this is a resubmission. Keep
    // the original (job file and result) and reject the copy under its own name.
    reject_duplicate(owner, name, *status);
    return;
  }
  if (status) {
    spool_.clear_work(name);  // before the move, as in commit_terminal
    spool_.finish(owner, name, disposition_of_status(*status));
  } else {
    spool_.release(owner, name);
    notice(name);
  }
  log_.info("job_recovered", {{"job", name},
                              {"from_instance", owner},
                              {"action", status ? "rolled_forward" : "released"}});
  std::scoped_lock lock(mutex_);
  ++counters_.recovered;
}

std::size_t Scheduler::recover_dead_instances() {
  // Other instances: those with a claim folder, and those with only a lock file (killed between
  // creating the lock and the claim folder, or while stopping). A free lock means dead.
  std::set<std::string> owners;
  for (const DirEntry& e : fs_.list(join(spool_.root(), "claimed")))
    if (e.kind == EntryKind::Directory) owners.insert(e.name);
  constexpr std::string_view kLockSuffix = ".lock";
  for (const DirEntry& e : fs_.list(spool_.instances()))
    if (e.kind == EntryKind::Regular && !e.name.starts_with('.') && e.name.ends_with(kLockSuffix))
      owners.insert(e.name.substr(0, e.name.size() - kLockSuffix.size()));
  owners.erase(instance());
  std::size_t recovered = 0;
  for (const std::string& owner : owners) {
    const std::unique_ptr<FileLock> lock = fs_.try_lock(spool_.lock_file(owner));
    if (!lock) continue;  // alive
    for (const DirEntry& e : fs_.list(spool_.claimed(owner))) {
      if (e.kind == EntryKind::Directory || e.name.starts_with('.')) continue;
      roll_forward(owner, e.name);
      ++recovered;
    }
    if (fs_.list(spool_.claimed(owner)).empty()) fs_.remove(spool_.claimed(owner));
    fs_.remove(spool_.instance_status_file(owner));  // dead: no longer part of the health
    fs_.remove(spool_.lock_file(owner));
  }
  next_recovery_ = clock_.now() + config_.stale_check_interval_s;
  return recovered;
}

void Scheduler::maintain(std::string_view state) {
  const double now = clock_.now();
  bool stranded = false;
  {
    std::scoped_lock lock(mutex_);
    stranded = !stranded_.empty();
  }
  if (stranded) retry_stranded();
  if (now >= next_deferred_) {
    double due = kNever;
    if (spool_.promote_deferred(now, due) > 0) rescan();
    std::scoped_lock lock(mutex_);
    next_deferred_ = due;
  }
  if (now >= next_recovery_) recover_dead_instances();
  if (now >= next_rescan_) rescan();
  if (now >= next_heartbeat_) {
    repair_layout();  // a deleted spool folder is noticed at the next heartbeat at the latest
    write_status(state);
  }
}

double Scheduler::next_timer() const {
  std::scoped_lock lock(mutex_);
  const double paused = claims_paused_until_ > clock_.now() ? claims_paused_until_ : kNever;
  return std::min({next_rescan_, next_recovery_, next_heartbeat_, next_deferred_, paused});
}

void Scheduler::record_stage(std::string_view stage, double ms) {
  std::scoped_lock lock(mutex_);
  auto it = stage_totals_.find(stage);
  if (it == stage_totals_.end())
    it = stage_totals_.emplace(std::string(stage), std::pair{0.0, std::size_t{0}}).first;
  it->second.first += ms;
  ++it->second.second;
}

nlohmann::json Scheduler::in_flight_json() const {
  nlohmann::json jobs = nlohmann::json::array();
  std::scoped_lock lock(mutex_);
  for (const auto& [name, c] : in_flight_)
    jobs.push_back({{"job", name}, {"attempt", c.attempt}, {"claimed", rfc3339(c.times.claimed)}});
  return jobs;
}

SchedulerCounters Scheduler::counters() const {
  std::scoped_lock lock(mutex_);
  return counters_;
}

void Scheduler::write_status(std::string_view state) {
  const double now = clock_.now();
  next_heartbeat_ = now + config_.heartbeat_interval_s;
  try {
    // A file system that cannot be measured (output root not mounted yet, say) is reported as
    // null and counts as low, but does not stop the heartbeat.
    const auto free_of = [&](const std::string& path) -> std::optional<std::uint64_t> {
      try {
        return fs_.free_bytes(path);
      } catch (const Error&) {
        return std::nullopt;
      }
    };
    StatusSnapshot snapshot{.worker = worker_,
                            .state = state,
                            .started_at = started_at_,
                            .now = now,
                            .heartbeat_interval_s = config_.heartbeat_interval_s,
                            .spool_counts = spool_.counts(),
                            .in_flight = in_flight_json(),
                            .in_flight_count = 0,  // with the stages, under the lock below
                            .counters = counters(),
                            .stages = {},
                            .free_output = free_of(config_.output_root),
                            .free_spool = free_of(spool_.root()),
                            .min_free_bytes = config_.min_free_bytes,
                            .spool_ok = spool_ok_.load()};
    {
      std::scoped_lock lock(mutex_);
      snapshot.stages = stage_totals_;
      snapshot.in_flight_count = in_flight_.size();
    }
    const std::string text = json_text(status_json(snapshot));
    fs_.write_atomic(spool_.instance_status_file(instance()), text, false);
    fs_.write_atomic(spool_.status_file(), text, false);
    if (!config_.metrics_file.empty())
      fs_.write_atomic(config_.metrics_file, metrics_text(snapshot), false);
  } catch (const Error& e) {
    log_.error("status_write_failed", {{"message", e.what()}});
  }
}

void Scheduler::reject_duplicate(const std::string& owner, const std::string& name,
                                 const std::string& status) {
  const std::string claimed = join(spool_.claimed(owner), name);
  std::string bytes;
  try {
    bytes = fs_.read(claimed, config_.job.json.max_bytes);
  } catch (const Error&) {
    bytes = name;  // unreadable copy: named after the original alone
  }
  const std::string copy = duplicate_name(name, bytes);
  const std::string id = job_id_from_file_name(name).value_or(name);
  const JobFailure failure{FailureKind::DuplicateJob,
                           "inbox/" + name + ": job '" + id + "' was already committed (" + status +
                               ", results/" + name +
                               "); the original is kept and this copy is rejected as " + copy};
  const double now = clock_.now();
  const nlohmann::json result = failure_result(id, failure, 1, worker_, {std::nullopt, now}, now);
  // No-replace: a crash after this commit rolls forward to the same name (same bytes).
  (void)spool_.commit_result(copy, json_text(result));
  spool_.finish(owner, name, Disposition::Rejected, copy);
  log_.warn("job_failed", {{"job", name},
                           {"status", "rejected"},
                           {"code", failure_code(failure.kind)},
                           {"message", failure.message}});
  std::scoped_lock lock(mutex_);
  ++counters_.rejected;
}

void Scheduler::defer_resubmission(const std::string& name, const char* where) {
  if (spool_.defer_from_inbox(name, clock_.now() + config_.backoff_initial_s))
    note_resubmission_deferred(name, where);
}

void Scheduler::note_resubmission_deferred(const std::string& name, const char* where) {
  const double due = clock_.now() + config_.backoff_initial_s;
  log_.warn("job_deferred",
            {{"job", name},
             {"attempt", 0},
             {"code", "job_in_flight"},
             {"message", "inbox/" + name + " was submitted again while " + std::string(where) +
                             " runs it; it waits until that run ends"},
             {"retry_in_s", config_.backoff_initial_s}});
  std::scoped_lock lock(mutex_);
  ++counters_.deferred;
  next_deferred_ = std::min(next_deferred_, due);
}

std::size_t Scheduler::process_available() {
  std::size_t n = 0;
  for (;;) {
    std::vector<Claim> claims = claim(1);
    if (claims.empty()) return n;
    complete(claims[0], run(claims[0], {}));
    ++n;
  }
}

}  // namespace bluenoise::service
