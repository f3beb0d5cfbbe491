// SPDX-License-Identifier: MIT
// `bluenoise serve` under load on a real spool: an inotify queue that
// overflows while the service is paused (and the same flood in --poll mode), and three instances
// sharing one spool, one of them killed while it holds claims. Sizes come from the environment
// (BLUENOISE_INOTIFY_JOBS, BLUENOISE_MULTI_JOBS) so CI can scale them.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <linux/magic.h>
#include <signal.h>
#include <sys/vfs.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <functional>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <set>
#include <string>
#include <utility>
#include <vector>

#include "cli_runner.h"
#include "service_harness.h"
#include "test_support.h"

namespace bluenoise::testing {
namespace {

namespace fs = std::filesystem;
using json = nlohmann::json;
using Clock = std::chrono::steady_clock;
using Strings = std::vector<std::string>;
using Files = std::vector<std::pair<std::string, std::string>>;

/// A positive count from the environment, else `fallback`.
std::size_t env_count(const char* name, std::size_t fallback) {
  const char* text = std::getenv(name);
  if (text == nullptr || *text == '\0') return fallback;
  const long long value = std::atoll(text);
  return value > 0 ? static_cast<std::size_t>(value) : fallback;
}

/// The kernel's inotify queue length: more events than this while nobody reads overflow it.
std::size_t kernel_max_queued_events() {
  const std::string text = read_file("/proc/sys/fs/inotify/max_queued_events");
  return text.empty() ? 16384 : static_cast<std::size_t>(std::atoll(text.c_str()));
}

std::string job_name(const std::string& prefix, std::size_t i) {
  char id[64];
  std::snprintf(id, sizeof id, "%s-%05zu", prefix.c_str(), i);
  return id;
}

/// What a job is expected to end as.
struct Expected {
  std::string folder;      ///< "done" or "failed"
  std::string error_code;  ///< "" for done
};

/// A batch of job files and the outcome each must reach.
struct Batch {
  Files files;
  std::map<std::string, Expected> expected;  ///< by file name
};

/// Jobs whose input mesh does not exist: each fails fast with input_missing.
void add_missing_mesh_jobs(Batch& batch, const std::string& prefix, std::size_t count) {
  for (std::size_t i = 0; i < count; ++i) {
    const std::string id = job_name(prefix, i);
    batch.files.emplace_back(id + ".json", make_job(id, "absent/none.ply", 10, i).dump() + "\n");
    batch.expected[id + ".json"] = {"failed", "input_missing"};
  }
}

/// `count` jobs, every `sampled_every`-th one sampling cube.ply at N = 50 (it must succeed), the
/// others naming a missing mesh (they fail fast): real work and cheap work interleaved.
Batch mixed_jobs(const std::string& prefix, std::size_t count, std::size_t sampled_every) {
  Batch batch;
  for (std::size_t i = 0; i < count; ++i) {
    const std::string id = job_name(prefix, i);
    const bool sampled = i % sampled_every == 0;
    const json job = make_job(id, sampled ? "cube.ply" : "absent/none.ply", 50, i + 1);
    batch.files.emplace_back(id + ".json", job.dump() + "\n");
    batch.expected[id + ".json"] =
        sampled ? Expected{"done", ""} : Expected{"failed", "input_missing"};
  }
  return batch;
}

std::size_t count_entries(const fs::path& dir) {
  std::size_t n = 0;
  std::error_code ec;
  for (fs::directory_iterator it(dir, ec), end; !ec && it != end; it.increment(ec)) ++n;
  return n;
}

std::size_t terminal_count(const ServiceHarness& h) {
  return count_entries(h.dir("done")) + count_entries(h.dir("failed")) +
         count_entries(h.dir("rejected"));
}

/// Waits (polling every 0.1 s, cheap on a big spool) until `n` job files are terminal and their
/// results exist, while `running()` holds; adds a failure with the spool summary and `logs()`
/// otherwise.
bool wait_for_terminal_count(const ServiceHarness& h, std::size_t n, double timeout_s,
                             const std::function<bool()>& running,
                             const std::function<std::string()>& logs) {
  bool died = false;
  const bool ok = poll_until(
      [&] {
        if (terminal_count(h) >= n && count_entries(h.dir("results")) >= n) return true;
        died = !running();
        return died;
      },
      timeout_s * kSlowdown, 0.1);
  if (ok && !died) return true;
  ADD_FAILURE() << (died ? "the service(s) exited" : "timed out") << " waiting for " << n
                << " terminal jobs after " << timeout_s * kSlowdown << " s limit; terminal "
                << terminal_count(h) << "\n"
                << h.spool_summary() << logs();
  return false;
}

/// Terminal events ("job_committed" for done, "job_failed" otherwise) per job file, each
/// entry naming the instance whose log had it.
using TerminalEvents = std::map<std::string, Strings>;

void collect_terminal_events(const std::vector<json>& events, const std::string& instance,
                             TerminalEvents& out) {
  for (const json& e : events) {
    if (e.is_discarded()) continue;
    const std::string event = e.value("event", "");
    if (event == "job_committed" || event == "job_failed")
      out[e.value("job", "")].push_back(instance + ":" + event);
  }
}

/// Every job ended exactly where `batch` says, once: one terminal folder and nowhere else, a
/// result with its job id, status and error code. Returns how many jobs broke a rule (each
/// reported, the first 20 in detail).
std::size_t expect_each_job_terminal_once(const ServiceHarness& h, const Batch& batch) {
  std::size_t bad = 0;
  for (const auto& [name, want] : batch.expected) {
    const Strings where = h.locations(name);
    const json r = h.result(name);
    const std::string id = name.substr(0, name.size() - 5);
    const bool ok = where == Strings{want.folder} && r.is_object() && r.value("job_id", "") == id &&
                    r.value("status", "") == (want.folder == "done" ? "succeeded" : "failed") &&
                    (want.error_code.empty() ? r["error"].is_null()
                                             : r["error"].value("code", "") == want.error_code);
    if (ok) continue;
    if (++bad <= 20) {
      std::string list;
      for (const std::string& w : where) list += w + " ";
      ADD_FAILURE() << name << ": in [" << list << "], want only " << want.folder
                    << "; result: " << (r.is_discarded() ? "missing" : r.dump());
    }
  }
  EXPECT_EQ(bad, 0u) << "jobs not in exactly one terminal folder with the right result";
  return bad;
}

/// Nothing is left in the inbox, in claims, deferred or work/ once every job is terminal;
/// work/<J>/ may stay for the jobs in `work_may_stay`.
void expect_spool_drained(const ServiceHarness& h,
                          const std::set<std::string>& work_may_stay = {}) {
  EXPECT_EQ(count_entries(h.dir("inbox")), 0u) << h.spool_summary();
  EXPECT_EQ(count_entries(h.dir("deferred")), 0u) << h.spool_summary();
  EXPECT_EQ(list_files_below(h.dir("claimed")), Strings{}) << h.spool_summary();
  for (const std::string& name : list_dir(h.dir("work")))
    EXPECT_TRUE(work_may_stay.count(name)) << "work/" << name << " left behind\n"
                                           << h.spool_summary();
}

bool has_event(const std::vector<json>& events, const std::string& event, const std::string& key,
               const std::string& value) {
  for (const json& e : events)
    if (!e.is_discarded() && e.value("event", "") == event && e.value(key, "") == value)
      return true;
  return false;
}

// ---- Where the spools go ----

/// True if `dir` is on a tmpfs with at least `bytes` free.
bool tmpfs_with_room(const fs::path& dir, std::uint64_t bytes) {
  struct statfs st {};
  if (::statfs(dir.c_str(), &st) != 0 || st.f_type != TMPFS_MAGIC) return false;
  return static_cast<std::uint64_t>(st.f_bavail) * static_cast<std::uint64_t>(st.f_bsize) >= bytes;
}

/// Sets TMPDIR while it lives, so that a ServiceHarness made meanwhile puts its spool there.
class ScopedTmpdir {
 public:
  explicit ScopedTmpdir(const fs::path& dir) {
    if (const char* old = std::getenv("TMPDIR")) old_ = old;
    ::setenv("TMPDIR", dir.c_str(), 1);
  }
  ~ScopedTmpdir() {
    if (old_)
      ::setenv("TMPDIR", old_->c_str(), 1);
    else
      ::unsetenv("TMPDIR");
  }
  ScopedTmpdir(const ScopedTmpdir&) = delete;
  ScopedTmpdir& operator=(const ScopedTmpdir&) = delete;

