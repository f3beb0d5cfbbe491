// SPDX-License-Identifier: MIT
// The core's small exception family. Each error carries a category that maps to a sysexits code.
#pragma once

#include <atomic>
#include <stdexcept>
#include <string>

namespace bluenoise {

enum class ErrorCode {
  Usage = 64,               ///< EX_USAGE: bad command line or option value
  InvalidInput = 65,        ///< EX_DATAERR: corrupt mesh, bad job, nothing to sample
  InputMissing = 66,        ///< EX_NOINPUT: file does not exist / cannot be opened
  Internal = 70,            ///< EX_SOFTWARE: a bug
  CannotCreateOutput = 73,  ///< EX_CANTCREAT
  Io = 74,                  ///< EX_IOERR: read/write failure
  Temporary = 75,           ///< EX_TEMPFAIL: e.g. disk full, retry later
};

/// Base of every error the core throws on purpose. what() is a complete sentence for a user,
/// naming the file where there is one.
class Error : public std::runtime_error {
 public:
  Error(ErrorCode code, const std::string& message) : std::runtime_error(message), code_(code) {}
  [[nodiscard]] ErrorCode code() const { return code_; }
  [[nodiscard]] int exit_code() const { return static_cast<int>(code_); }

 private:
  ErrorCode code_;
};

/// Thrown when a CancelFlag is raised (the service's drain or job timeout); not an Error,
/// because it says nothing about the input.
class Cancelled : public std::runtime_error {
 public:
  Cancelled() : std::runtime_error("cancelled") {}
};

/// Cooperative cancellation: long-running stages call check() now and then. Default: never.
struct CancelFlag {
  const std::atomic<bool>* flag = nullptr;
  void check() const {
    if (flag != nullptr && flag->load(std::memory_order_relaxed)) throw Cancelled();
  }
};

}  // namespace bluenoise
