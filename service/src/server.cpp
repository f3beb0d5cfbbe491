// SPDX-License-Identifier: MIT
#include "bluenoise/service/server.h"

#include <malloc.h>
#include <oneapi/tbb/global_control.h>
#include <oneapi/tbb/task_arena.h>
#include <oneapi/tbb/task_group.h>
#include <poll.h>
#include <signal.h>
#include <sys/eventfd.h>
#include <sys/inotify.h>
#include <sys/signalfd.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <limits>
#include <map>
#include <memory>
#include <mutex>
#include <sstream>
#include <vector>

#include "bluenoise/errors.h"
#include "bluenoise/service/event_log.h"
#include "bluenoise/service/job.h"
#include "bluenoise/service/scheduler.h"
#include "bluenoise/unique_fd.h"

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

void drain_eventfd(int fd) {
  std::uint64_t value = 0;
  while (read(fd, &value, sizeof value) == sizeof value) {
  }
}

/// Reads pending inotify events; returns false on queue overflow (a rescan is needed).
/// Sets `watch_lost` when the inbox itself was deleted or moved away (the watch is gone).
bool read_inotify(int fd, Scheduler& scheduler, bool& watch_lost) {
  alignas(inotify_event) char buffer[64 * 1024];
  bool complete = true;
  for (;;) {
    const ssize_t n = read(fd, buffer, sizeof buffer);
    if (n <= 0) break;
    for (ssize_t offset = 0; offset < n;) {
      const auto* event = reinterpret_cast<const inotify_event*>(buffer + offset);
      if (event->mask & IN_Q_OVERFLOW) complete = false;
      if (event->mask & (IN_IGNORED | IN_DELETE_SELF | IN_MOVE_SELF)) watch_lost = true;
      if (event->len > 0) scheduler.notice(event->name);
      offset += static_cast<ssize_t>(sizeof(inotify_event) + event->len);
    }
  }
  return complete;
}

// Jobs run on TBB worker threads, whose glibc malloc arenas hand freed memory straight back to
// the kernel: every job then page-faults its meshes in again, which made the sampling stages of
// a job 30-40 % slower in the service than in one process (bench/results/service.md). Keep
// freed memory for the next job instead (blocks under 32 MiB from the arenas, no trimming), and
// return it with malloc_trim() when the service goes idle.
void keep_freed_memory() {
  mallopt(M_MMAP_THRESHOLD, 32 << 20);
  mallopt(M_TRIM_THRESHOLD, std::numeric_limits<int>::max());
}

}  // namespace

