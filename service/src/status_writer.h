// SPDX-License-Identifier: MIT
// The documents a scheduler publishes about itself: status.json (the heartbeat healthcheck
// reads) and the Prometheus text-format metrics file. Pure functions of a snapshot, so the
// scheduler takes its locks once to gather it and the rendering needs none.
#pragma once

#include <cstddef>
#include <cstdint>
#include <functional>
#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <string_view>
#include <utility>

#include "bluenoise/service/job_runner.h"
#include "bluenoise/service/scheduler.h"

namespace bluenoise::service {

/// Per pipeline stage: total milliseconds and how many runs.
using StageTotals = std::map<std::string, std::pair<double, std::size_t>, std::less<>>;

struct StatusSnapshot {
  const WorkerInfo& worker;
  std::string_view state;  ///< "running", "draining", "stopped"
  double started_at = 0.0;
  double now = 0.0;
  double heartbeat_interval_s = 0.0;
  nlohmann::json spool_counts;  ///< job files per spool folder
  nlohmann::json in_flight;     ///< [{job, attempt, claimed}]
  std::size_t in_flight_count = 0;
  SchedulerCounters counters;
  StageTotals stages;
  std::optional<std::uint64_t> free_output;  ///< nullopt: could not be measured
  std::optional<std::uint64_t> free_spool;
  std::uint64_t min_free_bytes = 0;
  bool spool_ok = true;
};

/// Free space below min_free_bytes on either file system, or not measurable (counts as low).
[[nodiscard]] bool disk_low(const StatusSnapshot& s);
[[nodiscard]] nlohmann::json status_json(const StatusSnapshot& s);
[[nodiscard]] std::string metrics_text(const StatusSnapshot& s);

}  // namespace bluenoise::service
