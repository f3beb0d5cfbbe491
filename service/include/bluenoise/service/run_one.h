// SPDX-License-Identifier: MIT
// `bluenoise run-one`: one job as one process, for schedulers that spread work over machines
// (Kubernetes Indexed Jobs, Slurm arrays). The same parse -> validate -> run path as the
// service; the result JSON is committed with no-replace next to the outputs, so a task that is
// retried after it committed does not run again.
#pragma once

#include <optional>
#include <string>

#include "bluenoise/service/config.h"

namespace bluenoise::service {

struct RunOneOptions {
  std::string job;  ///< job file; empty when chosen from the manifest
  std::string
      manifest;  ///< text file, one job file per line ('#' comments and blank lines skipped)
  std::optional<long> index;  ///< 0-based line of the manifest; else JOB_COMPLETION_INDEX or
                              ///< SLURM_ARRAY_TASK_ID
  std::string result;         ///< default: <output_root>/<job_id>.result.json
  ServiceConfig config;
};

/// Returns the exit code: 0 ok (also when the result was already committed as succeeded), the
/// failure's sysexits code otherwise (SPEC 4; config/README.md has the table), 75 when stopped
/// by SIGTERM (retry later).
[[nodiscard]] int run_one(const RunOneOptions& options);

/// The job file an array task runs: line `index` of the manifest, relative paths resolved
/// against the manifest's folder. Throws bluenoise::Error(Usage / InputMissing).
[[nodiscard]] std::string manifest_entry(const std::string& manifest, long index);

/// The array index from --index or the environment (JOB_COMPLETION_INDEX, then
/// SLURM_ARRAY_TASK_ID); throws bluenoise::Error(Usage) if there is none or it is not a number.
[[nodiscard]] long array_index(const std::optional<long>& flag);

}  // namespace bluenoise::service
