// SPDX-License-Identifier: MIT
// libFuzzer target for everything that reads untrusted job and configuration bytes: the strict
// JSON parser, parse_job (with the file name the job asks for, so valid-looking inputs reach the
// field checks), apply_config_json and the path / job-id rules.
//
// The contract (strict_json.h, job.h, config.h): bad input is reported as a JobError of kind
// NotAJob or BadJob whose message starts with "<source>: " and is valid UTF-8. Anything else
// escaping (another exception type, a sanitizer report, a stack overflow) is a finding, and so
// is an accepted input that breaks a documented rule.
#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <exception>
#include <optional>
#include <string>
#include <string_view>
#include <typeinfo>

#include "bluenoise/mesh_io.h"
#include "bluenoise/service/config.h"
#include "bluenoise/service/failure.h"
#include "bluenoise/service/job.h"
#include "bluenoise/service/strict_json.h"
#include "fuzz_check.h"

namespace bluenoise::service {
namespace {

using fuzz::finding;
using fuzz::require;
using json = nlohmann::json;

enum class Allowed { NotAJobOrBadJob, BadJobOnly };

/// Runs `call`; returns true when it returned normally, false when it threw an acceptable
/// JobError. Every other outcome is a finding.
template <typename Call>
bool returns_or_rejects(std::string_view what, const std::string& source, Allowed allowed,
                        Call&& call) {
  try {
    call();
    return true;
  } catch (const JobError& e) {
    const std::string_view message = e.what();
    const bool kind_ok = e.kind() == FailureKind::BadJob ||
                         (allowed == Allowed::NotAJobOrBadJob && e.kind() == FailureKind::NotAJob);
    require(kind_ok,
            std::string(what) + ": JobError of kind " + failure_code(e.kind()) + ": " + e.what());
    require(message.starts_with(source + ": ") && message.size() > source.size() + 2,
            std::string(what) + ": message does not name the source '" + source + "': " + e.what());
    require(fuzz::valid_utf8(message), std::string(what) + ": message is not valid UTF-8");
    return false;
  } catch (const std::exception& e) {
    finding(std::string(what) + " threw " + typeid(e).name() + " instead of JobError: " + e.what());
  } catch (...) {
    finding(std::string(what) + " threw a non-std exception");
  }
}

/// A parsed document must serialise (all strings valid UTF-8) and parse back to itself.
void check_round_trip(const json& doc, const JsonLimits& limits) {
  std::string text;
  try {
    text = doc.dump();
  } catch (const std::exception& e) {
    finding(std::string("parse_strict_json accepted a document that does not serialise: ") +
            e.what());
  }
  json again;
  const bool ok =
      returns_or_rejects("parse_strict_json(dump)", "again.json", Allowed::NotAJobOrBadJob, [&] {
        again = parse_strict_json(text, "again.json", {text.size() + 1, limits.max_depth});
      });
  require(ok && again == doc, "parse_strict_json: the dump of an accepted document differs");
}

std::optional<json> fuzz_strict_json(std::string_view bytes, const JsonLimits& limits) {
  json doc;
  const bool ok = returns_or_rejects("parse_strict_json", "fuzz.json", Allowed::NotAJobOrBadJob,
                                     [&] { doc = parse_strict_json(bytes, "fuzz.json", limits); });
  if (!ok) return std::nullopt;
  require(bytes.size() <= limits.max_bytes, "parse_strict_json accepted input over max_bytes");
  check_round_trip(doc, limits);
  return doc;
}

void check_accepted_job(const JobSpec& job, const std::string& expected_id,
                        const JobLimits& limits) {
  require(job.job_id == expected_id, "parse_job accepted a job_id that is not the file name's");
  require(job.target_samples >= 1 && job.target_samples <= limits.max_target_samples,
          "parse_job accepted target_samples out of range");
  require(job.timeout_s > 0.0 && job.timeout_s <= limits.max_timeout_s,
          "parse_job accepted timeout_s out of range");
  require(job.alpha == 0.0 || (job.alpha >= 0.001 && job.alpha <= 10.0),
          "parse_job accepted alpha out of range");
  require(
      !job.subdivision_levels || (*job.subdivision_levels >= 0 && *job.subdivision_levels <= 12),
      "parse_job accepted subdivision out of range");
  require(job.mesh_out.empty() ||
              (job.mesh_out != job.samples_out && output_mesh_format(job.mesh_out).has_value()),
          "parse_job accepted an outputs.mesh that is the samples path or not .ply/.obj/.off");
  require(job.mesh_relax >= 0 && job.mesh_relax <= kMaxRelaxIterations &&
              (job.mesh_relax == 0 || !job.mesh_out.empty()),
          "parse_job accepted outputs.mesh_relax out of range or without outputs.mesh");
  require(!job.mesh_quality || !job.mesh_out.empty(),
          "parse_job accepted outputs.mesh_mode without outputs.mesh");
  std::string suffix = job.samples_out.substr(job.samples_out.size() -
                                              std::min<std::size_t>(4, job.samples_out.size()));
  std::transform(suffix.begin(), suffix.end(), suffix.begin(),
                 [](char c) { return static_cast<char>(c >= 'A' && c <= 'Z' ? c + 32 : c); });
  require(suffix == ".ply", "parse_job accepted outputs.samples not ending in .ply");
  for (const std::string* path : {&job.input_mesh, &job.samples_out, &job.mesh_out}) {
    if (path->empty()) continue;  // outputs.mesh is optional
    const bool ok =
        returns_or_rejects("check_relative_path(accepted)", "fuzz.json", Allowed::BadJobOnly,
                           [&] { check_relative_path(*path, "fuzz.json", "path"); });
    require(ok, "parse_job accepted a path that check_relative_path rejects");
  }
}

/// Returns whether parse_job accepted the bytes under `file_name`.
bool parse_job_as(std::string_view bytes, const std::string& file_name,
                  const std::string& expected_id, const JobLimits& limits) {
  JobSpec job;
  if (!returns_or_rejects("parse_job", file_name, Allowed::NotAJobOrBadJob,
                          [&] { job = parse_job(bytes, file_name, limits); }))
    return false;
  check_accepted_job(job, expected_id, limits);
  return true;
}

/// Once under a fixed name, and once under the name the document's own job_id asks for, so
/// that mutations of valid jobs get past the id check to the field rules. Returns whether a job
/// was accepted.
bool fuzz_parse_job(std::string_view bytes, const std::optional<json>& doc) {
  const JobLimits limits = ServiceConfig{}.job;
  if (parse_job_as(bytes, "fuzz.json", "fuzz", limits)) return true;
  if (!doc || !doc->is_object()) return false;
  const auto id = doc->find("job_id");
  if (id == doc->end() || !id->is_string()) return false;
  const std::optional<std::string> expected =
      job_id_from_file_name(id->get<std::string>() + ".json");
  return expected && parse_job_as(bytes, "inbox/" + *expected + ".json", *expected, limits);
}

bool same_config(const ServiceConfig& a, const ServiceConfig& b) {
  return a.input_root == b.input_root && a.output_root == b.output_root &&
         a.max_concurrent_jobs == b.max_concurrent_jobs && a.threads == b.threads &&
         a.rescan_interval_s == b.rescan_interval_s && a.drain_timeout_s == b.drain_timeout_s &&
         a.max_attempts == b.max_attempts && a.min_free_bytes == b.min_free_bytes &&
         a.log_format == b.log_format && a.log_level == b.log_level &&
         a.heartbeat_interval_s == b.heartbeat_interval_s &&
         a.stale_check_interval_s == b.stale_check_interval_s &&
         a.backoff_initial_s == b.backoff_initial_s && a.backoff_max_s == b.backoff_max_s &&
         a.max_input_bytes == b.max_input_bytes && a.job.json.max_bytes == b.job.json.max_bytes &&
         a.job.json.max_depth == b.job.json.max_depth &&
         a.job.max_target_samples == b.job.max_target_samples &&
         a.job.default_timeout_s == b.job.default_timeout_s &&
         a.job.max_timeout_s == b.job.max_timeout_s && a.metrics_file == b.metrics_file &&
         a.instance_id == b.instance_id;
}

void fuzz_config(std::string_view bytes) {
  const ServiceConfig defaults;
  ServiceConfig config;
  if (!returns_or_rejects("apply_config_json", "config.json", Allowed::NotAJobOrBadJob,
                          [&] { apply_config_json(bytes, "config.json", config); })) {
    require(same_config(config, defaults), "apply_config_json changed the config and then failed");
    return;
  }
  require(config.job.default_timeout_s <= config.job.max_timeout_s,
          "apply_config_json accepted default_timeout_s > max_timeout_s");
  require(!config.input_root.empty() && !config.output_root.empty(),
          "apply_config_json accepted an empty root");
  require(config.job.json.max_depth >= 2 && config.job.json.max_depth <= 1000,
          "apply_config_json accepted job.max_json_depth out of range");
  require(config.max_input_bytes >= 1, "apply_config_json accepted max_input_bytes 0");
}

/// The lexical rules, checked independently of how check_relative_path implements them.
bool breaks_path_rules(std::string_view path) {
  if (path.empty() || path.size() > 4096 || path.front() == '/') return true;
  if (path.find('\0') != std::string_view::npos) return true;
  std::size_t begin = 0;
  while (true) {
    const std::size_t end = std::min(path.find('/', begin), path.size());
    const std::string_view part = path.substr(begin, end - begin);
    if (part.empty() || part == "." || part == "..") return true;
    if (end == path.size()) return false;
    begin = end + 1;
  }
}

void fuzz_name_rules(std::string_view bytes) {
  const bool accepted = returns_or_rejects("check_relative_path", "fuzz.json", Allowed::BadJobOnly,
                                           [&] { check_relative_path(bytes, "fuzz.json", "f"); });
  require(accepted == !breaks_path_rules(bytes),
          "check_relative_path disagrees with docs/design.md §5");
  if (const std::optional<std::string> id = job_id_from_file_name(bytes)) {
    require(!id->empty() && id->size() <= 128 && *id + ".json" == bytes,
            "job_id_from_file_name returned an id that does not name the file");
    require(!breaks_path_rules(*id), "job_id_from_file_name accepted an id that is not a name");
  }
}

}  // namespace
}  // namespace bluenoise::service

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace bluenoise::service;
  const std::string_view bytes(reinterpret_cast<const char*>(data), size);
  const JobLimits job_limits = ServiceConfig{}.job;
  const std::optional<nlohmann::json> doc = fuzz_strict_json(bytes, job_limits.json);
  // The deepest nesting a configuration may allow (job.max_json_depth <= 1000).
  (void)fuzz_strict_json(bytes, JsonLimits{job_limits.json.max_bytes, 1000});
  bluenoise::fuzz::note(fuzz_parse_job(bytes, doc));
  fuzz_config(bytes);
  fuzz_name_rules(bytes);
  return 0;
}
