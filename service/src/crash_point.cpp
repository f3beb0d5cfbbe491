// SPDX-License-Identifier: MIT
#include "bluenoise/service/crash_point.h"

#ifdef BLUENOISE_CRASH_POINTS

#include <unistd.h>

#include <cstdlib>
#include <string>

namespace bluenoise::service {
namespace {

/// BLUENOISE_CRASH_AT split at '@': the step and the job file name ("" = any job).
struct CrashTarget {
  std::string step;
  std::string job;
};

const CrashTarget& crash_target() {
  static const CrashTarget target = [] {
    CrashTarget t;
    const char* value = std::getenv("BLUENOISE_CRASH_AT");
    if (value == nullptr) return t;
    const std::string_view text(value);
    const std::size_t at = text.find('@');
    t.step = std::string(text.substr(0, at));
    if (at != std::string_view::npos) t.job = std::string(text.substr(at + 1));
    return t;
  }();
  return target;
}

void write_stderr(std::string_view text) {
  while (!text.empty()) {
    const ssize_t n = ::write(STDERR_FILENO, text.data(), text.size());
    if (n <= 0) return;
    text.remove_prefix(static_cast<std::size_t>(n));
  }
}

/// The write crash points armed on this thread (empty steps when none).
struct ArmedWrite {
  std::string_view half_written;
  std::string_view before_rename;
  std::string_view job;
};
thread_local ArmedWrite armed_write;

}  // namespace

void crash_point(std::string_view step, std::string_view job) {
  const CrashTarget& target = crash_target();
  if (step.empty() || target.step != step || (!target.job.empty() && target.job != job)) return;
  // One write(2) before dying: stdio buffers would be lost by _exit, which is the point.
  std::string line = "bluenoise: crash point '" + std::string(step) + "'";
  if (!job.empty()) line += " (job " + std::string(job) + ")";
  line += ": _exit(" + std::to_string(kCrashPointExitCode) + ")\n";
  write_stderr(line);
  ::_exit(kCrashPointExitCode);
}

CrashPointsInWrite::CrashPointsInWrite(std::string_view half_written_step,
                                       std::string_view before_rename_step, std::string_view job) {
  armed_write = {half_written_step, before_rename_step, job};
}

CrashPointsInWrite::~CrashPointsInWrite() { armed_write = {}; }

void crash_point_in_write(WritePhase phase) {
  const ArmedWrite& a = armed_write;
  crash_point(phase == WritePhase::HalfWritten ? a.half_written : a.before_rename, a.job);
}

}  // namespace bluenoise::service

#endif
