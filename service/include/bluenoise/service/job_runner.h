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
#include <vector>

#include "bluenoise/errors.h"
#include "bluenoise/pipeline.h"
#include "bluenoise/service/clock.h"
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
  /// The result's timestamps and total time.
  const Clock& clock;
  CancelFlag cancel;
  /// The spool root, whose free space counts for min_free_bytes like the output root's ("" =
  /// not checked, as in run-one).
  std::string spool_root;
  /// Called for each pipeline stage with its duration (the service logs it).
  std::function<void(std::string_view stage, double ms)> on_stage;
  /// Called with each progress line of a long stage (the remesh's rounds; the service logs
  /// them as job_progress events). Empty: not reported.
  std::function<void(std::string_view line)> on_progress = {};
  /// Called once the job is valid and its input read, before any work: claims the job's output
  /// paths for it, throwing JobError(BadJob) if another job owns one (the scheduler keeps the
  /// owners in the spool). Empty: not checked (run-one).
  std::function<void(const std::string& job_name, const std::vector<std::string>& outputs)>
      reserve_outputs = {};
};

/// Memory a run of `options` on `mesh` needs at its peak, estimated before any work from the
/// size M_sub will have: with `subdivision = auto` its edges are at most h_sub =
/// options.auto_edge_fraction * R_min, so it has about kSubVerticesPerArea * area / h_sub^2
/// vertices (3.0 and 3.7 measured on a cube at N = 2e5 and 2e4: midpoint splits halve edges, so
/// the count jumps by 4x steps); uniform levels multiply the input's vertices by 4 per level.
/// Each M_sub vertex costs about kBytesPerSubVertex at the peak (mesh, adjacency, tensors,
/// geodesic fronts; 384 and 396 B measured with the same runs, peak RSS / vertices).
inline constexpr double kSubVerticesPerArea = 4.0;
inline constexpr double kBytesPerSubVertex = 400.0;
[[nodiscard]] double estimate_memory_bytes(const TriangleMesh& mesh,
                                           const PipelineOptions& options);
/// The default of max_memory_bytes: half of the machine's memory (or of the cgroup's limit,
/// when it is lower).
[[nodiscard]] std::uint64_t default_max_memory_bytes();
/// Throws Error(Usage) naming `label`, the limit and the estimate when the estimate is above
/// `limit` (0: default_max_memory_bytes()). Every front end (serve, run-one, sample) calls it
/// after reading the mesh and before sampling it.
void check_memory_limit(const TriangleMesh& mesh, const PipelineOptions& options,
                        std::uint64_t limit, const std::string& label);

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

}  // namespace bluenoise::service
