// SPDX-License-Identifier: MIT
// Service configuration (docs/design.md §4): config/service.json holds the defaults, a --config
// file overrides them, flags override the file. Unknown keys are errors. Schema:
// config/config.schema.json.
#pragma once

#include <cstdint>
#include <span>
#include <string>
#include <string_view>

#include "bluenoise/service/job.h"

namespace bluenoise::service {

struct ServiceConfig {
  std::string input_root = ".";
  std::string output_root = ".";
  std::size_t max_concurrent_jobs = 0;         ///< 0: the number of cores
  int threads = 0;                             ///< oneTBB threads in all; 0: the number of cores
  double rescan_interval_s = 5.0;              ///< full inbox rescan even without inotify events
  double drain_timeout_s = 8.0;                ///< on SIGTERM (below Docker's 10 s grace)
  int max_attempts = 3;                        ///< worker crashes before a job is poison
  std::uint64_t min_free_bytes = 64ull << 20;  ///< below this on the output or spool fs: defer
  std::string log_format = "json";             ///< "json" or "text"
  std::string log_level = "info";              ///< spdlog level name
  // Added beyond docs/design.md §4 (documented in config/README.md):
  double heartbeat_interval_s = 2.0;     ///< status.json rewrite period
  double stale_check_interval_s = 10.0;  ///< how often dead instances' claims are recovered
  double backoff_initial_s = 5.0;        ///< deferred job: initial * 2^(deferrals-1), capped
  double backoff_max_s = 300.0;
  std::uint64_t max_input_bytes = 2ull << 30;  ///< mesh file size limit
  /// Jobs whose estimated peak memory (estimate_memory_bytes, job_runner.h) is above this are
  /// refused before they start (bad_job); 0 = default_max_memory_bytes().
  std::uint64_t max_memory_bytes = 0;
  JobLimits job;             ///< job file limits, N range, timeouts
  std::string metrics_file;  ///< Prometheus textfile; "" = off
  std::string instance_id;   ///< "" = <host>-<pid>-<random>
};

/// The keys a configuration file may have: every setting, "$schema" and "job".
[[nodiscard]] std::span<const std::string_view> config_keys();

/// Applies a configuration JSON document (a complete or partial service.json) over `config`.
/// Throws JobError(BadJob) naming `source` and the key for unknown keys or bad values.
void apply_config_json(std::string_view text, std::string_view source, ServiceConfig& config);

/// Reads a configuration file over the built-in defaults. Throws bluenoise::Error(Usage /
/// InputMissing) with the file name and the reason.
[[nodiscard]] ServiceConfig load_config_file(const std::string& path);

/// max_concurrent_jobs / threads with 0 replaced by the number of cores.
[[nodiscard]] std::size_t effective_concurrency(const ServiceConfig& config);
[[nodiscard]] int effective_threads(const ServiceConfig& config);

}  // namespace bluenoise::service
