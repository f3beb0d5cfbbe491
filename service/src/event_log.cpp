// SPDX-License-Identifier: MIT
#include "bluenoise/service/event_log.h"

#include <spdlog/sinks/stdout_sinks.h>
#include <spdlog/spdlog.h>

#include <cmath>
#include <cstdio>
#include <ctime>

#include "bluenoise/errors.h"

namespace bluenoise::service {
namespace {

std::shared_ptr<spdlog::logger> stderr_logger() {
  // Not registered globally: several EventLogs (tests) must not collide on a name.
  return std::make_shared<spdlog::logger>("bluenoise-service",
                                          std::make_shared<spdlog::sinks::stderr_sink_mt>());
}

/// A field for the text format: control characters (newlines above all, which would forge log
/// lines) and backslashes are escaped as \n, \t, \\ or \xNN.
std::string text_value(const nlohmann::json& value) {
  const std::string raw = value.is_string() ? value.get<std::string>() : value.dump();
  std::string out;
  out.reserve(raw.size());
  for (const char c : raw) {
    const auto u = static_cast<unsigned char>(c);
    if (c == '\\') {
      out += "\\\\";
    } else if (c == '\n') {
      out += "\\n";
    } else if (c == '\r') {
      out += "\\r";
    } else if (c == '\t') {
      out += "\\t";
    } else if (u < 0x20 || u == 0x7f) {
      char hex[8];
      std::snprintf(hex, sizeof hex, "\\x%02x", u);
      out += hex;
    } else {
      out += c;
    }
  }
  return out;
}

}  // namespace

EventLog::EventLog(LogFormat format, std::string_view level)
    : EventLog(format, level, stderr_logger()) {}

EventLog::EventLog(LogFormat format, std::string_view level, std::shared_ptr<spdlog::logger> logger,
                   const Clock* clock)
    : format_(format), logger_(std::move(logger)), clock_(clock) {
  logger_->set_pattern("%v");  // the line is formatted here, timestamp included
  logger_->set_level(spdlog::level::from_str(std::string(level)));
  logger_->flush_on(spdlog::level::trace);
}

void EventLog::event(spdlog::level::level_enum level, std::string_view name,
                     const nlohmann::json& fields) {
  if (!logger_->should_log(level)) return;
  const double now = clock_ != nullptr ? clock_->now() : SystemClock().now();
  const auto level_name = spdlog::level::to_string_view(level);
  std::string line;
  if (format_ == LogFormat::Json) {
    nlohmann::json object = {{"ts", rfc3339(now)},
                             {"level", std::string(level_name.data(), level_name.size())},
                             {"event", name}};
    for (const auto& [key, value] : fields.items()) object[key] = value;
    line = object.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
  } else {
    line = rfc3339(now) + " " + std::string(level_name.data(), level_name.size()) + " " +
           std::string(name);
    for (const auto& [key, value] : fields.items()) line += " " + key + "=" + text_value(value);
  }
  logger_->log(level, "{}", line);
}

LogFormat parse_log_format(std::string_view text) {
  if (text == "json") return LogFormat::Json;
  if (text == "text") return LogFormat::Text;
  throw Error(ErrorCode::Usage,
              "log_format must be 'json' or 'text', not '" + std::string(text) + "'");
}

std::string rfc3339(double seconds_since_epoch) {
  const auto whole = static_cast<std::time_t>(std::floor(seconds_since_epoch));
  const int millis = static_cast<int>((seconds_since_epoch - static_cast<double>(whole)) * 1000.0);
  std::tm utc{};
  gmtime_r(&whole, &utc);
  char buffer[40];
  const std::size_t n = std::strftime(buffer, sizeof buffer, "%Y-%m-%dT%H:%M:%S", &utc);
  std::snprintf(buffer + n, sizeof buffer - n, ".%03dZ", std::min(millis, 999));
  return buffer;
}

}  // namespace bluenoise::service
