// SPDX-License-Identifier: MIT
// `bluenoise serve`: the event loop around the Scheduler. Waits on inotify (a wake-up hint),
// a signalfd for SIGTERM/SIGINT, an eventfd for finished jobs and the scheduler's timers; runs
// up to max_concurrent_jobs jobs at once as oneTBB tasks in one arena of `threads` threads (each
// job isolated, so a job's parallel stages only pick up work of the same job); enforces
// limits.timeout_s; on a signal stops claiming, drains within drain_timeout_s, gives the rest
// back to the inbox and exits 0.
#pragma once

#include <string>

#include "bluenoise/service/config.h"

namespace bluenoise::service {

struct ServeOptions {
  std::string spool;
  ServiceConfig config;
  bool poll = false;  ///< no inotify: discovery by rescans every min(rescan_interval_s, 1 s)
  /// Run even with effective UID 0. Off by default: a root service would write job outputs as
  /// root and a path-confinement bug would reach the whole machine.
  bool allow_root = false;
};

/// Runs until SIGTERM/SIGINT; returns the exit code (0 after a clean drain; 73 if the spool
/// cannot be created or written, 64 for a bad setting or when started as root without
/// allow_root).
[[nodiscard]] int serve(const ServeOptions& options);

/// `bluenoise healthcheck`. Every instance writes its own instances/<id>.status.json. With
/// `instance` set, that instance is checked alone; otherwise every instance whose file does not
/// say "stopped" (a clean exit) is, and at least one must be running. An instance is healthy
/// when its state is running or draining, its heartbeat is fresh (3 heartbeat intervals, at
/// least 10 s: a SIGSTOPped or hung instance goes stale), the disk is not low and its spool
/// folders are there. A dead instance's file is removed by the instance that recovers its
/// claims. Returns 0 if healthy, 1 otherwise; prints one line saying why.
[[nodiscard]] int healthcheck(const std::string& spool, const std::string& instance = "");

}  // namespace bluenoise::service