 private:
  std::optional<std::string> old_;
};

/// Where thousands of jobs are cheap: every job's claim and commit fsync about eight times,
/// ~8-15 ms each on this machine's shared disk (~60 jobs/s, and removing the spool afterwards
/// took as long again), free on tmpfs (>1,000 jobs/s). The protocol under test (rename, flock,
/// inotify) behaves the same on both. /dev/shm when it is a tmpfs with room for 20,000 jobs and
/// their results, else the usual temp dir.
bool is_fast(const fs::path& dir) { return tmpfs_with_room(dir, std::uint64_t{1} << 30); }
fs::path fast_tmpdir() {
  return is_fast("/dev/shm") ? fs::path("/dev/shm") : fs::temp_directory_path();
}

// ---- Item 6: inotify overflow ----

/// 20,000 jobs on tmpfs; on a disk, where they would take minutes, 2,000; under TSan 1,000 (the
/// overflow test then queues ignored events first, so the queue still overflows).
std::size_t flood_size(const fs::path& tmpdir) {
  return env_count("BLUENOISE_INOTIFY_JOBS", kThreadSanitizer  ? 1000
                                             : is_fast(tmpdir) ? 20000
                                                               : 2000);
}

/// Queues `n` inotify events the service ignores: IN_CLOSE_WRITE on two dot-files in inbox/
/// (producers' temp files), alternated because the kernel merges an event identical to the
/// last one queued. The files are removed afterwards (deletions are not watched).
void queue_ignored_events(const fs::path& inbox, std::size_t n) {
  const std::string names[2] = {(inbox / ".noise-a").string(), (inbox / ".noise-b").string()};
  for (std::size_t i = 0; i < n; ++i) {
    const int fd = ::open(names[i % 2].c_str(), O_WRONLY | O_CREAT | O_CLOEXEC, 0644);
    ASSERT_GE(fd, 0) << names[i % 2];
    ::close(fd);
  }
  for (const std::string& name : names) fs::remove(name);
}

/// SIGSTOPs the service, queues `noise` ignored inotify events and then `count` fast-failing
/// jobs, SIGCONTs it and waits until every job is terminal. Returns the batch (empty on a setup
/// failure).
Batch flood_paused_service(ServiceHarness& h, std::size_t count, std::size_t noise,
                           double timeout_s) {
  Batch batch;
  add_missing_mesh_jobs(batch, "flood", count);
  if (!pause_process(h.pid())) {
    ADD_FAILURE() << "the service did not stop on SIGSTOP";
    return {};
  }
  const auto dropped = Clock::now();
  queue_ignored_events(h.dir("inbox"), noise);
  EXPECT_EQ(drop_many(h, batch.files), 0u) << "job files that could not be dropped";
  std::printf("[ reliability ] %zu ignored events and %zu jobs queued in %.2f s under %s\n", noise,
              count, seconds_since(dropped), h.root().c_str());
  EXPECT_EQ(count_entries(h.dir("inbox")), count) << "the paused service must not claim";
  resume_process(h.pid());
  const auto resumed = Clock::now();
  wait_for_terminal_count(
      h, count, timeout_s, [&] { return h.alive(); }, [&] { return "log tail:\n" + h.log_tail(); });
  std::printf("[ reliability ] %zu jobs terminal %.2f s after SIGCONT\n", count,
              seconds_since(resumed));
  return batch;
}

/// The harness's configuration with a heartbeat at the default 2 s: status.json counts every
/// inbox entry (one lstat each), which at the harness's 0.2 s and 20,000 entries made the
/// service 6x slower.
void use_flood_timers(ServiceHarness& h, double rescan_interval_s) {
  h.config()["heartbeat_interval_s"] = 2.0;
  h.config()["rescan_interval_s"] = rescan_interval_s;
}

TEST(Reliability, InotifyQueueOverflowWhilePausedIsFollowedByARescanAndEveryJobIsProcessed) {
  const std::size_t limit = kernel_max_queued_events();
  const fs::path tmpdir = fast_tmpdir();
  const std::size_t count = flood_size(tmpdir);
  // Fewer jobs than the queue holds: ignored events first, so that the jobs' own events are the
  // ones the overflow drops and only the rescan it triggers can find them.
  const std::size_t noise = count > limit ? 0 : limit - count + 1000;
  ASSERT_GT(noise + count, limit) << "more events than /proc/sys/fs/inotify/max_queued_events "
                                     "must be queued to overflow it";
  const ScopedTmpdir place(tmpdir);
  ServiceHarness h("reliability-overflow");
  // No timer rescan during the test: the overflow's rescan is the only way to the lost events.
  use_flood_timers(h, 600);
  h.make_layout();
  h.start();
  ASSERT_TRUE(h.wait_for([&] { return h.log_has("serving"); }, 30, "the service to start"));
  ASSERT_TRUE(has_event(h.log_events(), "serving", "discovery", "inotify")) << h.log_tail();

  const Batch batch = flood_paused_service(h, count, noise, 90);
  ASSERT_FALSE(batch.files.empty());
  EXPECT_TRUE(has_event(h.log_events(), "inotify_overflow", "action", "rescan"))
      << noise + count << " events queued past the kernel's " << limit
      << " must be reported as an overflow followed by a rescan\n"
      << h.log_tail();
  expect_each_job_terminal_once(h, batch);
  expect_spool_drained(h);
  TerminalEvents events;
  collect_terminal_events(h.log_events(), "serve", events);
  std::size_t not_once = 0;
  for (const auto& [name, e] : batch.expected) not_once += events[name].size() != 1 ? 1 : 0;
  EXPECT_EQ(not_once, 0u) << "jobs without exactly one job_failed event";
  EXPECT_EQ(h.stop(SIGTERM), 0);
}

TEST(Reliability, PollModeProcessesTheSameFloodWithoutInotify) {
  const fs::path tmpdir = fast_tmpdir();
  const std::size_t count = flood_size(tmpdir);
  const ScopedTmpdir place(tmpdir);
  ServiceHarness h("reliability-poll-flood");
  use_flood_timers(h, 1.0);
  h.make_layout();
  h.start({"--poll"});
  ASSERT_TRUE(h.wait_for([&] { return h.log_has("serving"); }, 30, "the service to start"));
  ASSERT_TRUE(has_event(h.log_events(), "serving", "discovery", "poll")) << h.log_tail();

  const Batch batch = flood_paused_service(h, count, 0, 90);
  ASSERT_FALSE(batch.files.empty());
  EXPECT_FALSE(h.log_has("inotify_overflow")) << "--poll must not use inotify";
  expect_each_job_terminal_once(h, batch);
  expect_spool_drained(h);
  EXPECT_EQ(h.stop(SIGTERM), 0);
}

// --poll promises a rescan at least once a second, whatever rescan_interval_s is.
TEST(Reliability, PollModeFindsANewJobWithinASecondEvenWithALongRescanInterval) {
  ServiceHarness h("reliability-poll-interval");
  h.config()["rescan_interval_s"] = 30.0;
  h.make_layout();
  h.start({"--poll"});
  ASSERT_TRUE(h.wait_for([&] { return h.log_has("serving"); }, 30, "the service to start"));
  h.submit(make_job("late", "absent/none.ply", 10, 1));
  const auto dropped = Clock::now();
  const bool found = poll_until([&] { return h.log_has("job_claimed", "late.json"); }, 3.0);
  EXPECT_TRUE(found) << "--poll must rescan at least once a second; after "
                     << seconds_since(dropped) << " s late.json is still not claimed\n"
                     << h.spool_summary();
  EXPECT_EQ(h.stop(SIGTERM), 0);
}

// ---- Item 7: several instances on one spool ----

/// Three `serve` processes with distinct instance ids on one harness's spool.
class Fleet {
 public:
  /// Instances "<prefix>alpha", "<prefix>bravo" and "<prefix>charlie".
  explicit Fleet(ServiceHarness& h, const std::string& prefix = "") {
    for (const char* name : {"alpha", "bravo", "charlie"}) {
      const std::string id = prefix + name;
      ids_.push_back(id);
      processes_.push_back(
          std::make_unique<ServiceProcess>(h.spool(), write_instance_config(h, h.config(), id),
                                           h.root() / ("serve-" + id + ".log")));
    }
  }

