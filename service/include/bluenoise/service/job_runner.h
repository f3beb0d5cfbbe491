// SPDX-License-Identifier: MIT
// Runs one claimed job file: parse -> validate -> read the mesh inside input_root -> sample ->
// write the outputs inside output_root (atomically) -> build the result JSON. Shared by
// `serve` and `run-one`; it does not touch the spool (the scheduler commits the result).
#pragma once

#include <functional>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <string_view>

#include "bluenoise/errors.h"
#include "bluenoise/service/config.h"
#include "bluenoise/service/failure.h"
#include "bluenoise/service/file_system.h"

namespace bluenoise::service {

/// Who ran a job (the result's "worker").
struct WorkerInfo {
  std::string instance;
  std::string host;
  long pid = 0;
  std::string version;
};
[[nodiscard]] WorkerInfo this_worker(std::string instance);

struct JobContext {
  FileSystem& fs;
  const ServiceConfig& config;
  const WorkerInfo& worker;
  CancelFlag cancel;
  /// The spool root, whose free space counts for min_free_bytes like the output root's ("" =
  /// not checked, as in run-one).
  std::string spool_root;
  /// Called for each pipeline stage with its duration (the service logs it).
  std::function<void(std::string_view stage, double ms)> on_stage;
};

/// A result or status document as written to disk: indented, newline-terminated, with any
/// invalid UTF-8 (from a file name or an input's bytes in a message) replaced, so that writing
/// a result can never fail on its contents.
[[nodiscard]] std::string json_text(const nlohmann::json& value);

struct JobTimes {
  std::optional<double> enqueued;  ///< when the job file reached the inbox (its mtime)
  double claimed = 0.0;
};

struct JobRun {
  Disposition disposition = Disposition::Failed;
  std::optional<JobFailure> failure;  ///< empty on success
  bool cancelled = false;             ///< the cancel flag stopped it; no result, no outputs
  std::string job_id;                 ///< "" when the file did not say
  std::size_t samples = 0;
  double run_ms = 0.0;    ///< wall time of the pipeline alone (benchmarks: service overhead)
  nlohmann::json result;  ///< the complete result JSON (config/result.schema.json)
};

/// Runs the job file at `job_path`, whose spool name is `file_name`. Never throws for anything
/// the job or its mesh can do wrong; every failure is in the returned JobRun.
[[nodiscard]] JobRun run_job(const JobContext& context, const std::string& job_path,
                             const std::string& file_name, int attempt, const JobTimes& times);

/// A result for a job that was never run (poison, not a regular file, bad name).
[[nodiscard]] nlohmann::json failure_result(const std::string& job_id, const JobFailure& failure,
                                            int attempt, const WorkerInfo& worker,
                                            const JobTimes& times, double now);

/// Resolves a job path inside `root`: every existing component below the root must be a plain
/// directory (the last one a regular file for inputs); symlinks are refused. Throws
/// JobError(BadJob) for a symlink, InputMissing for a missing input.
/// `label` starts the messages ("part-42.json: input.mesh").
[[nodiscard]] std::string resolve_input(FileSystem& fs, const std::string& root,
                                        const std::string& relative, const std::string& label);
/// The same for an output: creates the missing parent folders; refuses symlinks and an
/// existing non-regular file at the destination.
[[nodiscard]] std::string prepare_output(FileSystem& fs, const std::string& root,
                                         const std::string& relative, const std::string& label);

}  // namespace bluenoise::service
