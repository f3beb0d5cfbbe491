// SPDX-License-Identifier: MIT
#include "bluenoise/service/server.h"

#include <malloc.h>
#include <poll.h>
#include <signal.h>
#include <sys/eventfd.h>
#include <sys/inotify.h>
#include <sys/signalfd.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <limits>
#include <memory>
#include <sstream>
#include <vector>

#include "bluenoise/errors.h"
#include "bluenoise/service/event_log.h"
#include "bluenoise/service/job.h"
#include "bluenoise/service/scheduler.h"
#include "bluenoise/service/serve_loop.h"
#include "bluenoise/unique_fd.h"

namespace bluenoise::service {
namespace {

/// SIGTERM and SIGINT, blocked in the calling thread (and so in every thread it starts later):
/// they are taken through a signalfd instead, and wait there until the loop reads them.
sigset_t block_stop_signals() {
  sigset_t signals;
  sigemptyset(&signals);
  sigaddset(&signals, SIGTERM);
  sigaddset(&signals, SIGINT);
  pthread_sigmask(SIG_BLOCK, &signals, nullptr);
  return signals;
}

/// The server's events: the stop signals through a signalfd, finished jobs through an eventfd,
/// inbox entries through inotify (when available and wanted).
class PosixEventSource final : public EventSource {
 public:
  PosixEventSource(const sigset_t& signals, const std::string& inbox, bool use_inotify,
                   EventLog& log)
      : inbox_(inbox) {
    signal_fd_.reset(signalfd(-1, &signals, SFD_NONBLOCK | SFD_CLOEXEC));
    done_fd_.reset(eventfd(0, EFD_NONBLOCK | EFD_CLOEXEC));
    if (use_inotify) {
      inotify_fd_.reset(inotify_init1(IN_NONBLOCK | IN_CLOEXEC));
      if (inotify_fd_.get() < 0 || !rewatch()) {
        log.warn("inotify_unavailable", {{"message", "falling back to polling"}});
        inotify_fd_.reset();
      }
    }
  }

  [[nodiscard]] bool watching() const override { return inotify_fd_.get() >= 0; }

  bool rewatch() override {
    if (inotify_add_watch(inotify_fd_.get(), inbox_.c_str(),
                          IN_MOVED_TO | IN_CLOSE_WRITE | IN_DELETE_SELF | IN_MOVE_SELF) >= 0)
      return true;
    inotify_fd_.reset();
    return false;
  }

  LoopEvents wait(double timeout_s) override {
    pollfd fds[3] = {
        {signal_fd_.get(), POLLIN, 0}, {done_fd_.get(), POLLIN, 0}, {inotify_fd_.get(), POLLIN, 0}};
    poll(fds, watching() ? 3 : 2, static_cast<int>(timeout_s * 1e3));
    LoopEvents events;
    if (fds[0].revents & POLLIN) {
      signalfd_siginfo info{};
      while (read(signal_fd_.get(), &info, sizeof info) == sizeof info)
        if (!events.stop) events.stop = strsignal(static_cast<int>(info.ssi_signo));
    }
    if (fds[1].revents & POLLIN) drain_eventfd(done_fd_.get());
    if (watching() && (fds[2].revents & POLLIN)) read_inotify(events);
    return events;
  }

  void wake() override {
    const std::uint64_t one = 1;
    [[maybe_unused]] const ssize_t w = write(done_fd_.get(), &one, sizeof one);
  }

 private:
  static void drain_eventfd(int fd) {
    std::uint64_t value = 0;
    while (read(fd, &value, sizeof value) == sizeof value) {
    }
  }

  /// Reads pending inotify events: the names, a queue overflow, the loss of the inbox itself.
  void read_inotify(LoopEvents& events) {
    alignas(inotify_event) char buffer[64 * 1024];
    for (;;) {
      const ssize_t n = read(inotify_fd_.get(), buffer, sizeof buffer);
      if (n <= 0) break;
      for (ssize_t offset = 0; offset < n;) {
        const auto* event = reinterpret_cast<const inotify_event*>(buffer + offset);
        if (event->mask & IN_Q_OVERFLOW) events.overflow = true;
        if (event->mask & (IN_IGNORED | IN_DELETE_SELF | IN_MOVE_SELF)) events.watch_lost = true;
        if (event->len > 0) events.names.emplace_back(event->name);
        offset += static_cast<ssize_t>(sizeof(inotify_event) + event->len);
      }
    }
  }

  std::string inbox_;
  unique_fd signal_fd_, done_fd_, inotify_fd_;
};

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

  // Before any thread starts, and before the start-up work a stop request may arrive during.
  const sigset_t signals = block_stop_signals();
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

  PosixEventSource events(signals, scheduler.spool().inbox(), !options.poll, log);
  log.info("serving", {{"spool", options.spool},
                       {"instance", scheduler.instance()},
                       {"max_concurrent_jobs", effective_concurrency(config)},
                       {"threads", effective_threads(config)},
                       {"discovery", events.watching() ? "inotify" : "poll"}});
  scheduler.write_status("running");
  run_serve_loop({.scheduler = scheduler,
                  .events = events,
                  .clock = clock,
                  .fs = fs,
                  .config = config,
                  .log = log});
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
