// SPDX-License-Identifier: MIT
// A job file (docs/design.md §5, schema_version 1): parsing, validation and the path rules. The
// schema is config/job.schema.json; this code and that file must agree (tests check both on the
// same table of good and bad jobs).
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>

#include "bluenoise/pipeline.h"
#include "bluenoise/service/pipeline_options.h"
#include "bluenoise/service/strict_json.h"

namespace bluenoise::service {

struct JobLimits {
  JsonLimits json;                              ///< job file size and nesting
  std::size_t max_target_samples = 10'000'000;  ///< sampling.target_samples upper bound
  double default_timeout_s = 600.0;             ///< when limits.timeout_s is absent
  double max_timeout_s = 86'400.0;
};

/// A job: its sampling request (the "sampling" fields and the outputs, samples_out and mesh_out
/// relative to output_root), and what only a job has.
struct JobSpec : SamplingRequest {
  std::string job_id;
  std::string input_mesh;  ///< relative to input_root, already checked by check_relative_path
  bool ascii = false;      ///< outputs.ascii: ASCII PLY
  double timeout_s = 600.0;
};

/// The job id a file name stands for: "part-42.json" -> "part-42". Returns nullopt for names that
/// cannot be jobs (no ".json" suffix, leading dot, characters outside [A-Za-z0-9._-], longer
/// than 128 characters before the suffix).
[[nodiscard]] std::optional<std::string> job_id_from_file_name(std::string_view file_name);

/// Parses and validates one job file. `file_name` is the name in the spool (the id must match
/// it). Throws JobError: NotAJob for a file that is not a JSON object within the limits, BadJob
/// for everything else (unknown keys, wrong types, missing fields, N out of range, id/name
/// mismatch, bad paths, an outputs.mesh that is not .ply/.obj/.off or is the samples path).
[[nodiscard]] JobSpec parse_job(std::string_view bytes, std::string_view file_name,
                                const JobLimits& limits);

/// Lexical path rule for job paths: non-empty, relative, no "." or ".." component, no empty
/// component, no NUL, at most 4096 bytes. Throws JobError(BadJob) naming `field`.
void check_relative_path(std::string_view path, std::string_view source, std::string_view field);

}  // namespace bluenoise::service