  /// Starts the three one after another, each once the one before logs "serving" (starting
  /// them at the same moment is the test at the end of this file).
  bool start_one_by_one() {
    for (std::size_t i = 0; i < size(); ++i) {
      processes_[i]->start();
      if (!wait_until_serving(i)) return false;
    }
    return true;
  }

  /// Starts the three at the same moment; true once each logs "serving" or has exited.
  bool start_together() {
    for (auto& p : processes_) p->start();
    return poll_until(
        [&] {
          for (auto& p : processes_)
            if (p->alive() && !p->log_has("serving")) return false;
          return true;
        },
        30);
  }

  [[nodiscard]] std::size_t size() const { return ids_.size(); }
  [[nodiscard]] const std::string& id(std::size_t i) const { return ids_[i]; }
  ServiceProcess& process(std::size_t i) { return *processes_[i]; }

  /// True while at least one process runs: the survivors recover a dead one's claims, so the
  /// jobs can still all end; expect_alive() then says who died.
  bool any_running() {
    for (auto& p : processes_)
      if (p->alive()) return true;
    return false;
  }

  /// Each process other than `except` still runs (a failure with its log tail otherwise).
  void expect_alive(const std::string& except = "") {
    for (std::size_t i = 0; i < size(); ++i) {
      if (ids_[i] == except) continue;
      EXPECT_TRUE(processes_[i]->alive())
          << ids_[i] << " exited with code "
          << (processes_[i]->exit_code() ? std::to_string(*processes_[i]->exit_code()) : "?")
          << "\n"
          << processes_[i]->log_tail(5);
    }
  }

