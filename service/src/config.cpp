// SPDX-License-Identifier: MIT
// Service configuration (docs/design.md §4). Every key, its range and its default are documented in
// config/README.md; config/config.schema.json says the same in JSON Schema, and
// config/service.json holds the defaults of ServiceConfig (tests check all three agree).
#include "bluenoise/service/config.h"

#include <fmt/format.h>

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <thread>

#include "bluenoise/errors.h"
#include "bluenoise/service/failure.h"

namespace bluenoise::service {
namespace {

constexpr JsonLimits kConfigJsonLimits{.max_bytes = 1024 * 1024, .max_depth = 16};
constexpr std::int64_t kMaxJobBytes = 16 * 1024 * 1024;
constexpr double kMaxJobTimeout = 7 * 86'400.0;  // a week

/// "" or 1..64 of [A-Za-z0-9._-], starting with a letter or digit: the instance id names
/// claimed/<id>/ and instances/<id>.lock, so "." and ".." (and hidden files) must not be ids.
bool valid_instance_id(const std::string& id) {
  if (id.empty()) return true;
  if (id.size() > 64 || std::isalnum(static_cast<unsigned char>(id.front())) == 0) return false;
  return std::all_of(id.begin(), id.end(), [](char c) {
    return std::isalnum(static_cast<unsigned char>(c)) != 0 || c == '.' || c == '_' || c == '-';
  });
}

template <typename T>
void set_if(std::optional<T> value, T& target) {
  if (value) target = std::move(*value);
}

std::string non_empty_string(const ObjectReader& reader, std::string_view key,
                             const std::string& current) {
  std::optional<std::string> value = reader.optional_string(key);
  if (!value) return current;
  if (value->empty()) reader.fail(key, "must not be empty (use \".\" for the current directory)");
  return *value;
}

void apply_job_limits(const ObjectReader& reader, JobLimits& job) {
  reader.allow_only({"max_job_bytes", "max_json_depth", "max_target_samples", "default_timeout_s",
                     "max_timeout_s"});
  if (auto v = reader.optional_integer("max_job_bytes", 1, kMaxJobBytes))
    job.json.max_bytes = static_cast<std::size_t>(*v);
  if (auto v = reader.optional_integer("max_json_depth", 2, 1000))
    job.json.max_depth = static_cast<int>(*v);
  if (auto v = reader.optional_integer("max_target_samples", 1, 1'000'000'000))
    job.max_target_samples = static_cast<std::size_t>(*v);
  set_if(reader.optional_positive_number("default_timeout_s", kMaxJobTimeout),
         job.default_timeout_s);
  set_if(reader.optional_positive_number("max_timeout_s", kMaxJobTimeout), job.max_timeout_s);
}

}  // namespace

std::span<const std::string_view> config_keys() {
  static constexpr std::string_view kKeys[] = {"$schema",
                                               "input_root",
                                               "output_root",
                                               "max_concurrent_jobs",
                                               "threads",
                                               "rescan_interval_s",
                                               "drain_timeout_s",
                                               "max_attempts",
                                               "min_free_bytes",
                                               "log_format",
                                               "log_level",
                                               "heartbeat_interval_s",
                                               "stale_check_interval_s",
                                               "backoff_initial_s",
                                               "backoff_max_s",
                                               "max_input_bytes",
                                               "max_memory_bytes",
                                               "job",
                                               "metrics_file",
                                               "instance_id"};
  return kKeys;
}

void apply_config_json(std::string_view text, std::string_view source, ServiceConfig& config) {
  const std::string name(source);
  const nlohmann::json doc = parse_strict_json(text, name, kConfigJsonLimits);
  const ObjectReader reader(doc, name, "");
  reader.allow_only(config_keys());
  // Work on a copy: a file with one bad key changes nothing.
  ServiceConfig c = config;
  (void)reader.optional_string("$schema");  // for editors; must be a string, otherwise ignored
  c.input_root = non_empty_string(reader, "input_root", c.input_root);
  c.output_root = non_empty_string(reader, "output_root", c.output_root);
  if (auto v = reader.optional_integer("max_concurrent_jobs", 0, 1024))
    c.max_concurrent_jobs = static_cast<std::size_t>(*v);
  if (auto v = reader.optional_integer("threads", 0, 1024)) c.threads = static_cast<int>(*v);
  set_if(reader.optional_positive_number("rescan_interval_s", 86'400.0), c.rescan_interval_s);
  set_if(reader.optional_number("drain_timeout_s", 0.0, 3'600.0), c.drain_timeout_s);
  if (auto v = reader.optional_integer("max_attempts", 1, 100))
    c.max_attempts = static_cast<int>(*v);
  set_if(reader.optional_uint64("min_free_bytes"), c.min_free_bytes);
  set_if(reader.optional_enum("log_format", {"json", "text"}), c.log_format);
  set_if(reader.optional_enum("log_level",
                              {"trace", "debug", "info", "warn", "error", "critical", "off"}),
         c.log_level);
  set_if(reader.optional_number("heartbeat_interval_s", 0.01, 3'600.0), c.heartbeat_interval_s);
  set_if(reader.optional_number("stale_check_interval_s", 0.01, 86'400.0),
         c.stale_check_interval_s);
  set_if(reader.optional_number("backoff_initial_s", 0.0, 86'400.0), c.backoff_initial_s);
  set_if(reader.optional_number("backoff_max_s", 0.0, 86'400.0), c.backoff_max_s);
  if (auto v = reader.optional_uint64("max_input_bytes")) {
    if (*v == 0) reader.fail("max_input_bytes", "must be at least 1, not 0");
    c.max_input_bytes = *v;
  }
  if (auto v = reader.optional_uint64("max_memory_bytes")) c.max_memory_bytes = *v;
  if (const std::optional<ObjectReader> job = reader.optional_object("job"))
    apply_job_limits(*job, c.job);
  set_if(reader.optional_string("metrics_file"), c.metrics_file);
  if (auto v = reader.optional_string("instance_id")) {
    if (!valid_instance_id(*v)) {
      reader.fail("instance_id",
                  "must be empty or 1-64 characters of [A-Za-z0-9._-] starting with a letter or "
                  "digit, not " +
                      describe_value(nlohmann::json(*v)));
    }
    c.instance_id = *v;
  }
  // The one rule across keys (JSON Schema cannot say it): a job without limits.timeout_s must
  // not get more time than one that asks for the most.
  if (c.job.default_timeout_s > c.job.max_timeout_s) {
    throw JobError(FailureKind::BadJob, name + ": job.default_timeout_s (" +
                                            fmt::format("{}", c.job.default_timeout_s) +
                                            ") must not exceed job.max_timeout_s (" +
                                            fmt::format("{}", c.job.max_timeout_s) + ")");
  }
  config = std::move(c);
}

ServiceConfig load_config_file(const std::string& path) {
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec))
    throw Error(ErrorCode::Usage, "config file '" + path + "' is a directory");
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    const int err = errno;
    throw Error(ErrorCode::InputMissing,
                "cannot open config file '" + path + "'" +
                    (err != 0 ? std::string(": ") + std::strerror(err) : std::string()));
  }
  // Read at most one byte past the limit: parse_strict_json reports the size, and a huge file
  // is not read into memory.
  std::string text;
  char buffer[64 * 1024];
  while (text.size() <= kConfigJsonLimits.max_bytes) {
    in.read(buffer, sizeof buffer);
    const auto got = static_cast<std::size_t>(in.gcount());
    if (got == 0) break;
    text.append(buffer, got);
  }
  if (in.bad()) throw Error(ErrorCode::Io, "cannot read config file '" + path + "'");
  if (text.size() > kConfigJsonLimits.max_bytes) {
    throw Error(ErrorCode::Usage, path + ": larger than the limit of " +
                                      std::to_string(kConfigJsonLimits.max_bytes) + " bytes");
  }

  ServiceConfig config;
  try {
    apply_config_json(text, path, config);
  } catch (const JobError& e) {
    throw Error(ErrorCode::Usage, e.what());
  }
  return config;
}

std::size_t effective_concurrency(const ServiceConfig& config) {
  if (config.max_concurrent_jobs != 0) return config.max_concurrent_jobs;
  return std::max(1u, std::thread::hardware_concurrency());
}

int effective_threads(const ServiceConfig& config) {
  if (config.threads != 0) return config.threads;
  return static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
}

}  // namespace bluenoise::service
