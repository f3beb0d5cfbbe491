// SPDX-License-Identifier: MIT
#include "bluenoise/service/serve_loop.h"

#include <malloc.h>
#include <oneapi/tbb/global_control.h>
#include <oneapi/tbb/task_arena.h>
#include <oneapi/tbb/task_group.h>

#include <algorithm>
#include <atomic>
#include <map>
#include <memory>
#include <mutex>

#include "bluenoise/service/job.h"

namespace bluenoise::service {
namespace {

enum class StopReason : int { None = 0, Timeout = 1, Drain = 2 };

/// One running job as the loop sees it.
struct Running {
  Claim claim;
  double deadline = 0.0;
  double timeout_s = 0.0;
  std::atomic<bool> cancel{false};
  std::atomic<int> reason{0};
};

/// The job's timeout from its file, read cheaply before it runs (the runner validates fully).
double job_timeout(FileSystem& fs, const std::string& path, const ServiceConfig& config) {
  try {
    const JobSpec job = parse_job(fs.read(path, config.job.json.max_bytes),
                                  path.substr(path.rfind('/') + 1), config.job);
    return job.timeout_s;
  } catch (const std::exception&) {
    return config.job.default_timeout_s;  // the runner will report what is wrong
  }
}

/// The state of one run of the loop.
class Loop {
 public:
  explicit Loop(const ServeLoopParts& parts)
      : p_(parts),
        capacity_(effective_concurrency(parts.config)),
        // Jobs are submitted from this thread, which does not take part: every arena slot goes
        // to a worker, and the global pool must have that many workers.
        workers_(tbb::global_control::max_allowed_parallelism,
                 static_cast<std::size_t>(effective_threads(parts.config)) + 1),
        arena_(effective_threads(parts.config), 0),
        // Without a watch, discovery is the rescan timer, at least once a second.
        wake_interval_(parts.events.watching() ? parts.config.rescan_interval_s
                                               : std::min(parts.config.rescan_interval_s, 1.0)) {}

  void run() {
    for (;;) {
      double now = p_.clock.now();
      if (!draining_ && running_.size() < capacity_) start_jobs(now);
      if (draining_ && running_.empty()) break;
      const bool idle = running_.empty() && !p_.scheduler.has_pending();
      if (idle && !trimmed_) malloc_trim(0);
      trimmed_ = idle;
      const LoopEvents events = p_.events.wait(sleep_s(now));
      now = p_.clock.now();
      if (events.stop) begin_drain(*events.stop, now);
      collect_finished();
      handle_inbox(events);
      cancel_overdue(now);
      // Without a watch the inbox is rescanned at every wake-up (at least once a second), not
      // only every rescan_interval_s.
      if (!p_.events.watching() && !draining_ && now >= next_poll_) {
        p_.scheduler.rescan();
        next_poll_ = now + wake_interval_;
      }
      p_.scheduler.maintain(draining_ ? "draining" : "running");
    }
    arena_.execute([&] { group_.wait(); });
  }

 private:
  /// How long to sleep: until the next timer, job deadline or drain deadline; not at all when
  /// claimable work waits.
  [[nodiscard]] double sleep_s(double now) const {
    double wake = std::min(p_.scheduler.next_timer(), now + wake_interval_);
    for (const auto& [name, job] : running_) wake = std::min(wake, job->deadline);
    if (draining_) wake = std::min(wake, drain_deadline_);
    if (!draining_ && p_.scheduler.has_pending() && running_.size() < capacity_) wake = now;
    return std::clamp(wake - now, 0.0, 60.0);
  }

  void start_jobs(double now) {
    for (Claim& c : p_.scheduler.claim(capacity_ - running_.size())) {
      auto job = std::make_shared<Running>();
      job->timeout_s = job_timeout(
          p_.fs, join(p_.scheduler.spool().claimed(p_.scheduler.instance()), c.name), p_.config);
      job->deadline = now + job->timeout_s;
      job->claim = std::move(c);
      running_[job->claim.name] = job;
      arena_.execute([this, job] { group_.run([this, job] { run_job_task(*job); }); });
    }
  }