  /// SIGTERM to each process still running: each must exit 0.
  void stop_all() {
    for (std::size_t i = 0; i < size(); ++i) {
      if (!processes_[i]->alive()) continue;
      EXPECT_EQ(processes_[i]->stop(SIGTERM), 0) << ids_[i];
    }
  }

  [[nodiscard]] std::string log_tails() const {
    std::string text;
    for (std::size_t i = 0; i < ids_.size(); ++i)
      text += "log tail of " + ids_[i] + ":\n" + processes_[i]->log_tail(15);
    return text;
  }

  bool wait_until_serving(std::size_t i) {
    ServiceProcess& p = *processes_[i];
    if (poll_until([&] { return p.log_has("serving") || !p.alive(); }, 30) && p.log_has("serving"))
      return true;
    ADD_FAILURE() << ids_[i] << " did not start\n" << p.log_tail();
    return false;
  }

  [[nodiscard]] TerminalEvents terminal_events() const {
    TerminalEvents events;
    for (std::size_t i = 0; i < ids_.size(); ++i)
      collect_terminal_events(processes_[i]->log_events(), ids_[i], events);
    return events;
  }

 private:
  Strings ids_;
  std::vector<std::unique_ptr<ServiceProcess>> processes_;
};

/// Each job has exactly one terminal event in all logs together (job_committed for done jobs),
/// naming the instance its result names; jobs in `may_lack_event` (their committer was killed
/// between the commit and the log line) may have none. Returns jobs done per instance.
std::map<std::string, std::size_t> expect_one_terminal_event_per_job(
    const ServiceHarness& h, const Batch& batch, const TerminalEvents& events,
    const std::set<std::string>& may_lack_event = {}) {
  std::map<std::string, std::size_t> per_instance;
  std::size_t twice = 0, missing = 0, mismatched = 0;
  for (const auto& [name, want] : batch.expected) {
    const auto it = events.find(name);
    const Strings seen = it == events.end() ? Strings{} : it->second;
    if (seen.size() > 1) {
      if (++twice <= 10) ADD_FAILURE() << name << " committed more than once: " << json(seen);
      continue;
    }
    if (seen.empty()) {
      if (!may_lack_event.count(name) && ++missing <= 10)
        ADD_FAILURE() << name << " has no terminal event in any log";
      continue;
    }
    const std::string instance = seen[0].substr(0, seen[0].find(':'));
    const std::string event = seen[0].substr(seen[0].find(':') + 1);
    const std::string by = h.result(name)["worker"].value("instance", "");
    if (event != (want.folder == "done" ? "job_committed" : "job_failed") || by != instance) {
      if (++mismatched <= 10)
        ADD_FAILURE() << name << ": event " << seen[0] << " but result by " << by;
    }
    ++per_instance[instance];
  }
  EXPECT_EQ(twice, 0u) << "jobs committed twice";
  EXPECT_EQ(missing, 0u) << "jobs without a terminal event";
  EXPECT_EQ(mismatched, 0u) << "jobs whose event and result disagree";
  return per_instance;
}

/// 2,000 jobs on tmpfs; on a disk 600 (about 20 s there); 300 under ASan, 150 under TSan.
std::size_t multi_size(const fs::path& tmpdir) {
  return env_count("BLUENOISE_MULTI_JOBS", kThreadSanitizer  ? 150
                                           : kSanitized      ? 300
                                           : is_fast(tmpdir) ? 2000
                                                             : 600);
}

// Three instances race for the same inbox: each job is committed once, every instance takes
// part and none dies (a job taken by another between the checks and the rename is skipped).
TEST(Reliability, ThreeInstancesOnOneSpoolCommitEveryJobExactlyOnceAndAllTakePart) {
  const fs::path tmpdir = fast_tmpdir();
  const std::size_t count = multi_size(tmpdir);
  const ScopedTmpdir place(tmpdir);
  ServiceHarness h("reliability-three");
  h.make_layout();
  h.generate_mesh("cube", "cube.ply");
  Fleet fleet(h);
  ASSERT_TRUE(fleet.start_one_by_one());

  const Batch batch = mixed_jobs("three", count, 4);
  const auto dropped = Clock::now();
  ASSERT_EQ(drop_many(h, batch.files), 0u);
  ASSERT_TRUE(wait_for_terminal_count(
      h, count, 90, [&] { return fleet.any_running(); }, [&] { return fleet.log_tails(); }));
  std::printf("[ reliability ] %zu jobs on 3 instances terminal in %.2f s\n", count,
              seconds_since(dropped));

  expect_each_job_terminal_once(h, batch);
  expect_spool_drained(h);
  const std::map<std::string, std::size_t> per_instance =
      expect_one_terminal_event_per_job(h, batch, fleet.terminal_events());
  for (std::size_t i = 0; i < fleet.size(); ++i) {
    const auto it = per_instance.find(fleet.id(i));
    const std::size_t n = it == per_instance.end() ? 0 : it->second;
    std::printf("[ reliability ] %s finished %zu jobs\n", fleet.id(i).c_str(), n);
    EXPECT_GT(n, 0u) << fleet.id(i) << " did none of the work";
  }
  fleet.expect_alive();
  fleet.stop_all();
}

/// Pauses `victim` at a moment it holds claims (retrying while it holds none) and returns them;
/// empty if it never held any within `timeout_s`.
Strings pause_while_holding_claims(ServiceProcess& victim, const fs::path& claims,
                                   double timeout_s) {
  const auto start = Clock::now();
  while (seconds_since(start) < timeout_s) {
    if (!poll_until([&] { return !list_dir(claims).empty(); }, timeout_s, 0.005)) break;
    if (!pause_process(victim.pid())) return {};
    const Strings held = list_dir(claims);
    if (!held.empty()) return held;
    resume_process(victim.pid());  // it finished them meanwhile: try again
  }
  return {};
}

TEST(Reliability, ASurvivorRequeuesTheClaimsOfAnInstanceKilledWhileHoldingThem) {
  const fs::path tmpdir = fast_tmpdir();
  const std::size_t count = std::max<std::size_t>(60, multi_size(tmpdir) / 4);
  const ScopedTmpdir place(tmpdir);
  ServiceHarness h("reliability-kill");
  h.make_layout();
  h.generate_mesh("cube", "cube.ply");
  const double stale_check_s = h.config().at("stale_check_interval_s").get<double>();
  Fleet fleet(h);
  ASSERT_TRUE(fleet.start_one_by_one());
  const std::size_t victim_index = 2;
  const std::string victim_id = fleet.id(victim_index);
  ServiceProcess& victim = fleet.process(victim_index);
  const fs::path victim_claims = h.dir("claimed/" + victim_id);
  const fs::path victim_lock = h.dir("instances/" + victim_id + ".lock");

  // Every job samples, so that claims are held long enough to be caught.
  const Batch batch = mixed_jobs("kill", count, 1);
  ASSERT_EQ(drop_many(h, batch.files), 0u);
  const Strings held = pause_while_holding_claims(victim, victim_claims, 30);
  ASSERT_FALSE(held.empty()) << victim_id << " never held a claim\n" << h.spool_summary();
  std::set<std::string> attempted;  // held jobs whose attempt 1 had begun: it counts as a crash
  for (const std::string& name : held)
    if (entry_exists(h.dir("work/" + name + "/attempt-1"))) attempted.insert(name);
  EXPECT_EQ(victim.stop(SIGKILL), 128 + SIGKILL);
  const auto killed = Clock::now();
  ASSERT_TRUE(entry_exists(victim_lock)) << "a killed instance leaves its lock file";

  // A survivor sees the lock free at its next stale check and gives the claims back.
  const bool recovered = poll_until(
      [&] { return !entry_exists(victim_claims) && !entry_exists(victim_lock); }, 30, 0.01);
  const double recovery_s = seconds_since(killed);
  std::printf("[ reliability ] %zu claims of %s recovered %.3f s after SIGKILL\n", held.size(),
              victim_id.c_str(), recovery_s);
  ASSERT_TRUE(recovered) << "claimed/" << victim_id << "/ and its lock are still there\n"
                         << h.spool_summary() << fleet.log_tails();
  // One stale-check period plus a loop turn; the slack covers a loaded 2-core machine and
  // scales with sanitizers (kSlowdown), whose instances run their loop turns that much slower.
  EXPECT_LE(recovery_s, (stale_check_s + 1.5) * kSlowdown)
      << "recovery must come at the next stale check";

  std::set<std::string> rolled_forward;
  for (const std::string& name : held) {
    std::size_t recoveries = 0;
    for (std::size_t i = 0; i < fleet.size(); ++i) {
      if (i == victim_index) continue;
      for (const json& e : fleet.process(i).log_events()) {
        if (e.is_discarded() || e.value("event", "") != "job_recovered" ||
            e.value("job", "") != name || e.value("from_instance", "") != victim_id)
          continue;
        ++recoveries;
        if (e.value("action", "") == "rolled_forward") rolled_forward.insert(name);
      }
    }
    EXPECT_EQ(recoveries, 1u) << name << " held by " << victim_id
                              << " must be recovered by exactly one survivor";
  }

  ASSERT_TRUE(wait_for_terminal_count(
      h, count, 90, [&] { return fleet.any_running(); }, [&] { return fleet.log_tails(); }));
  expect_each_job_terminal_once(h, batch);
  // The victim may have been killed inside a commit, after its result (or even the move to
  // done/) and before the log line and the removal of work/<J>/: at most one job per worker.
  const TerminalEvents events = fleet.terminal_events();
  std::set<std::string> by_victim, unlogged;
  for (const auto& [name, want] : batch.expected) {
    if (h.result(name)["worker"].value("instance", "") != victim_id) continue;
    by_victim.insert(name);
    if (!events.count(name)) unlogged.insert(name);
  }
  EXPECT_LE(unlogged.size(), h.config().at("max_concurrent_jobs").get<std::size_t>())
      << "jobs committed by " << victim_id << " without a log line: " << json(unlogged);
  expect_spool_drained(h, unlogged);
  expect_one_terminal_event_per_job(h, batch, events, by_victim);
  std::printf("[ reliability ] %zu held claims: %zu rolled forward, %zu committed unlogged\n",
              held.size(), rolled_forward.size(), unlogged.size());
  for (const std::string& name : held) {
    if (rolled_forward.count(name)) continue;
    const json r = h.result(name);
    EXPECT_NE(r["worker"].value("instance", ""), victim_id)
        << name << " was given back, so a survivor must have run it";
    if (!attempted.count(name)) continue;
    EXPECT_GE(r.value("attempt", 0), 2) << name << ": the killed attempt 1 must be counted";
  }
  fleet.expect_alive(victim_id);
  fleet.stop_all();
}

// A stopped (SIGSTOP) instance stops its heartbeat: healthcheck of the whole spool is unhealthy
// while another instance runs on, healthcheck --instance tells the two apart, and resuming the
// stopped one makes the spool healthy again. (The heartbeat limit is max(10 s, 3 heartbeats).)
TEST(Reliability, HealthcheckReportsAStoppedInstanceWhileAnotherRuns) {
  ServiceHarness h("reliability-sigstop");
  h.make_layout();
  Fleet fleet(h, "hc-");
  ASSERT_TRUE(fleet.start_one_by_one());
  const std::string spool = "healthcheck --spool " + quoted(h.spool());
  auto instance = [&](std::size_t i) { return spool + " --instance " + fleet.id(i); };
  EXPECT_EQ(run_bluenoise(spool).exit_code, 0) << "three running instances";

  ServiceProcess& stopped = fleet.process(0);
  ASSERT_TRUE(pause_process(stopped.pid()));
  const auto paused = Clock::now();
  const bool noticed = poll_until([&] { return run_bluenoise(spool).exit_code == 1; }, 20, 0.5);
  const double after_s = seconds_since(paused);
  EXPECT_TRUE(noticed) << "the spool stayed healthy " << after_s << " s after SIGSTOP";
  EXPECT_GE(after_s, 5.0) << "unhealthy before the heartbeat limit: not because of the stop";
  EXPECT_EQ(run_bluenoise(instance(0)).exit_code, 1) << "the stopped instance";
  EXPECT_EQ(run_bluenoise(instance(1)).exit_code, 0) << "a running instance";
  EXPECT_EQ(run_bluenoise(instance(2)).exit_code, 0) << "a running instance";
  // The running instances still serve while the other is stopped.
  Batch batch;
  add_missing_mesh_jobs(batch, "sigstop", 4);
  ASSERT_EQ(drop_many(h, batch.files), 0u);
  EXPECT_TRUE(poll_until([&] { return terminal_count(h) >= 4; }, 20)) << h.spool_summary();

  resume_process(stopped.pid());
  EXPECT_TRUE(poll_until([&] { return run_bluenoise(spool).exit_code == 0; }, 10, 0.2))
      << "still unhealthy after SIGCONT\n"
      << fleet.log_tails();
  fleet.expect_alive();
  fleet.stop_all();
}

// Instances started at the same moment: each takes its lock before creating claimed/<self>/,
// so another's recovery of "dead" instances cannot remove the folder of one still starting.
TEST(Reliability, InstancesStartedAtTheSameMomentAllKeepServing) {
  ServiceHarness h("reliability-together");
  h.make_layout();
  const std::size_t rounds = 5;
  std::size_t broken_rounds = 0;
  for (std::size_t round = 0; round < rounds; ++round) {
    Fleet fleet(h, "r" + std::to_string(round) + "-");
    ASSERT_TRUE(fleet.start_together());
    Batch batch;
    add_missing_mesh_jobs(batch, "together-" + std::to_string(round), 6);
    ASSERT_EQ(drop_many(h, batch.files), 0u);
    // All jobs end terminal as long as one instance lives; what must not happen is that an
    // instance refuses to start ("already running"), loses its claim folder or dies.
    const bool settled = poll_until([&] { return terminal_count(h) >= 6 * (round + 1); }, 20);
    std::string lost;
    for (std::size_t i = 0; i < fleet.size(); ++i) {
      if (!fleet.process(i).alive()) {
        const std::optional<int> code = fleet.process(i).exit_code();
        lost += " " + fleet.id(i) + " (exited: " + (code ? std::to_string(*code) : "?") + ")";
      } else if (!entry_exists(h.dir("claimed/" + fleet.id(i)))) {
        lost += " " + fleet.id(i) + " (no claimed/ folder)";
      }
    }
    EXPECT_TRUE(settled) << h.spool_summary();
    EXPECT_EQ(lost, "") << "round " << round
                        << ": instances that did not start, lost claimed/<id>/ or died\n"
                        << fleet.log_tails();
    broken_rounds += lost.empty() ? 0 : 1;
    for (std::size_t i = 0; i < fleet.size(); ++i)
      if (fleet.process(i).alive()) fleet.process(i).stop(SIGTERM);
  }
  std::printf("[ reliability ] %zu of %zu rounds of simultaneous starts broke an instance\n",
              broken_rounds, rounds);
}

}  // namespace
}  // namespace bluenoise::testing
