// SPDX-License-Identifier: MIT
// Job files, schema_version 1 (docs/design.md §5). config/job.schema.json says the same in JSON
// Schema; tests/test_job.cpp runs both over one table of good and bad jobs.
#include "bluenoise/service/job.h"

#include <algorithm>
#include <cctype>
#include <limits>

#include "bluenoise/mesh_io.h"
#include "bluenoise/service/failure.h"

namespace bluenoise::service {
namespace {

using json = nlohmann::json;

constexpr std::size_t kMaxPathBytes = 4096;
constexpr std::size_t kMaxNameBytes = 255;  ///< NAME_MAX on Linux file systems
constexpr std::size_t kMaxJobIdLength = 128;
constexpr int kMaxSubdivisionLevels = 12;

/// A string as quoted in messages: JSON-escaped without the quotes, cut at 200 bytes, always
/// valid UTF-8 (file names from the spool need not be).
std::string shown(std::string_view text) {
  std::string escaped =
      json(std::string(text)).dump(-1, ' ', /*ensure_ascii=*/true, json::error_handler_t::replace);
  escaped = escaped.substr(1, escaped.size() - 2);
  if (escaped.size() > 200) escaped = escaped.substr(0, 200) + "...";
  return escaped;
}

bool job_id_char(char c) {
  return std::isalnum(static_cast<unsigned char>(c)) != 0 || c == '.' || c == '_' || c == '-';
}

bool ends_with_ply(std::string_view path) {
  if (path.size() < 4) return false;
  std::string suffix(path.substr(path.size() - 4));
  std::transform(suffix.begin(), suffix.end(), suffix.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return suffix == ".ply";
}

/// An output name component over NAME_MAX can never be created: refused before any work (bad
/// job), not retried for ever.
void check_output_name_lengths(std::string_view path, std::string_view source,
                               std::string_view field) {
  std::size_t begin = 0;
  while (begin <= path.size()) {
    const std::size_t end = std::min(path.find('/', begin), path.size());
    const std::string_view component = path.substr(begin, end - begin);
    if (component.size() > kMaxNameBytes)
      throw JobError(FailureKind::BadJob,
                     std::string(source) + ": " + std::string(field) + " has a component of " +
                         std::to_string(component.size()) + " bytes, over the " +
                         std::to_string(kMaxNameBytes) + "-byte limit of a file name");
    begin = end + 1;
  }
}

}  // namespace

std::optional<std::string> job_id_from_file_name(std::string_view file_name) {
  constexpr std::string_view kSuffix = ".json";
  if (!file_name.ends_with(kSuffix)) return std::nullopt;
  const std::string_view id = file_name.substr(0, file_name.size() - kSuffix.size());
  if (id.empty() || id.size() > kMaxJobIdLength) return std::nullopt;
  // First character alphanumeric: no dot-files (producers' temp files), no "-flag" look-alikes.
  if (std::isalnum(static_cast<unsigned char>(id.front())) == 0) return std::nullopt;
  if (!std::all_of(id.begin(), id.end(), job_id_char)) return std::nullopt;
  return std::string(id);
}

void check_relative_path(std::string_view path, std::string_view source, std::string_view field) {
  const auto fail = [&](const std::string& complaint) {
    throw JobError(FailureKind::BadJob,
                   std::string(source) + ": " + std::string(field) + " " + complaint);
  };
  if (path.empty()) fail("must not be empty");
  if (path.size() > kMaxPathBytes) {
    fail("must be at most " + std::to_string(kMaxPathBytes) + " bytes, not " +
         std::to_string(path.size()));
  }
  if (path.find('\0') != std::string_view::npos) fail("must not contain a NUL character");
  if (path.front() == '/')
    fail("must be a relative path (inside the configured root), not '" + shown(path) + "'");
  std::size_t begin = 0;
  while (true) {
    const std::size_t end = std::min(path.find('/', begin), path.size());
    const std::string_view component = path.substr(begin, end - begin);
    if (component.empty())
      fail("must not have empty components ('//' or a trailing '/'): '" + shown(path) + "'");
    if (component == "." || component == "..")
      fail("must not have '.' or '..' components: '" + shown(path) + "'");
    if (end == path.size()) break;
    begin = end + 1;
  }
}

namespace {

/// The version first, so that a newer job gets "unsupported version", not "unknown key"; then
/// the top-level keys.
void check_version_and_keys(const ObjectReader& top) {
  const json* version = top.find("schema_version");
  if (version == nullptr) top.fail("schema_version", "is required");
  if (!version->is_number_integer() || *version != 1) {
    top.fail("schema_version",
             "must be 1 (the only version this service reads), not " + describe_value(*version));
  }
  top.allow_only({"schema_version", "job_id", "input", "sampling", "outputs", "limits"});
}

/// The job_id, which must be the file name's: the spool names results and work directories by
/// it. A path is allowed for callers such as run-one: only its last component counts.
std::string read_job_id(const ObjectReader& top, std::string_view file_name,
                        const std::string& source) {
  std::string job_id = top.string("job_id");
  const std::string_view base_name = file_name.substr(file_name.rfind('/') + 1);
  const std::optional<std::string> expected = job_id_from_file_name(base_name);
  if (!expected) {
    throw JobError(FailureKind::BadJob,
                   source + ": the file name '" + shown(base_name) +
                       "' cannot name a job (expected <job_id>.json, the id matching "
                       "[A-Za-z0-9][A-Za-z0-9._-]{0,127})");
  }
  if (job_id != *expected) {
    throw JobError(FailureKind::BadJob, source + ": job_id '" + shown(job_id) +
                                            "' does not match the file name '" + shown(base_name) +
                                            "'");
  }
  return job_id;
}

/// The "input" object: the mesh's path.
void read_input(const ObjectReader& top, const std::string& source, JobSpec& job) {
  const ObjectReader input = top.object("input");
  input.allow_only({"mesh"});
  job.input_mesh = input.string("mesh");
  check_relative_path(job.input_mesh, source, "input.mesh");
}

/// sampling.subdivision, when given: "auto" (nullopt) or a number of levels.
void read_subdivision(const ObjectReader& sampling, JobSpec& job) {
  const json* subdivision = sampling.find("subdivision");
  if (subdivision == nullptr) return;
  if (subdivision->is_string() && subdivision->get_ref<const std::string&>() == "auto") {
    job.subdivision_levels = std::nullopt;
  } else if (subdivision->is_number_integer() && *subdivision >= 0 &&
             *subdivision <= kMaxSubdivisionLevels) {
    job.subdivision_levels = subdivision->get<int>();
  } else {
    sampling.fail("subdivision", "must be \"auto\" or an integer in [0, " +
                                     std::to_string(kMaxSubdivisionLevels) + "], not " +
                                     describe_value(*subdivision));
  }
}

/// The "sampling" object: the count, seed and options of the sampler.
void read_sampling(const ObjectReader& top, const JobLimits& limits, JobSpec& job) {
  const ObjectReader sampling = top.object("sampling");
  sampling.allow_only(
      {"target_samples", "seed", "count", "features", "geodesic", "subdivision", "alpha"});
  const auto max_n = static_cast<std::int64_t>(
      std::min<std::size_t>(limits.max_target_samples,
                            static_cast<std::size_t>(std::numeric_limits<std::int64_t>::max())));
  job.target_samples = static_cast<std::size_t>(sampling.integer("target_samples", 1, max_n));
  job.seed = sampling.optional_uint64("seed").value_or(0);
  job.exact = sampling.optional_enum("count", {"approximate", "exact"}).value_or("") == "exact";
  job.features = sampling.optional_bool("features").value_or(true);
  job.geodesic =
      sampling.optional_enum("geodesic", {"fmm", "dijkstra"}).value_or("fmm") == "dijkstra"
          ? Geodesic::Dijkstra
          : Geodesic::Fmm;
  read_subdivision(sampling, job);
  job.alpha = sampling.optional_number("alpha", 0.001, 10.0).value_or(0.0);
}

/// Throws about the first problem output_problem finds in the job's outputs.
void check_outputs(const ObjectReader& outputs, const JobSpec& job) {
  switch (output_problem(job)) {
    case OutputProblem::None:
      return;
    case OutputProblem::MeshFormat:
      outputs.fail("mesh", "must end in \".ply\", \".obj\" or \".off\", not " +
                               describe_value(json(job.mesh_out)));
    case OutputProblem::MeshIsSamples:
      outputs.fail("mesh", "must differ from outputs.samples");
    case OutputProblem::RelaxWithoutMesh:
      outputs.fail("mesh_relax", "shapes the remesh: it needs outputs.mesh");
    case OutputProblem::ModeWithoutMesh:
      outputs.fail("mesh_mode", "shapes the remesh: it needs outputs.mesh");
  }
}

/// The "outputs" object: the samples' path, the optional remesh and the file format.
void read_outputs(const ObjectReader& top, const std::string& source, JobSpec& job) {
  const ObjectReader outputs = top.object("outputs");
  outputs.allow_only({"samples", "mesh", "mesh_relax", "mesh_mode", "ascii"});
  job.samples_out = outputs.string("samples");
  check_relative_path(job.samples_out, source, "outputs.samples");
  check_output_name_lengths(job.samples_out, source, "outputs.samples");
  if (!ends_with_ply(job.samples_out))
    outputs.fail("samples", "must end in \".ply\" (samples are written as PLY), not " +
                                describe_value(json(job.samples_out)));
  job.mesh_out = outputs.optional_string("mesh").value_or("");
  if (outputs.has("mesh")) {
    check_relative_path(job.mesh_out, source, "outputs.mesh");
    check_output_name_lengths(job.mesh_out, source, "outputs.mesh");
    check_outputs(outputs, job);  // the mesh path is judged before mesh_relax is read
  }
  job.mesh_relax =
      static_cast<int>(outputs.optional_integer("mesh_relax", 0, kMaxRelaxIterations).value_or(0));
  job.mesh_quality =
      outputs.optional_enum("mesh_mode", {"exact", "quality"}).value_or("exact") == "quality";
  check_outputs(outputs, job);
  job.ascii = outputs.optional_bool("ascii").value_or(false);
}

/// The "limits" object, when given: the timeout (else the configured default).
void read_limits(const ObjectReader& top, const JobLimits& limits, JobSpec& job) {
  job.timeout_s = limits.default_timeout_s;
  if (const std::optional<ObjectReader> job_limits = top.optional_object("limits")) {
    job_limits->allow_only({"timeout_s"});
    job.timeout_s = job_limits->optional_positive_number("timeout_s", limits.max_timeout_s)
                        .value_or(limits.default_timeout_s);
  }
}

}  // namespace

JobSpec parse_job(std::string_view bytes, std::string_view file_name, const JobLimits& limits) {
  const std::string source(file_name);
  const json doc = parse_strict_json(bytes, source, limits.json);
  // Valid JSON that is not an object (an array, a number, a string) is not a job at all: it goes
  // to rejected/ like binary or truncated files, not to failed/ like a job with a wrong field.
  if (!doc.is_object()) {
    throw JobError(FailureKind::NotAJob,
                   source + ": must be a JSON object (a job), not " + describe_value(doc));
  }
  const ObjectReader top(doc, source, "");
  check_version_and_keys(top);
  JobSpec job;
  job.job_id = read_job_id(top, file_name, source);
  read_input(top, source, job);
  read_sampling(top, limits, job);
  read_outputs(top, source, job);
  read_limits(top, limits, job);
  return job;
}

}  // namespace bluenoise::service
