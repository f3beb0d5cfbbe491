// SPDX-License-Identifier: MIT
// `bluenoise run-one`: one job as one process, for schedulers that spread work over machines
// (Kubernetes Indexed Jobs, Slurm arrays). The same parse -> validate -> run path as the
// service; the result JSON is committed with no-replace next to the outputs, so a task that is
// retried after it committed does not run again.
//
// Two runs of one job at once (a requeue while the first still runs, two arrays over one
// manifest) serialise on `<output_root>/.<job_id>.lock` (flock): the second waits, then finds
// the committed result. Under that lock the job's stale temp files (".<name>.tmp-*", left by a
// killed run) next to its outputs and its default result are removed. A result file that
// holds another job's result (one --result shared by an array) is refused (exit 64).
#pragma once

#include <functional>
#include <optional>
#include <string>

#include "bluenoise/service/config.h"

namespace bluenoise::service {

struct RunOneOptions {
  std::string job;  ///< job file; empty when chosen from the manifest
  std::string
      manifest;  ///< text file, one job file per line ('#' comments and blank lines skipped)
  std::optional<long> index;  ///< 0-based line of the manifest; else from the environment
                              ///< (array_index)
  std::string result;         ///< default: <output_root>/<job_id>.result.json
  ServiceConfig config;
};

/// Returns the exit code: 0 ok (also when the result was already committed as succeeded), the
/// failure's code otherwise (config/README.md has the table: 124 for a timeout, which a retry
/// cannot help), 75 when stopped by SIGTERM (retry later). Throws bluenoise::Error for what
/// goes wrong before the job starts (no job, bad manifest or index, foreign result file).
[[nodiscard]] int run_one(const RunOneOptions& options);

/// The `run-one` command: checks that there is a job file or a manifest (not both), loads the
/// configuration with `load_config`, runs run_one, and turns every error that stops it before
/// the job starts into one log line in the configured format (JSON unless the configuration
/// says text): {"event":"run_one_failed","exit_code":N,"message":...}. Returns the exit code.
[[nodiscard]] int run_one_command(RunOneOptions options,
                                  const std::function<ServiceConfig()>& load_config);

/// The job file an array task runs: line `index` of the manifest, relative paths resolved
/// against the manifest's folder. Throws bluenoise::Error(Usage / InputMissing).
[[nodiscard]] std::string manifest_entry(const std::string& manifest, long index);

/// The array index: --index (negative: Usage error), else the variable of the engine that is
/// running: SLURM_ARRAY_TASK_ID when SLURM_JOB_ID is set (sbatch exports the submitter's
/// environment, so other variables may be stray), JOB_COMPLETION_INDEX when
/// KUBERNETES_SERVICE_HOST is set; with neither engine recognisable, whichever of the two is
/// set, and a Usage error if both are set and disagree. Throws bluenoise::Error(Usage) if
/// there is none or it is not a number >= 0.
[[nodiscard]] long array_index(const std::optional<long>& flag);

}  // namespace bluenoise::service
