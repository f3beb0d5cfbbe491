// SPDX-License-Identifier: MIT
#include "status_writer.h"

#include <algorithm>

#include "bluenoise/service/event_log.h"

namespace bluenoise::service {

bool disk_low(const StatusSnapshot& s) {
  return !s.free_output || !s.free_spool ||
         std::min(*s.free_output, *s.free_spool) < s.min_free_bytes;
}

nlohmann::json status_json(const StatusSnapshot& s) {
  const auto json_of = [](const std::optional<std::uint64_t>& v) {
    return v ? nlohmann::json(*v) : nlohmann::json(nullptr);
  };
  const SchedulerCounters& c = s.counters;
  return {{"schema_version", 1},
          {"instance", s.worker.instance},
          {"host", s.worker.host},
          {"pid", s.worker.pid},
          {"version", s.worker.version},
          {"state", s.state},
          {"started_at", rfc3339(s.started_at)},
          {"updated_at", rfc3339(s.now)},
          {"updated_at_s", s.now},
          {"heartbeat_interval_s", s.heartbeat_interval_s},
          {"spool", s.spool_counts},
          {"in_flight", s.in_flight},
          {"processed",
           {{"succeeded", c.succeeded},
            {"failed", c.failed},
            {"rejected", c.rejected},
            {"deferred", c.deferred},
            {"released", c.released},
            {"recovered", c.recovered},
            {"poisoned", c.poisoned},
            {"duplicates", c.duplicates}}},
          {"conditions",
           {{"disk_low", disk_low(s)},
            {"spool_ok", s.spool_ok},
            {"free_bytes_output", json_of(s.free_output)},
            {"free_bytes_spool", json_of(s.free_spool)},
            {"min_free_bytes", s.min_free_bytes}}}};
}

std::string metrics_text(const StatusSnapshot& s) {
  const SchedulerCounters& c = s.counters;
  std::string text =
      "# HELP bluenoise_jobs_total Jobs this instance finished, by outcome.\n"
      "# TYPE bluenoise_jobs_total counter\n";
  for (const auto& [status, n] : {std::pair<const char*, std::size_t>{"succeeded", c.succeeded},
                                  {"failed", c.failed},
                                  {"rejected", c.rejected},
                                  {"deferred", c.deferred},
                                  {"released", c.released},
                                  {"poisoned", c.poisoned}})
    text +=
        "bluenoise_jobs_total{outcome=\"" + std::string(status) + "\"} " + std::to_string(n) + "\n";
  text +=
      "# HELP bluenoise_spool_jobs Job files per spool folder.\n"
      "# TYPE bluenoise_spool_jobs gauge\n";
  for (const auto& [folder, n] : s.spool_counts.items())
    text += "bluenoise_spool_jobs{folder=\"" + folder + "\"} " + n.dump() + "\n";
  text +=
      "# HELP bluenoise_stage_seconds Time spent per pipeline stage.\n"
      "# TYPE bluenoise_stage_seconds summary\n";
  for (const auto& [stage, total] : s.stages) {
    text += "bluenoise_stage_seconds_sum{stage=\"" + stage + "\"} " +
            std::to_string(total.first / 1e3) + "\n";
    text += "bluenoise_stage_seconds_count{stage=\"" + stage + "\"} " +
            std::to_string(total.second) + "\n";
  }
  text += "# TYPE bluenoise_jobs_in_flight gauge\nbluenoise_jobs_in_flight " +
          std::to_string(s.in_flight_count) + "\n";
  text += "# TYPE bluenoise_disk_low gauge\nbluenoise_disk_low " +
          std::string(disk_low(s) ? "1" : "0") + "\n";
  return text;
}

}  // namespace bluenoise::service
