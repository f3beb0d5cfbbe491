// SPDX-License-Identifier: MIT
// The service's structured log: one event per line, either a JSON object ({"ts", "level",
// "event", ...fields}) or readable text ("ts level event key=value ..."), through spdlog.
#pragma once

#include <spdlog/common.h>

#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <string_view>

#include "bluenoise/service/clock.h"

namespace spdlog {
class logger;
}

namespace bluenoise::service {

enum class LogFormat { Json, Text };

class EventLog {
 public:
  /// Logs to stderr.
  EventLog(LogFormat format, std::string_view level);
  /// Logs to the given logger (tests use an ostream sink), stamping each line with `clock`
  /// (nullptr: the system clock; it must outlive the log).
  EventLog(LogFormat format, std::string_view level, std::shared_ptr<spdlog::logger> logger,
           const Clock* clock = nullptr);

  void event(spdlog::level::level_enum level, std::string_view name, const nlohmann::json& fields);
  void info(std::string_view name, const nlohmann::json& fields = nlohmann::json::object()) {
    event(spdlog::level::info, name, fields);
  }
  void warn(std::string_view name, const nlohmann::json& fields = nlohmann::json::object()) {
    event(spdlog::level::warn, name, fields);
  }
  void error(std::string_view name, const nlohmann::json& fields = nlohmann::json::object()) {
    event(spdlog::level::err, name, fields);
  }
  void debug(std::string_view name, const nlohmann::json& fields = nlohmann::json::object()) {
    event(spdlog::level::debug, name, fields);
  }

 private:
  LogFormat format_;
  std::shared_ptr<spdlog::logger> logger_;
  const Clock* clock_;
};

/// Parses "json" / "text"; throws bluenoise::Error(Usage) otherwise.
[[nodiscard]] LogFormat parse_log_format(std::string_view text);

/// RFC 3339 UTC with milliseconds: "2026-12-12T16:05:00.123Z".
[[nodiscard]] std::string rfc3339(double seconds_since_epoch);

}  // namespace bluenoise::service