  /// On a worker thread: runs the job, commits or releases it, and tells the loop.
  void run_job_task(Running& job) {
    tbb::this_task_arena::isolate([&] {
      try {
        JobRun run = p_.scheduler.run(job.claim, CancelFlag{&job.cancel});
        if (!run.cancelled) {
          p_.scheduler.complete(job.claim, run);
        } else if (job.reason.load() == static_cast<int>(StopReason::Timeout)) {
          p_.scheduler.complete(job.claim, p_.scheduler.timed_out(job.claim, job.timeout_s));
        } else {
          p_.scheduler.release(job.claim);
        }
      } catch (const std::exception& e) {
        // Not expected (run and complete handle their errors); the job stays claimed and is
        // recovered at the next start, but the slot must not leak.
        p_.log.error("job_task_failed", {{"job", job.claim.name}, {"message", e.what()}});
      }
    });
    {
      std::scoped_lock lock(finished_mutex_);
      finished_.push_back(job.claim.name);
    }
    p_.events.wake();
  }

  void begin_drain(const std::string& why, double now) {
    if (draining_) return;
    draining_ = true;
    drain_deadline_ = now + p_.config.drain_timeout_s;
    p_.log.info("draining", {{"signal", why},
                             {"in_flight", running_.size()},
                             {"drain_timeout_s", p_.config.drain_timeout_s}});
    p_.scheduler.write_status("draining");
  }

  void collect_finished() {
    std::scoped_lock lock(finished_mutex_);
    for (const std::string& name : finished_) running_.erase(name);
    finished_.clear();
  }

  void handle_inbox(const LoopEvents& events) {
    for (const std::string& name : events.names) p_.scheduler.notice(name);
    if (events.overflow) {
      p_.log.info("inotify_overflow", {{"action", "rescan"}});
      p_.scheduler.rescan();
    }
    if (events.watch_lost) p_.scheduler.repair_layout();  // the inbox was deleted: recreate it
    if (p_.scheduler.take_inbox_recreated() && p_.events.watching()) {
      // A recreated inbox is a new directory: the old watch died with the old one.
      if (p_.events.rewatch()) {
        p_.log.info("inotify_rearmed", {{"path", p_.scheduler.spool().inbox()}});
      } else {
        p_.log.warn("inotify_unavailable", {{"message", "falling back to polling"}});
      }
      p_.scheduler.rescan();
    }
  }

  /// Cancels the jobs past their timeout, and every job once the drain's time is up.
  void cancel_overdue(double now) {
    for (const auto& [name, job] : running_) {
      if (now >= job->deadline && !job->cancel.load()) {
        job->reason = static_cast<int>(StopReason::Timeout);
        job->cancel = true;
      }
    }
    if (draining_ && now >= drain_deadline_ && !drain_cancelled_) {
      drain_cancelled_ = true;
      for (const auto& [name, job] : running_) {
        if (!job->cancel.load()) {
          job->reason = static_cast<int>(StopReason::Drain);
          job->cancel = true;
        }
      }
    }
  }

  const ServeLoopParts& p_;
  const std::size_t capacity_;
  const tbb::global_control workers_;
  tbb::task_arena arena_;
  tbb::task_group group_;
  const double wake_interval_;
  std::map<std::string, std::shared_ptr<Running>> running_;
  std::mutex finished_mutex_;
  std::vector<std::string> finished_;
  bool draining_ = false;
  bool drain_cancelled_ = false;
  double drain_deadline_ = 0.0;
  double next_poll_ = 0.0;
  bool trimmed_ = true;  // whether the memory of the last jobs went back since the last one ran
};

}  // namespace

void run_serve_loop(const ServeLoopParts& parts) { Loop(parts).run(); }

}  // namespace bluenoise::service
