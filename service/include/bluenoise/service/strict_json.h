// SPDX-License-Identifier: MIT
// Strict JSON for untrusted files (job files, configuration): a size and nesting limit checked
// while parsing (nothing recursive runs on the input), UTF-8 validation, and duplicate keys as
// errors; then typed field readers whose errors name the file and the field ("job.json:
// sampling.target_samples must be an integer, not a string").
#pragma once

#include <cstdint>
#include <initializer_list>
#include <nlohmann/json.hpp>
#include <optional>
#include <span>
#include <string>
#include <string_view>

namespace bluenoise::service {

struct JsonLimits {
  std::size_t max_bytes = 64 * 1024;
  int max_depth = 32;
};

/// Parses `text` (named `source` in messages). Throws JobError(NotAJob) for anything that is not
/// one well-formed JSON value within the limits: empty, truncated, binary, invalid UTF-8, over
/// max_bytes, nested deeper than max_depth, trailing garbage. Duplicate keys throw
/// JobError(BadJob).
[[nodiscard]] nlohmann::json parse_strict_json(std::string_view text, std::string_view source,
                                               const JsonLimits& limits);

/// A value as quoted in messages: "abc" (JSON-escaped, cut at 80 bytes), 1.5, true, null,
/// "an object", "an array".
[[nodiscard]] std::string describe_value(const nlohmann::json& value);

/// Typed, path-aware access to one JSON object. Every error throws JobError(BadJob) with
/// "<source>: <path>.<key> ..." messages (the constructor too, when `object` is not an object).
class ObjectReader {
 public:
  ObjectReader(const nlohmann::json& object, std::string source, std::string path);

  /// Throws if the object has a key not in `allowed`.
  void allow_only(std::span<const std::string_view> allowed) const;
  void allow_only(std::initializer_list<std::string_view> allowed) const {
    allow_only(std::span<const std::string_view>(allowed.begin(), allowed.size()));
  }
  [[nodiscard]] bool has(std::string_view key) const;

  [[nodiscard]] std::string string(std::string_view key) const;  ///< required
  [[nodiscard]] std::optional<std::string> optional_string(std::string_view key) const;
  /// Required integer in [min, max].
  [[nodiscard]] std::int64_t integer(std::string_view key, std::int64_t min,
                                     std::int64_t max) const;
  [[nodiscard]] std::optional<std::int64_t> optional_integer(std::string_view key, std::int64_t min,
                                                             std::int64_t max) const;
  [[nodiscard]] std::optional<std::uint64_t> optional_uint64(std::string_view key) const;
  [[nodiscard]] std::optional<double> optional_number(std::string_view key, double min,
                                                      double max) const;
  /// Optional number in (0, max]: durations that must be positive.
  [[nodiscard]] std::optional<double> optional_positive_number(std::string_view key,
                                                               double max) const;
  [[nodiscard]] std::optional<bool> optional_bool(std::string_view key) const;
  /// Optional string that must be one of `choices`.
  [[nodiscard]] std::optional<std::string> optional_enum(
      std::string_view key, std::initializer_list<std::string_view> choices) const;
  /// Required / optional nested object.
  [[nodiscard]] ObjectReader object(std::string_view key) const;
  [[nodiscard]] std::optional<ObjectReader> optional_object(std::string_view key) const;
  /// The raw value (for fields with a union type such as subdivision: "auto" | integer).
  [[nodiscard]] const nlohmann::json* find(std::string_view key) const;
  /// Throws a BadJob error about `key` with the given complaint ("must be ...").
  [[noreturn]] void fail(std::string_view key, std::string_view complaint) const;

 private:
  const nlohmann::json& object_;
  std::string source_;
  std::string path_;  ///< "" for the top level, "sampling" for a nested object
};

}  // namespace bluenoise::service
