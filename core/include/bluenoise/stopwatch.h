// SPDX-License-Identifier: MIT
// A monotonic lap timer for measuring stage durations. It reads std::chrono::steady_clock, not
// the wall clock: durations must not jump when the system time is set, and they are only ever
// reported, never compared with timestamps.
#pragma once

#include <chrono>

namespace bluenoise {

class Stopwatch {
 public:
  /// Milliseconds since construction or the previous lap; starts the next lap.
  double lap() {
    const auto now = std::chrono::steady_clock::now();
    const double ms = std::chrono::duration<double, std::milli>(now - last_).count();
    last_ = now;
    return ms;
  }

 private:
  std::chrono::steady_clock::time_point last_ = std::chrono::steady_clock::now();
};

}  // namespace bluenoise
