// SPDX-License-Identifier: MIT
#include "bluenoise/service/failure.h"

#include <array>

namespace bluenoise::service {
namespace {

struct FailureInfo {
  FailureKind kind;
  const char* code;
  int exit_code;  // sysexits.h; 124 (timeout(1)'s code) for a timeout, which sysexits lacks
  bool retryable;
  Disposition disposition;
};

// The one table (documented in config/README.md; result codes in config/result.schema.json).
constexpr std::array<FailureInfo, 12> kFailures = {{
    {FailureKind::NotAJob, "not_a_job", 65, false, Disposition::Rejected},
    {FailureKind::DuplicateJob, "duplicate_job", 65, false, Disposition::Rejected},
    {FailureKind::BadJob, "bad_job", 65, false, Disposition::Failed},
    {FailureKind::BadMesh, "bad_mesh", 65, false, Disposition::Failed},
    {FailureKind::InputMissing, "input_missing", 66, false, Disposition::Failed},
    {FailureKind::CannotCreateOutput, "cannot_create_output", 73, false, Disposition::Failed},
    {FailureKind::Io, "io_error", 74, true, Disposition::Deferred},
    {FailureKind::DiskFull, "disk_full", 75, true, Disposition::Deferred},
    {FailureKind::InputChanged, "input_changed", 75, true, Disposition::Deferred},
    {FailureKind::Timeout, "timeout", 124, false, Disposition::Failed},
    {FailureKind::Poison, "poison", 70, false, Disposition::Failed},
    {FailureKind::Internal, "internal", 70, false, Disposition::Failed},
}};

const FailureInfo& info(FailureKind kind) {
  for (const FailureInfo& entry : kFailures)
    if (entry.kind == kind) return entry;
  return kFailures.back();  // unreachable for valid enumerators: treat as Internal
}

}  // namespace

const char* failure_code(FailureKind kind) { return info(kind).code; }
int exit_code(FailureKind kind) { return info(kind).exit_code; }
bool retryable(FailureKind kind) { return info(kind).retryable; }
Disposition disposition(FailureKind kind) { return info(kind).disposition; }

const char* to_string(Disposition d) {
  switch (d) {
    case Disposition::Done:
      return "done";
    case Disposition::Failed:
      return "failed";
    case Disposition::Rejected:
      return "rejected";
    case Disposition::Deferred:
      return "deferred";
  }
  return "failed";
}

FailureKind failure_kind(ErrorCode code) {
  switch (code) {
    case ErrorCode::Usage:
      return FailureKind::BadJob;
    case ErrorCode::InvalidInput:
      return FailureKind::BadMesh;
    case ErrorCode::InputMissing:
      return FailureKind::InputMissing;
    case ErrorCode::CannotCreateOutput:
      return FailureKind::CannotCreateOutput;
    case ErrorCode::Io:
      return FailureKind::Io;
    case ErrorCode::Temporary:
      return FailureKind::DiskFull;
    case ErrorCode::Internal:
      return FailureKind::Internal;
  }
  return FailureKind::Internal;
}

}  // namespace bluenoise::service
