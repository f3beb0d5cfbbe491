// SPDX-License-Identifier: MIT
// The event loop of `serve`: claims jobs while there is room, runs them on a oneTBB arena,
// enforces their timeouts, reacts to what its EventSource reports (new inbox entries, lost
// events, a stop request) and, after a stop, drains: no new claims, running jobs may finish
// until drain_timeout_s, then they are cancelled and released. The server's source is
// signalfd + inotify + an eventfd; tests give it a scripted fake.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "bluenoise/service/clock.h"
#include "bluenoise/service/config.h"
#include "bluenoise/service/event_log.h"
#include "bluenoise/service/file_system.h"
#include "bluenoise/service/scheduler.h"

namespace bluenoise::service {

/// What one wait of the loop brought.
struct LoopEvents {
  std::optional<std::string> stop;  ///< a stop request, named as logged (the signal)
  std::vector<std::string> names;   ///< entries that appeared in the inbox
  bool overflow = false;            ///< entries may have been missed: rescan the inbox
  bool watch_lost = false;          ///< the inbox itself was deleted or moved away
};

class EventSource {
 public:
  virtual ~EventSource() = default;
  /// Whether new inbox entries are reported (false: the loop rescans at every wake-up).
  [[nodiscard]] virtual bool watching() const = 0;
  /// Watches a recreated inbox; false when that fails (the source stops watching).
  virtual bool rewatch() = 0;
  /// Waits at most `timeout_s` for events or a wake(); may return none.
  virtual LoopEvents wait(double timeout_s) = 0;
  /// Ends the current or next wait() early; callable from any thread (a job finished).
  virtual void wake() = 0;
};

/// What the loop works with; all of it must outlive the loop.
struct ServeLoopParts {
  Scheduler& scheduler;  ///< started; stopping it is the caller's
  EventSource& events;
  const Clock& clock;
  FileSystem& fs;
  const ServiceConfig& config;
  EventLog& log;
};

/// Runs until a stop request and its drain are done; returns once no job is running.
void run_serve_loop(const ServeLoopParts& parts);

}  // namespace bluenoise::service
