// SPDX-License-Identifier: MIT
// A test-only crash switch for the claim/commit protocol (tests/test_crash_recovery.cpp).
//
// Built only when bluenoise_service is compiled with BLUENOISE_CRASH_POINTS (CMake option of the
// same name, on with the tests, off in shipped builds); otherwise every call below is an empty
// inline function. With the switch built in, BLUENOISE_CRASH_AT=STEP (or STEP@J.json to crash
// only for the job file J.json), read once per process, makes the process write one line to
// stderr and _exit(86) at that step: no destructors, no flush, like a power cut for the process.
//
// The steps, in protocol order:
//   after_claim           inbox/J renamed into claimed/<instance>/J
//   after_attempt_dir     work/J/attempt-<n>/ created (with its claim.json)
//   run_job               while the job runs (job and mesh read, sampling not started): poison
//   mid_output            half of the output's temp file written, before fsync and rename
//   after_output_rename   the output renamed into place
//   before_result_rename  the result's temp file written and fsynced, not yet linked into results/
//   after_result_rename   results/J committed, the job file still in claimed/
//   before_job_move       just before claimed/<instance>/J moves to done/, failed/ or rejected/
//
// Include this header only from bluenoise_service's own sources: the definition is PRIVATE.
#pragma once

#include <string_view>

namespace bluenoise::service {

/// The exit status of a process killed by a crash point.
inline constexpr int kCrashPointExitCode = 86;

/// Where inside FileSystem::write_atomic a write crash point fires.
enum class WritePhase { HalfWritten, BeforeRename };

#ifdef BLUENOISE_CRASH_POINTS

inline constexpr bool kCrashPointsBuilt = true;

/// Dies with kCrashPointExitCode if BLUENOISE_CRASH_AT names `step` (and `job`, if it has one).
void crash_point(std::string_view step, std::string_view job = "");

/// Arms the write crash points of the calling thread while it lives: a write_atomic on this
/// thread then calls crash_point(half_written_step, job) after half of its bytes and
/// crash_point(before_rename_step, job) before publishing ("" = no crash point there).
class CrashPointsInWrite {
 public:
  CrashPointsInWrite(std::string_view half_written_step, std::string_view before_rename_step,
                     std::string_view job);
  ~CrashPointsInWrite();
  CrashPointsInWrite(const CrashPointsInWrite&) = delete;
  CrashPointsInWrite& operator=(const CrashPointsInWrite&) = delete;
};

/// Called by write_atomic at `phase`: fires the armed crash point of the calling thread.
void crash_point_in_write(WritePhase phase);

#else

inline constexpr bool kCrashPointsBuilt = false;

inline void crash_point(std::string_view, std::string_view = "") {}

class CrashPointsInWrite {
 public:
  CrashPointsInWrite(std::string_view, std::string_view, std::string_view) {}
};

inline void crash_point_in_write(WritePhase) {}

#endif

}  // namespace bluenoise::service