int serve(const ServeOptions& options) {
  const ServiceConfig& config = options.config;
  EventLog log(parse_log_format(config.log_format), config.log_level);
  if (geteuid() == 0 && !options.allow_root) {
    log.error("start_failed", {{"spool", options.spool},
                               {"message",
                                "refusing to run as root (effective UID 0): run as an unprivileged "
                                "user, or pass --allow-root"}});
    return static_cast<int>(ErrorCode::Usage);
  }

  // SIGTERM/SIGINT are taken through a signalfd; block them before any thread starts.
  sigset_t signals;
  sigemptyset(&signals);
  sigaddset(&signals, SIGTERM);
  sigaddset(&signals, SIGINT);
  pthread_sigmask(SIG_BLOCK, &signals, nullptr);
  const unique_fd signal_fd(signalfd(-1, &signals, SFD_NONBLOCK | SFD_CLOEXEC));
  const unique_fd done_fd(eventfd(0, EFD_NONBLOCK | EFD_CLOEXEC));

  keep_freed_memory();
  PosixFileSystem fs;
  SystemClock clock;
  Scheduler scheduler(fs, clock, config, log, options.spool);
  try {
    scheduler.start();
  } catch (const Error& e) {
    log.error("start_failed", {{"spool", options.spool}, {"message", e.what()}});
    return e.code() == ErrorCode::Usage ? static_cast<int>(ErrorCode::Usage)
                                        : static_cast<int>(ErrorCode::CannotCreateOutput);
  }

  unique_fd inotify_fd;
  const auto watch_inbox = [&] {
    return inotify_add_watch(inotify_fd.get(), scheduler.spool().inbox().c_str(),
                             IN_MOVED_TO | IN_CLOSE_WRITE | IN_DELETE_SELF | IN_MOVE_SELF) >= 0;
  };
  if (!options.poll) {
    inotify_fd = unique_fd(inotify_init1(IN_NONBLOCK | IN_CLOEXEC));
    if (inotify_fd.get() < 0 || !watch_inbox()) {
      log.warn("inotify_unavailable", {{"message", "falling back to polling"}});
      inotify_fd = unique_fd();
    }
  }
  // Without inotify, discovery is the rescan timer, at least once a second.
  const double wake_interval =
      inotify_fd.get() < 0 ? std::min(config.rescan_interval_s, 1.0) : config.rescan_interval_s;

  const std::size_t capacity = effective_concurrency(config);
  // Jobs are submitted from this thread, which does not take part: every arena slot goes to a
  // worker, and the global pool must have that many workers.
  const int threads = effective_threads(config);
  const tbb::global_control workers(tbb::global_control::max_allowed_parallelism,
                                    static_cast<std::size_t>(threads) + 1);
  tbb::task_arena arena(threads, 0);
  tbb::task_group group;
  std::map<std::string, std::shared_ptr<Running>> running;
  std::mutex finished_mutex;
  std::vector<std::string> finished;
  bool draining = false;
  bool drain_cancelled = false;
  double next_poll = 0.0;
  bool trimmed = true;  // whether the memory of the last jobs went back since the last one ran
  double drain_deadline = 0.0;

  log.info("serving", {{"spool", options.spool},
                       {"instance", scheduler.instance()},
                       {"max_concurrent_jobs", capacity},
                       {"threads", effective_threads(config)},
                       {"discovery", inotify_fd.get() < 0 ? "poll" : "inotify"}});
  scheduler.write_status("running");

  for (;;) {
    double now = clock.now();
    if (!draining && running.size() < capacity) {
      for (Claim& c : scheduler.claim(capacity - running.size())) {
        auto job = std::make_shared<Running>();
        job->timeout_s =
            job_timeout(fs, join(scheduler.spool().claimed(scheduler.instance()), c.name), config);
        job->deadline = now + job->timeout_s;
        job->claim = std::move(c);
        running[job->claim.name] = job;
        arena.execute([&, job] {
          group.run([&, job] {
            tbb::this_task_arena::isolate([&] {
              try {
                JobRun run = scheduler.run(job->claim, CancelFlag{&job->cancel});
                if (!run.cancelled) {
                  scheduler.complete(job->claim, run);
                } else if (job->reason.load() == static_cast<int>(StopReason::Timeout)) {
                  scheduler.complete(job->claim, scheduler.timed_out(job->claim, job->timeout_s));
                } else {
                  scheduler.release(job->claim);
                }
              } catch (const std::exception& e) {
                // Not expected (run and complete handle their errors); the job stays claimed
                // and is recovered at the next start, but the slot must not leak.
                log.error("job_task_failed", {{"job", job->claim.name}, {"message", e.what()}});
              }
            });
            {
              std::scoped_lock lock(finished_mutex);
              finished.push_back(job->claim.name);
            }
            const std::uint64_t one = 1;
            [[maybe_unused]] const ssize_t w = write(done_fd.get(), &one, sizeof one);
          });
        });
      }
    }
    if (draining && running.empty()) break;
    const bool idle = running.empty() && !scheduler.has_pending();
    if (idle && !trimmed) malloc_trim(0);
    trimmed = idle;

    // Sleep until a signal, an inotify event, a finished job or the next timer.
    double wake = std::min(scheduler.next_timer(), now + wake_interval);
    for (const auto& [name, job] : running) wake = std::min(wake, job->deadline);
    if (draining) wake = std::min(wake, drain_deadline);
    if (!draining && scheduler.has_pending() && running.size() < capacity) wake = now;
    const int timeout_ms = static_cast<int>(std::clamp((wake - now) * 1e3, 0.0, 60'000.0));
    pollfd fds[3] = {
        {signal_fd.get(), POLLIN, 0}, {done_fd.get(), POLLIN, 0}, {inotify_fd.get(), POLLIN, 0}};
    poll(fds, inotify_fd.get() < 0 ? 2 : 3, timeout_ms);
    now = clock.now();

    if (fds[0].revents & POLLIN) {
      signalfd_siginfo info{};
      while (read(signal_fd.get(), &info, sizeof info) == sizeof info) {
        if (!draining) {
          draining = true;
          drain_deadline = now + config.drain_timeout_s;
          log.info("draining", {{"signal", strsignal(static_cast<int>(info.ssi_signo))},
                                {"in_flight", running.size()},
                                {"drain_timeout_s", config.drain_timeout_s}});
          scheduler.write_status("draining");
        }
      }
    }
    if (fds[1].revents & POLLIN) {
      drain_eventfd(done_fd.get());
      std::scoped_lock lock(finished_mutex);
      for (const std::string& name : finished) running.erase(name);
      finished.clear();
    }
    bool watch_lost = false;
    if (inotify_fd.get() >= 0 && (fds[2].revents & POLLIN) &&
        !read_inotify(inotify_fd.get(), scheduler, watch_lost)) {
      log.info("inotify_overflow", {{"action", "rescan"}});
      scheduler.rescan();
    }
    if (watch_lost) scheduler.repair_layout();  // the inbox was deleted: recreate it now
    if (scheduler.take_inbox_recreated() && inotify_fd.get() >= 0) {
      // A recreated inbox is a new directory: the old watch died with the old one.
      if (watch_inbox()) {
        log.info("inotify_rearmed", {{"path", scheduler.spool().inbox()}});
      } else {
        log.warn("inotify_unavailable", {{"message", "falling back to polling"}});
        inotify_fd = unique_fd();
      }
      scheduler.rescan();
    }
    for (const auto& [name, job] : running) {
      if (now >= job->deadline && !job->cancel.load()) {
        job->reason = static_cast<int>(StopReason::Timeout);
        job->cancel = true;
      }
    }
    if (draining && now >= drain_deadline && !drain_cancelled) {
      drain_cancelled = true;
      for (const auto& [name, job] : running) {
        if (!job->cancel.load()) {
          job->reason = static_cast<int>(StopReason::Drain);
          job->cancel = true;
        }
      }
    }
    // Without inotify the inbox is rescanned at every wake-up (at least once a second), not
    // only every rescan_interval_s.
    if (inotify_fd.get() < 0 && !draining && now >= next_poll) {
      scheduler.rescan();
      next_poll = now + wake_interval;
    }
    scheduler.maintain(draining ? "draining" : "running");
  }
  arena.execute([&] { group.wait(); });
  scheduler.stop();
  const SchedulerCounters c = scheduler.counters();
  log.info("stopped", {{"succeeded", c.succeeded},
                       {"failed", c.failed},
                       {"rejected", c.rejected},
                       {"deferred", c.deferred},
                       {"released", c.released}});
  return 0;
}

namespace {

/// One instance's verdict: "" when healthy, else why not.
std::string instance_problem(const nlohmann::json& status, double now) {
  const double age = now - status.value("updated_at_s", 0.0);
  const double limit = std::max(10.0, 3.0 * status.value("heartbeat_interval_s", 2.0));
  const std::string state = status.value("state", "");
  char text[160];
  if (state != "running" && state != "draining") return "it is " + state;
  if (age > limit) {
    std::snprintf(text, sizeof text, "heartbeat is %.1f s old (limit %.1f s; stopped or hung?)",
                  age, limit);
    return text;
  }
  const nlohmann::json conditions = status.value("conditions", nlohmann::json::object());
  if (conditions.value("disk_low", false)) return "disk low (" + conditions.dump() + ")";
  if (!conditions.value("spool_ok", true))
    return "spool folders are missing and cannot be recreated";
  return "";
}

nlohmann::json read_status(const std::string& path) {
  std::ifstream in(path);
  std::stringstream text;
  text << in.rdbuf();
  return in ? nlohmann::json::parse(text.str(), nullptr, false) : nlohmann::json();
}

}  // namespace

int healthcheck(const std::string& spool, const std::string& instance) {
  const double now = SystemClock().now();
  const std::string dir = join(spool, "instances");
  constexpr std::string_view kSuffix = ".status.json";
  std::vector<std::string> names;
  if (!instance.empty()) {
    names.push_back(instance);
  } else {
    PosixFileSystem fs;
    for (const DirEntry& e : fs.list(dir))
      if (e.kind == EntryKind::Regular && e.name.ends_with(kSuffix) && !e.name.starts_with('.'))
        names.push_back(e.name.substr(0, e.name.size() - kSuffix.size()));
  }
  std::size_t live = 0;
  std::string report;
  for (const std::string& name : names) {
    const std::string path = join(dir, name + std::string(kSuffix));
    const nlohmann::json status = read_status(path);
    if (!status.is_object()) {
      std::printf("unhealthy: %s is missing or unreadable\n", path.c_str());
      return 1;
    }
    const std::string state = status.value("state", "");
    if (instance.empty() && state == "stopped") continue;  // left cleanly: not part of it
    if (const std::string problem = instance_problem(status, now); !problem.empty()) {
      std::printf("unhealthy: %s (instance %s)\n", problem.c_str(), name.c_str());
      return 1;
    }
    ++live;
    char line[128];
    std::snprintf(line, sizeof line, "%s%s %s (heartbeat %.1f s ago)", report.empty() ? "" : ", ",
                  name.c_str(), state.c_str(), now - status.value("updated_at_s", 0.0));
    report += line;
  }
  if (live == 0) {
    std::printf("unhealthy: no instance is running on %s\n", spool.c_str());
    return 1;
  }
  std::printf("healthy: %s\n", report.c_str());
  return 0;
}

}  // namespace bluenoise::service
