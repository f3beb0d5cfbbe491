// SPDX-License-Identifier: MIT
// Why a job did not succeed: one table (failure.cpp) maps each kind to its result-JSON code, its
// sysexits exit code for `run-one` (docs/design.md §4), whether a retry can help, and where the job
// file goes (failed/, rejected/ or deferred/).
#pragma once

#include <string>

#include "bluenoise/errors.h"

namespace bluenoise::service {

enum class FailureKind {
  NotAJob,  ///< not a JSON object at all (empty, binary, truncated, too big, too deep) -> rejected/
  DuplicateJob,        ///< a job id whose result is already committed, submitted again -> rejected/
  BadJob,              ///< JSON, but the schema or a path rule is broken -> failed/, 65
  BadMesh,             ///< the mesh is corrupt or has nothing to sample -> failed/, 65
  InputMissing,        ///< the mesh does not exist -> failed/, 66
  CannotCreateOutput,  ///< output directory or file cannot be created -> failed/, 73
  Io,                  ///< read/write error -> deferred/, 74, retryable
  DiskFull,            ///< ENOSPC/EDQUOT or below min_free_bytes -> deferred/, 75, retryable
  InputChanged,        ///< the mesh changed while it was read -> deferred/, 75, retryable
  Timeout,             ///< over limits.timeout_s -> failed/, 124 (not retryable)
  Poison,              ///< crashed the worker max_attempts times -> failed/, 70
  Internal,            ///< a bug -> failed/, 70
};

/// The job file's final directory.
enum class Disposition { Done, Failed, Rejected, Deferred };

struct JobFailure {
  FailureKind kind = FailureKind::Internal;
  std::string message;  ///< a sentence naming the file and the reason
};

[[nodiscard]] const char* failure_code(FailureKind kind);  ///< "bad_job", "disk_full", ...
[[nodiscard]] int exit_code(FailureKind kind);             ///< sysexits.h
[[nodiscard]] bool retryable(FailureKind kind);
[[nodiscard]] Disposition disposition(FailureKind kind);
[[nodiscard]] const char* to_string(Disposition d);  ///< "done", "failed", "rejected", "deferred"

/// Maps a core error (bluenoise::Error) raised while running a job to a failure kind.
[[nodiscard]] FailureKind failure_kind(ErrorCode code);

/// Thrown by the job parser/validator and the runner; carries the failure to report.
class JobError : public std::runtime_error {
 public:
  JobError(FailureKind kind, const std::string& message)
      : std::runtime_error(message), kind_(kind) {}
  [[nodiscard]] FailureKind kind() const { return kind_; }
  [[nodiscard]] JobFailure failure() const { return {kind_, what()}; }

 private:
  FailureKind kind_;
};

}  // namespace bluenoise::service
