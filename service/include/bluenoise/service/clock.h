// SPDX-License-Identifier: MIT
// Wall-clock time behind an interface, so the scheduler's timers (rescan, backoff, heartbeat,
// stale-claim checks) can be driven by a fake clock in tests without sleeping.
#pragma once

namespace bluenoise::service {

class Clock {
 public:
  virtual ~Clock() = default;
  /// Seconds since the Unix epoch.
  [[nodiscard]] virtual double now() const = 0;
};

class SystemClock final : public Clock {
 public:
  [[nodiscard]] double now() const override;
};

/// Test clock: time moves only when told.
class ManualClock final : public Clock {
 public:
  explicit ManualClock(double start = 1.0e9) : now_(start) {}
  [[nodiscard]] double now() const override { return now_; }
  void advance(double seconds) { now_ += seconds; }

 private:
  double now_;
};

}  // namespace bluenoise::service
