// SPDX-License-Identifier: MIT
// Job files (service/src/job.cpp), the strict JSON reader under them (strict_json.cpp), the
// failure table (failure.cpp), and config/job.schema.json: one table of bad and good jobs goes
// through both the parser and the schema, and the two must agree except where listed.
#include <gtest/gtest.h>

#include <atomic>
#include <filesystem>
#include <fstream>
#include <limits>
#include <stdexcept>
#include <string>
#include <vector>

#include "bluenoise/service/failure.h"
#include "bluenoise/service/job.h"
#include "bluenoise/service/pipeline_options.h"
#include "bluenoise/service/strict_json.h"
#include "cli_runner.h"
#include "test_support.h"

namespace bluenoise::service {
namespace {

using json = nlohmann::json;
namespace fs = std::filesystem;

const char* const kBaseJob = R"({
  "schema_version": 1,
  "job_id": "job-1",
  "input": { "mesh": "meshes/part.off" },
  "sampling": { "target_samples": 1000 },
  "outputs": { "samples": "out/samples.ply" }
})";

json base_job() { return json::parse(kBaseJob); }

/// The base job with the value at a JSON pointer replaced (or added).
std::string job_with(const std::string& pointer, json value) {
  json job = base_job();
  job[json::json_pointer(pointer)] = std::move(value);
  return job.dump();
}

/// The base job without the value at a JSON pointer.
std::string job_without(const std::string& pointer) {
  json job = base_job();
  const json::json_pointer p(pointer);
  job[p.parent_pointer()].erase(p.back());
  return job.dump();
}

/// The compact base job with one piece of its text replaced (for what json cannot build:
/// invalid UTF-8, duplicate keys, 1e3).
std::string job_text_with(const std::string& from, const std::string& to) {
  std::string text = base_job().dump();
  const auto at = text.find(from);
  if (at == std::string::npos) throw std::logic_error("'" + from + "' not in " + text);
  return text.replace(at, from.size(), to);
}

struct BadCase {
  std::string name;
  std::string bytes;
  FailureKind kind;
  std::string message;  ///< expected part of what()
  std::string file_name = "job-1.json";
  /// Why config/job.schema.json accepts this although parse_job must not (a rule JSON Schema
  /// cannot express); nullptr when the schema must reject it too.
  const char* schema_accepts_because = nullptr;
};

constexpr const char* kIdNameRule = "job_id must equal the file name (not expressible in a schema)";
constexpr const char* kIntegerRule =
    "integers must be written without fraction or exponent (JSON Schema's integer accepts 1.0)";
constexpr const char* kDuplicateRule = "duplicate keys (Python's json keeps the last one)";
constexpr const char* kFileSizeRule = "the job file size limit (a schema sees values, not bytes)";
constexpr const char* kSurrogateRule = "lone UTF-16 surrogate escapes (Python's json accepts them)";
constexpr const char* kDistinctOutputsRule =
    "outputs.mesh differs from outputs.samples (a comparison between two values)";

std::vector<BadCase> bad_cases() {
  const FailureKind N = FailureKind::NotAJob;
  const FailureKind B = FailureKind::BadJob;
  std::vector<BadCase> cases = {
      // Not a job at all -> rejected/.
      {"empty", "", N, "job-1.json: is empty"},
      {"whitespace only", " \n\t\r\n  ", N, "is empty"},
      {"truncated", std::string(kBaseJob).substr(0, 60), N, "not valid JSON"},
      {"truncated in a string", R"({"schema_version": 1, "job_id": "jo)", N, "not valid JSON"},
      {"binary",
       std::string("\x7f"
                   "ELF\x02\x01\x01\x00\x00\x00\x00\x00\x00\x00\x00\x00",
                   16),
       N, "not valid JSON"},
      {"invalid UTF-8 in a string", job_text_with("meshes/part.off", "meshes/p\xff\xfe.off"), N,
       "invalid string"},
      {"overlong UTF-8 in a string", job_text_with("meshes/part.off", "meshes/\xc0\xaf.off"), N,
       "not valid JSON"},
      {"lone surrogate escape", job_text_with("meshes/part.off", "meshes/\\ud800.off"), N,
       "surrogate", "job-1.json", kSurrogateRule},
      {"600 KB of [", std::string(600 * 1024, '['), N, "over the limit of 65536 bytes"},
      {"objects nested 1000 deep",
       [] {
         std::string text;
         for (int i = 0; i < 1000; ++i) text += "{\"a\":";
         text += "1";
         for (int i = 0; i < 1000; ++i) text += "}";
         return text;
       }(),
       N, "nested deeper than 32 levels"},
      {"array at the top level", "[" + std::string(kBaseJob) + "]", N, "must be a JSON object"},
      {"number at the top level", "42", N, "must be a JSON object (a job), not 42"},
      {"string at the top level", "\"job-1\"", N, "must be a JSON object"},
      {"null at the top level", "null", N, "must be a JSON object"},
      {"trailing garbage", std::string(kBaseJob) + " x", N, "not valid JSON"},
      {"two documents", std::string(kBaseJob) + std::string(kBaseJob), N, "not valid JSON"},
      {"a comment", "/* job */" + std::string(kBaseJob), N, "not valid JSON"},
      {"NaN", job_text_with("1000", "NaN"), N, "not valid JSON"},
      {"single quotes", job_text_with("\"job-1\"", "'job-1'"), N, "not valid JSON"},
      {"oversize (whitespace padded)", std::string(kBaseJob) + std::string(70'000, ' '), N,
       "bytes is over the limit of 65536 bytes", "job-1.json", kFileSizeRule},
      {"duplicate key and truncated",
       job_text_with("\"job_id\"", "\"job_id\":\"x\",\"job_id\"").substr(0, 80), N,
       "not valid JSON"},

      // Duplicate keys -> failed/.
      {"duplicate key at the top level",
       job_text_with("\"schema_version\":1", "\"schema_version\":1,\"schema_version\":1"), B,
       "duplicate key 'schema_version' at the top level", "job-1.json", kDuplicateRule},
      {"duplicate key in sampling",
       job_text_with("\"target_samples\":1000", "\"target_samples\":5,\"target_samples\":1000"), B,
       "duplicate key 'target_samples' in sampling", "job-1.json", kDuplicateRule},
      {"duplicate object", job_text_with("\"input\":", "\"input\":{\"mesh\":\"x.off\"},\"input\":"),
       B, "duplicate key 'input' at the top level", "job-1.json", kDuplicateRule},

      // schema_version.
      {"schema_version missing", job_without("/schema_version"), B, "schema_version is required"},
      {"schema_version 2", job_with("/schema_version", 2), B, "schema_version must be 1"},
      {"schema_version 0", job_with("/schema_version", 0), B, "schema_version must be 1"},
      {"schema_version string", job_with("/schema_version", "1"), B,
       "schema_version must be 1 (the only version this service reads), not \"1\""},
      {"schema_version 1.0", job_with("/schema_version", 1.0), B, "not 1.0", "job-1.json",
       kIntegerRule},
      {"schema_version true", job_with("/schema_version", true), B, "not true"},
      {"schema_version null", job_with("/schema_version", nullptr), B, "not null"},

      // job_id.
      {"job_id missing", job_without("/job_id"), B, "job_id is required"},
      {"job_id number", job_with("/job_id", 1), B, "job_id must be a string, not 1"},
      {"job_id null", job_with("/job_id", nullptr), B, "job_id must be a string"},
      {"job_id array", job_with("/job_id", json::array({"job-1"})), B, "not an array"},
      {"job_id does not match the file name", job_with("/job_id", "job-2"), B,
       "job-1.json: job_id 'job-2' does not match the file name 'job-1.json'", "job-1.json",
       kIdNameRule},
      {"job_id of another case", job_with("/job_id", "Job-1"), B, "does not match", "job-1.json",
       kIdNameRule},
      {"job_id with a space", job_with("/job_id", "job 1"), B, "does not match"},
      {"file name that cannot be a job", job_with("/job_id", "hidden"), B, "cannot name a job",
       ".hidden.json", kIdNameRule},

      // input.
      {"input missing", job_without("/input"), B, "input is required"},
      {"input string", job_with("/input", "meshes/part.off"), B,
       "input must be an object, not \"meshes/part.off\""},
      {"input array", job_with("/input", json::array()), B, "input must be an object"},
      {"input.mesh missing", job_without("/input/mesh"), B, "input.mesh is required"},
      {"input.mesh number", job_with("/input/mesh", 1), B, "input.mesh must be a string, not 1"},
      {"input.mesh true", job_with("/input/mesh", true), B, "input.mesh must be a string"},
      {"input.mesh null", job_with("/input/mesh", nullptr), B, "input.mesh must be a string"},
      {"input unknown key", job_with("/input/format", "off"), B,
       "unknown key 'format' in input (allowed: mesh)"},

      // Paths.
      {"input.mesh ..", job_with("/input/mesh", "../secret.off"), B,
       "input.mesh must not have '.' or '..' components"},
      {"input.mesh inner ..", job_with("/input/mesh", "meshes/../../x.off"), B,
       "must not have '.' or '..'"},
      {"input.mesh trailing ..", job_with("/input/mesh", "meshes/.."), B, "'..'"},
      {"input.mesh .", job_with("/input/mesh", "./part.off"), B, "must not have '.' or '..'"},
      {"input.mesh inner .", job_with("/input/mesh", "meshes/./part.off"), B, "'.'"},
      {"input.mesh absolute", job_with("/input/mesh", "/etc/passwd"), B,
       "input.mesh must be a relative path"},
      {"input.mesh empty", job_with("/input/mesh", ""), B, "input.mesh must not be empty"},
      {"input.mesh //", job_with("/input/mesh", "meshes//part.off"), B, "empty components"},
      {"input.mesh trailing /", job_with("/input/mesh", "meshes/"), B, "empty components"},
      {"input.mesh NUL", job_with("/input/mesh", std::string("part\0.off", 9)), B,
       "input.mesh must not contain a NUL"},
      {"input.mesh 4097 bytes", job_with("/input/mesh", std::string(4097, 'a')), B,
       "input.mesh must be at most 4096 bytes, not 4097"},
      {"outputs.samples ..", job_with("/outputs/samples", "../samples.ply"), B,
       "outputs.samples must not have '.' or '..'"},
      {"outputs.samples absolute", job_with("/outputs/samples", "/tmp/samples.ply"), B,
       "outputs.samples must be a relative path"},
      {"outputs.samples empty", job_with("/outputs/samples", ""), B,
       "outputs.samples must not be empty"},

      // sampling.
      {"sampling missing", job_without("/sampling"), B, "sampling is required"},
      {"sampling number", job_with("/sampling", 1000), B, "sampling must be an object, not 1000"},
      {"sampling array", job_with("/sampling", json::array()), B, "sampling must be an object"},
      {"sampling unknown key", job_with("/sampling/foo", 1), B,
       "unknown key 'foo' in sampling (allowed: target_samples, seed, count, features, geodesic, "
       "subdivision, alpha)"},
      {"target_samples missing", job_without("/sampling/target_samples"), B,
       "sampling.target_samples is required"},
      {"target_samples string", job_with("/sampling/target_samples", "1000"), B,
       "job-1.json: sampling.target_samples must be an integer in [1, 10000000], not \"1000\""},
      {"target_samples abc", job_with("/sampling/target_samples", "abc"), B, "not \"abc\""},
      {"target_samples 1.5", job_with("/sampling/target_samples", 1.5), B, "not 1.5"},
      {"target_samples 1000.0", job_with("/sampling/target_samples", 1000.0), B, "not 1000.0",
       "job-1.json", kIntegerRule},
      {"target_samples 1e3", job_text_with("1000", "1e3"), B, "must be an integer", "job-1.json",
       kIntegerRule},
      {"target_samples true", job_with("/sampling/target_samples", true), B, "not true"},
      {"target_samples null", job_with("/sampling/target_samples", nullptr), B, "not null"},
      {"target_samples object", job_with("/sampling/target_samples", json::object()), B,
       "not an object"},
      {"target_samples 0", job_with("/sampling/target_samples", 0), B,
       "must be an integer in [1, 10000000], not 0"},
      {"target_samples -1", job_with("/sampling/target_samples", -1), B, "not -1"},
      {"target_samples over the max", job_with("/sampling/target_samples", 10'000'001), B,
       "not 10000001"},
      {"target_samples 2^64", job_text_with("1000", "18446744073709551616"), B,
       "must be an integer"},
      {"seed -1", job_with("/sampling/seed", -1), B,
       "sampling.seed must be an integer in [0, 18446744073709551615], not -1"},
      {"seed string", job_with("/sampling/seed", "7"), B, "sampling.seed must be an integer"},
      {"seed 1.5", job_with("/sampling/seed", 1.5), B, "sampling.seed must be an integer"},
      {"seed true", job_with("/sampling/seed", true), B, "sampling.seed must be an integer"},
      {"seed 2^64", job_with("/sampling/seed", json::parse("18446744073709551616")), B,
       "sampling.seed must be an integer"},
      {"count Exact", job_with("/sampling/count", "Exact"), B,
       "sampling.count must be \"approximate\" or \"exact\", not \"Exact\""},
      {"count number", job_with("/sampling/count", 1), B, "sampling.count must be"},
      {"count true", job_with("/sampling/count", true), B, "sampling.count must be"},
      {"features string", job_with("/sampling/features", "true"), B,
       "sampling.features must be true or false, not \"true\""},
      {"features 1", job_with("/sampling/features", 1), B, "sampling.features must be true or"},
      {"features null", job_with("/sampling/features", nullptr), B, "sampling.features must be"},
      {"geodesic unknown", job_with("/sampling/geodesic", "heat"), B,
       "sampling.geodesic must be \"fmm\" or \"dijkstra\", not \"heat\""},
      {"geodesic FMM", job_with("/sampling/geodesic", "FMM"), B, "sampling.geodesic must be"},
      {"geodesic 0", job_with("/sampling/geodesic", 0), B, "sampling.geodesic must be"},
      {"subdivision string integer", job_with("/sampling/subdivision", "1"), B,
       "sampling.subdivision must be \"auto\" or an integer in [0, 12], not \"1\""},
      {"subdivision Auto", job_with("/sampling/subdivision", "Auto"), B, "not \"Auto\""},
      {"subdivision -1", job_with("/sampling/subdivision", -1), B, "not -1"},
      {"subdivision 13", job_with("/sampling/subdivision", 13), B, "not 13"},
      {"subdivision 1.5", job_with("/sampling/subdivision", 1.5), B, "not 1.5"},
      {"subdivision true", job_with("/sampling/subdivision", true), B, "not true"},
      {"subdivision null", job_with("/sampling/subdivision", nullptr), B, "not null"},
      {"alpha string", job_with("/sampling/alpha", "0.77"), B,
       "sampling.alpha must be a number in [0.001, 10], not \"0.77\""},
      {"alpha 0", job_with("/sampling/alpha", 0), B, "sampling.alpha must be a number"},
      {"alpha below the min", job_with("/sampling/alpha", 0.0009), B, "not 0.0009"},
      {"alpha over the max", job_with("/sampling/alpha", 10.5), B, "not 10.5"},
      {"alpha true", job_with("/sampling/alpha", true), B, "sampling.alpha must be a number"},

      // outputs.
      {"outputs missing", job_without("/outputs"), B, "outputs is required"},
      {"outputs string", job_with("/outputs", "out/samples.ply"), B, "outputs must be an object"},
      {"outputs.samples missing", job_without("/outputs/samples"), B,
       "outputs.samples is required"},
      {"outputs.samples number", job_with("/outputs/samples", 1), B,
       "outputs.samples must be a string, not 1"},
      {"outputs.samples null", job_with("/outputs/samples", nullptr), B,
       "outputs.samples must be a string"},
      {"outputs.samples not .ply", job_with("/outputs/samples", "out/samples.txt"), B,
       "outputs.samples must end in \".ply\""},
      {"outputs.samples .ply.gz", job_with("/outputs/samples", "out/samples.ply.gz"), B,
       "must end in \".ply\""},
      {"outputs.samples no dot", job_with("/outputs/samples", "out/ply"), B, "must end in"},
      {"outputs.ascii string", job_with("/outputs/ascii", "yes"), B,
       "outputs.ascii must be true or false, not \"yes\""},
      {"outputs.ascii 1", job_with("/outputs/ascii", 1), B, "outputs.ascii must be true or false"},
      {"outputs unknown key", job_with("/outputs/report", "out/report.json"), B,
       "unknown key 'report' in outputs (allowed: samples, mesh, mesh_relax, mesh_mode, ascii)"},
      {"outputs.mesh_mode without mesh", job_with("/outputs/mesh_mode", "quality"), B,
       "outputs.mesh_mode shapes the remesh: it needs outputs.mesh"},
      {"outputs.mesh_mode unknown",
       job_with("/outputs",
                {{"samples", "out/s.ply"}, {"mesh", "out/r.ply"}, {"mesh_mode", "pretty"}}),
       B, "outputs.mesh_mode must be"},
      {"outputs.mesh_mode number",
       job_with("/outputs", {{"samples", "out/s.ply"}, {"mesh", "out/r.ply"}, {"mesh_mode", 1}}), B,
       "outputs.mesh_mode must be"},
      {"outputs.mesh_relax without mesh", job_with("/outputs/mesh_relax", 5), B,
       "outputs.mesh_relax shapes the remesh: it needs outputs.mesh"},
      {"outputs.mesh_relax 101",
       job_with("/outputs", {{"samples", "out/s.ply"}, {"mesh", "out/r.ply"}, {"mesh_relax", 101}}),
       B, "outputs.mesh_relax must be"},
      {"outputs.mesh_relax -1",
       job_with("/outputs", {{"samples", "out/s.ply"}, {"mesh", "out/r.ply"}, {"mesh_relax", -1}}),
       B, "outputs.mesh_relax must be"},
      {"outputs.mesh_relax string",
       job_with("/outputs", {{"samples", "out/s.ply"}, {"mesh", "out/r.ply"}, {"mesh_relax", "5"}}),
       B, "outputs.mesh_relax must be"},
      {"outputs.mesh .stl", job_with("/outputs/mesh", "out/remesh.stl"), B,
       "outputs.mesh must end in \".ply\", \".obj\" or \".off\", not \"out/remesh.stl\""},
      {"outputs.mesh no extension", job_with("/outputs/mesh", "out/remesh"), B,
       "outputs.mesh must end in"},
      {"outputs.mesh same as samples", job_with("/outputs/mesh", "out/samples.ply"), B,
       "outputs.mesh must differ from outputs.samples", "job-1.json", kDistinctOutputsRule},
      {"outputs.mesh ..", job_with("/outputs/mesh", "../remesh.ply"), B,
       "outputs.mesh must not have '.' or '..'"},
      {"outputs.mesh number", job_with("/outputs/mesh", 3), B, "outputs.mesh must be a string"},

      // limits.
      {"limits number", job_with("/limits", 600), B, "limits must be an object, not 600"},
      {"limits array", job_with("/limits", json::array()), B, "limits must be an object"},
      {"limits unknown key", job_with("/limits/memory_mb", 100), B,
       "unknown key 'memory_mb' in limits (allowed: timeout_s)"},
      {"timeout_s 0", job_with("/limits/timeout_s", 0), B,
       "limits.timeout_s must be a number in (0, 86400], not 0"},
      {"timeout_s negative", job_with("/limits/timeout_s", -1.5), B, "not -1.5"},
      {"timeout_s over the max", job_with("/limits/timeout_s", 86'401), B, "not 86401"},
      {"timeout_s string", job_with("/limits/timeout_s", "600"), B, "not \"600\""},
      {"timeout_s true", job_with("/limits/timeout_s", true), B, "limits.timeout_s must be"},

      // Unknown keys at the top level.
      {"unknown key at the top level", job_with("/extra", 1), B,
       "job-1.json: unknown key 'extra' at the top level (allowed: schema_version, job_id, input, "
       "sampling, outputs, limits)"},
      {"$schema in a job", job_with("/$schema", "job.schema.json"), B, "unknown key '$schema'"},
  };
  return cases;
}

struct GoodCase {
  std::string name;
  std::string bytes;
  std::string file_name = "job-1.json";
};

const char* const kFullJob = R"({
  "schema_version": 1,
  "job_id": "part-42",
  "input": { "mesh": "parts/part-42.off" },
  "sampling": { "target_samples": 2500, "seed": 18446744073709551615, "count": "exact",
                "features": false, "geodesic": "dijkstra", "subdivision": 3, "alpha": 0.5 },
  "outputs": { "samples": "part-42/samples.PLY", "ascii": true },
  "limits": { "timeout_s": 30.5 }
})";

std::vector<GoodCase> good_cases() {
  return {
      {"only required fields", kBaseJob},
      {"every optional field", kFullJob, "part-42.json"},
      {"seed 0", job_with("/sampling/seed", 0)},
      {"count approximate", job_with("/sampling/count", "approximate")},
      {"count exact", job_with("/sampling/count", "exact")},
      {"features true", job_with("/sampling/features", true)},
      {"geodesic fmm", job_with("/sampling/geodesic", "fmm")},
      {"subdivision auto", job_with("/sampling/subdivision", "auto")},
      {"subdivision 0", job_with("/sampling/subdivision", 0)},
      {"subdivision 12", job_with("/sampling/subdivision", 12)},
      {"alpha min", job_with("/sampling/alpha", 0.001)},
      {"alpha max", job_with("/sampling/alpha", 10)},
      {"target_samples 1", job_with("/sampling/target_samples", 1)},
      {"target_samples max", job_with("/sampling/target_samples", 10'000'000)},
      {"timeout_s integer", job_with("/limits/timeout_s", 600)},
      {"timeout_s max", job_with("/limits/timeout_s", 86'400)},
      {"timeout_s tiny", job_with("/limits/timeout_s", 0.001)},
      {"empty limits", job_with("/limits", json::object())},
      {"ascii false", job_with("/outputs/ascii", false)},
      {"samples .PLY", job_with("/outputs/samples", "OUT.PLY")},
      {"dots inside names", job_with("/input/mesh", "a..b/.hidden/c.d.off")},
      {"unicode path", job_with("/input/mesh", "меши/деталь №1.off")},
      {"path of 4096 bytes", job_with("/input/mesh", std::string(4096, 'a'))},
      {"pretty-printed with CRLF", "\r\n" + base_job().dump(4) + "\r\n"},
      {"id with dots and underscores", job_with("/job_id", "A.b_c-9"), "A.b_c-9.json"},
      {"id of 128 characters", job_with("/job_id", std::string(128, 'x')),
       std::string(128, 'x') + ".json"},
  };
}

std::string read_text(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

// ---------------------------------------------------------------------------------------------

TEST(Failure, TableGivesCodeExitRetryAndDisposition) {
  struct Row {
    FailureKind kind;
    const char* code;
    int exit;
    bool retry;
    Disposition where;
  };
  const Row rows[] = {
      {FailureKind::NotAJob, "not_a_job", 65, false, Disposition::Rejected},
      {FailureKind::DuplicateJob, "duplicate_job", 65, false, Disposition::Rejected},
      {FailureKind::BadJob, "bad_job", 65, false, Disposition::Failed},
      {FailureKind::BadMesh, "bad_mesh", 65, false, Disposition::Failed},
      {FailureKind::InputMissing, "input_missing", 66, false, Disposition::Failed},
      {FailureKind::CannotCreateOutput, "cannot_create_output", 73, false, Disposition::Failed},
      {FailureKind::Io, "io_error", 74, true, Disposition::Deferred},
      {FailureKind::DiskFull, "disk_full", 75, true, Disposition::Deferred},
      {FailureKind::InputChanged, "input_changed", 75, true, Disposition::Deferred},
      {FailureKind::Timeout, "timeout", 124, false, Disposition::Failed},
      {FailureKind::Poison, "poison", 70, false, Disposition::Failed},
      {FailureKind::Internal, "internal", 70, false, Disposition::Failed},
  };
  for (const Row& row : rows) {
    SCOPED_TRACE(row.code);
    EXPECT_STREQ(failure_code(row.kind), row.code);
    EXPECT_EQ(exit_code(row.kind), row.exit);
    EXPECT_EQ(retryable(row.kind), row.retry);
    EXPECT_EQ(disposition(row.kind), row.where);
  }
  EXPECT_STREQ(to_string(Disposition::Done), "done");
  EXPECT_STREQ(to_string(Disposition::Failed), "failed");
  EXPECT_STREQ(to_string(Disposition::Rejected), "rejected");
  EXPECT_STREQ(to_string(Disposition::Deferred), "deferred");
}

TEST(Failure, CoreErrorCodesMapToKinds) {
  EXPECT_EQ(failure_kind(ErrorCode::Usage), FailureKind::BadJob);
  EXPECT_EQ(failure_kind(ErrorCode::InvalidInput), FailureKind::BadMesh);
  EXPECT_EQ(failure_kind(ErrorCode::InputMissing), FailureKind::InputMissing);
  EXPECT_EQ(failure_kind(ErrorCode::CannotCreateOutput), FailureKind::CannotCreateOutput);
  EXPECT_EQ(failure_kind(ErrorCode::Io), FailureKind::Io);
  EXPECT_EQ(failure_kind(ErrorCode::Temporary), FailureKind::DiskFull);
  EXPECT_EQ(failure_kind(ErrorCode::Internal), FailureKind::Internal);
}

TEST(Failure, JobErrorCarriesKindAndMessage) {
  const JobError error(FailureKind::DiskFull, "x.json: no space");
  EXPECT_EQ(error.kind(), FailureKind::DiskFull);
  EXPECT_EQ(error.failure().kind, FailureKind::DiskFull);
  EXPECT_EQ(error.failure().message, "x.json: no space");
}

// ---------------------------------------------------------------------------------------------

TEST(JobParse, RejectsEveryBadJobWithItsKindAndMessage) {
  const JobLimits limits;
  for (const BadCase& c : bad_cases()) {
    SCOPED_TRACE(c.name);
    try {
      (void)parse_job(c.bytes, c.file_name, limits);
      ADD_FAILURE() << "accepted";
    } catch (const JobError& e) {
      const std::string what = e.what();
      EXPECT_EQ(failure_code(e.kind()), std::string(failure_code(c.kind))) << what;
      EXPECT_NE(what.find(c.message), std::string::npos)
          << "message: " << what << "\nexpected to contain: " << c.message;
      EXPECT_EQ(what.rfind(c.file_name + ": ", 0), 0u) << "does not start with the file: " << what;
      // Messages go into result JSON and JSON log lines: they must be valid UTF-8.
      EXPECT_NO_THROW((void)json(what).dump()) << what;
    }
  }
}

TEST(JobParse, OnlyRequiredFieldsGiveTheDefaults) {
  const JobSpec job = parse_job(kBaseJob, "job-1.json", JobLimits{});
  EXPECT_EQ(job.job_id, "job-1");
  EXPECT_EQ(job.input_mesh, "meshes/part.off");
  EXPECT_EQ(job.target_samples, 1000u);
  EXPECT_EQ(job.seed, 0u);
  EXPECT_FALSE(job.exact);
  EXPECT_TRUE(job.features);
  EXPECT_EQ(job.geodesic, Geodesic::Fmm);
  EXPECT_FALSE(job.subdivision_levels.has_value());
  EXPECT_EQ(job.alpha, 0.0);
  EXPECT_FALSE(job.ascii);
  EXPECT_EQ(job.samples_out, "out/samples.ply");
  EXPECT_EQ(job.mesh_out, "");
  EXPECT_EQ(job.timeout_s, 600.0);
}

TEST(JobParse, EveryOptionalFieldIsRead) {
  const JobSpec job = parse_job(kFullJob, "part-42.json", JobLimits{});
  EXPECT_EQ(job.job_id, "part-42");
  EXPECT_EQ(job.input_mesh, "parts/part-42.off");
  EXPECT_EQ(job.target_samples, 2500u);
  EXPECT_EQ(job.seed, std::numeric_limits<std::uint64_t>::max());
  EXPECT_TRUE(job.exact);
  EXPECT_FALSE(job.features);
  EXPECT_EQ(job.geodesic, Geodesic::Dijkstra);
  ASSERT_TRUE(job.subdivision_levels.has_value());
  EXPECT_EQ(*job.subdivision_levels, 3);
  EXPECT_EQ(job.alpha, 0.5);
  EXPECT_TRUE(job.ascii);
  EXPECT_EQ(job.samples_out, "part-42/samples.PLY");
  EXPECT_EQ(job.mesh_out, "");
  EXPECT_EQ(job.timeout_s, 30.5);
}

TEST(JobParse, AcceptsEveryGoodJob) {
  for (const GoodCase& c : good_cases()) {
    SCOPED_TRACE(c.name);
    EXPECT_NO_THROW((void)parse_job(c.bytes, c.file_name, JobLimits{}));
  }
}

TEST(JobParse, SingleValuesAreRead) {
  const JobLimits limits;
  EXPECT_EQ(parse_job(job_with("/sampling/subdivision", 0), "job-1.json", limits)
                .subdivision_levels.value_or(-1),
            0);
  EXPECT_EQ(parse_job(job_with("/sampling/subdivision", 12), "job-1.json", limits)
                .subdivision_levels.value_or(-1),
            12);
  EXPECT_FALSE(parse_job(job_with("/sampling/subdivision", "auto"), "job-1.json", limits)
                   .subdivision_levels.has_value());
  EXPECT_FALSE(parse_job(job_with("/sampling/count", "approximate"), "job-1.json", limits).exact);
  EXPECT_EQ(parse_job(job_with("/sampling/alpha", 10), "job-1.json", limits).alpha, 10.0);
  EXPECT_EQ(parse_job(job_with("/limits/timeout_s", 86'400), "job-1.json", limits).timeout_s,
            86'400.0);
  EXPECT_EQ(parse_job(job_with("/limits", json::object()), "job-1.json", limits).timeout_s, 600.0);
  EXPECT_EQ(
      parse_job(job_with("/input/mesh", "меши/деталь №1.off"), "job-1.json", limits).input_mesh,
      "меши/деталь №1.off");
}

TEST(JobParse, LimitsComeFromTheConfiguration) {
  JobLimits limits;
  limits.max_target_samples = 500;
  limits.default_timeout_s = 42.0;
  limits.max_timeout_s = 100.0;
  try {
    (void)parse_job(kBaseJob, "job-1.json", limits);  // N = 1000 > 500
    ADD_FAILURE() << "N over the configured max accepted";
  } catch (const JobError& e) {
    EXPECT_EQ(e.kind(), FailureKind::BadJob);
    EXPECT_NE(std::string(e.what()).find("[1, 500]"), std::string::npos) << e.what();
  }
  limits.max_target_samples = 1000;
  EXPECT_EQ(parse_job(kBaseJob, "job-1.json", limits).target_samples, 1000u);
  EXPECT_EQ(parse_job(kBaseJob, "job-1.json", limits).timeout_s, 42.0);
  EXPECT_THROW((void)parse_job(job_with("/limits/timeout_s", 101), "job-1.json", limits), JobError);
  limits.json.max_bytes = 100;
  try {
    (void)parse_job(kBaseJob, "job-1.json", limits);
    ADD_FAILURE() << "file over the configured size accepted";
  } catch (const JobError& e) {
    EXPECT_EQ(e.kind(), FailureKind::NotAJob);
  }
  limits.json = JsonLimits{.max_bytes = 64 * 1024, .max_depth = 1};
  EXPECT_THROW((void)parse_job(kBaseJob, "job-1.json", limits), JobError);  // objects in objects
  limits.json.max_depth = 2;
  EXPECT_NO_THROW((void)parse_job(kBaseJob, "job-1.json", limits));
}

TEST(JobParse, AcceptsAPathForTheFileName) {
  EXPECT_EQ(parse_job(kBaseJob, "spool/inbox/job-1.json", JobLimits{}).job_id, "job-1");
  EXPECT_THROW((void)parse_job(kBaseJob, "job-1/other.json", JobLimits{}), JobError);
}

TEST(JobParse, PipelineOptionsFollowTheJob) {
  const PipelineOptions full = pipeline_options(parse_job(kFullJob, "part-42.json", JobLimits{}));
  EXPECT_EQ(full.sampling.target_samples, 2500u);
  EXPECT_EQ(full.sampling.seed, std::numeric_limits<std::uint64_t>::max());
  EXPECT_EQ(full.sampling.count, CountMode::Exact);
  EXPECT_EQ(full.sampling.geodesic, Geodesic::Dijkstra);
  EXPECT_EQ(full.sampling.alpha, 0.5);
  EXPECT_EQ(full.features, FeatureMode::Uniform);
  EXPECT_EQ(full.subdivision, SubdivisionMode::Uniform);
  EXPECT_EQ(full.subdivision_levels, 3);

  const PipelineOptions minimal = pipeline_options(parse_job(kBaseJob, "job-1.json", JobLimits{}));
  EXPECT_EQ(minimal.sampling.target_samples, 1000u);
  EXPECT_EQ(minimal.sampling.seed, 0u);
  EXPECT_EQ(minimal.sampling.count, CountMode::Approximate);
  EXPECT_EQ(minimal.sampling.geodesic, Geodesic::Fmm);
  EXPECT_EQ(minimal.sampling.alpha, 0.0);  // the calibrated default, chosen by the pipeline
  EXPECT_EQ(minimal.features, FeatureMode::Classify);
  EXPECT_EQ(minimal.subdivision, SubdivisionMode::Auto);
  EXPECT_FALSE(minimal.triangulate);

  for (const char* mesh : {"out/remesh.ply", "out/remesh.OBJ", "out/remesh.off"}) {
    const JobSpec job = parse_job(job_with("/outputs/mesh", mesh), "job-1.json", JobLimits{});
    EXPECT_EQ(job.mesh_out, mesh);
    EXPECT_TRUE(pipeline_options(job).triangulate) << mesh;
    EXPECT_EQ(pipeline_options(job).triangulation.relax_iterations, 0);
  }
  const JobSpec relaxed = parse_job(
      job_with("/outputs", {{"samples", "out/s.ply"}, {"mesh", "out/r.ply"}, {"mesh_relax", 5}}),
      "job-1.json", JobLimits{});
  EXPECT_EQ(relaxed.mesh_relax, 5);
  EXPECT_EQ(pipeline_options(relaxed).triangulation.relax_iterations, 5);
  EXPECT_EQ(pipeline_options(relaxed).remesh_mode, RemeshMode::Exact);
  const JobSpec quality = parse_job(
      job_with("/outputs",
               {{"samples", "out/s.ply"}, {"mesh", "out/r.ply"}, {"mesh_mode", "quality"}}),
      "job-1.json", JobLimits{});
  EXPECT_TRUE(quality.mesh_quality);
  EXPECT_EQ(pipeline_options(quality).remesh_mode, RemeshMode::Quality);
}

TEST(SamplingRequest, OutputProblemsAreFoundInOneOrderForEveryFrontEnd) {
  const auto problem = [](std::string samples, std::string mesh, int relax) {
    SamplingRequest request;
    request.samples_out = std::move(samples);
    request.mesh_out = std::move(mesh);
    request.mesh_relax = relax;
    return output_problem(request);
  };
  EXPECT_EQ(problem("s.ply", "", 0), OutputProblem::None);
  EXPECT_EQ(problem("s.ply", "r.OFF", 3), OutputProblem::None);
  EXPECT_EQ(problem("s.ply", "", 1), OutputProblem::RelaxWithoutMesh);
  SamplingRequest quality_alone;
  quality_alone.samples_out = "s.ply";
  quality_alone.mesh_quality = true;
  EXPECT_EQ(output_problem(quality_alone), OutputProblem::ModeWithoutMesh);
  EXPECT_EQ(problem("s.ply", "r.stl", 0), OutputProblem::MeshFormat);
  EXPECT_EQ(problem("s.txt", "s.txt", 0), OutputProblem::MeshFormat) << "the format first";
  EXPECT_EQ(problem("out/s.ply", "out/s.ply", 2), OutputProblem::MeshIsSamples);
}

TEST(SamplingRequest, TheCancelTokenReachesThePipelineOptions) {
  std::atomic<bool> raised{false};
  const PipelineOptions options = pipeline_options(SamplingRequest{}, CancelFlag{&raised});
  EXPECT_NO_THROW(options.hooks.cancel.check());
  raised = true;
  EXPECT_THROW(options.hooks.cancel.check(), Cancelled);
  EXPECT_NO_THROW(pipeline_options(SamplingRequest{}).hooks.cancel.check()) << "default: never";
}

TEST(JobFileName, GivesTheIdOrNothing) {
  EXPECT_EQ(job_id_from_file_name("part-42.json"), "part-42");
  EXPECT_EQ(job_id_from_file_name("A.b_c-9.json"), "A.b_c-9");
  EXPECT_EQ(job_id_from_file_name("a.json.json"), "a.json");
  EXPECT_EQ(job_id_from_file_name("7.json"), "7");
  EXPECT_EQ(job_id_from_file_name(std::string(128, 'x') + ".json"), std::string(128, 'x'));
  EXPECT_EQ(job_id_from_file_name(std::string(129, 'x') + ".json"), std::nullopt);
  EXPECT_EQ(job_id_from_file_name(".hidden.json"), std::nullopt);
  EXPECT_EQ(job_id_from_file_name(".json"), std::nullopt);
  EXPECT_EQ(job_id_from_file_name("a b.json"), std::nullopt);
  EXPECT_EQ(job_id_from_file_name("x.txt"), std::nullopt);
  EXPECT_EQ(job_id_from_file_name("x.JSON"), std::nullopt);
  EXPECT_EQ(job_id_from_file_name("x.json.tmp"), std::nullopt);
  EXPECT_EQ(job_id_from_file_name("x"), std::nullopt);
  EXPECT_EQ(job_id_from_file_name(""), std::nullopt);
  EXPECT_EQ(job_id_from_file_name("-x.json"), std::nullopt);
  EXPECT_EQ(job_id_from_file_name("_x.json"), std::nullopt);
  EXPECT_EQ(job_id_from_file_name("dir/x.json"), std::nullopt);
  EXPECT_EQ(job_id_from_file_name("x\xc3\xa9.json"), std::nullopt);
  EXPECT_EQ(job_id_from_file_name(std::string("x\0.json", 7)), std::nullopt);
}

TEST(JobPaths, LexicalRules) {
  EXPECT_NO_THROW(check_relative_path("a", "j.json", "input.mesh"));
  EXPECT_NO_THROW(check_relative_path("a/b/c.off", "j.json", "input.mesh"));
  EXPECT_NO_THROW(check_relative_path("...", "j.json", "input.mesh"));
  EXPECT_NO_THROW(check_relative_path(".a/b.", "j.json", "input.mesh"));
  EXPECT_NO_THROW(check_relative_path(std::string(4096, 'p'), "j.json", "input.mesh"));
  const std::vector<std::string> bad_paths = {"",
                                              "/",
                                              "/a",
                                              "..",
                                              ".",
                                              "a/..",
                                              "../a",
                                              "a/./b",
                                              "a//b",
                                              "a/",
                                              std::string(4097, 'p'),
                                              std::string("a\0b", 3)};
  for (const std::string& bad : bad_paths) {
    SCOPED_TRACE(bad.substr(0, 20));
    try {
      check_relative_path(bad, "j.json", "outputs.samples");
      ADD_FAILURE() << "accepted";
    } catch (const JobError& e) {
      EXPECT_EQ(e.kind(), FailureKind::BadJob);
      EXPECT_EQ(std::string(e.what()).rfind("j.json: outputs.samples ", 0), 0u) << e.what();
    }
  }
}

// ---------------------------------------------------------------------------------------------

FailureKind strict_json_failure(std::string_view text, const JsonLimits& limits,
                                std::string* message = nullptr) {
  try {
    (void)parse_strict_json(text, "t.json", limits);
  } catch (const JobError& e) {
    if (message != nullptr) *message = e.what();
    return e.kind();
  }
  ADD_FAILURE() << "accepted: " << text.substr(0, 40);
  return FailureKind::Internal;
}

TEST(StrictJson, DeepBracketsStopAtTheDepthLimit) {
  const std::string brackets(600 * 1024, '[');
  std::string message;
  EXPECT_EQ(strict_json_failure(brackets, {.max_bytes = 1 << 20, .max_depth = 32}, &message),
            FailureKind::NotAJob);
  EXPECT_EQ(message, "t.json: nested deeper than 32 levels");
  EXPECT_EQ(strict_json_failure(brackets, {.max_bytes = 1 << 20, .max_depth = 1000}, &message),
            FailureKind::NotAJob);
  EXPECT_EQ(message, "t.json: nested deeper than 1000 levels");
}

TEST(StrictJson, NothingRecursesOnTheInput) {
  // 600 KB of '[' with no depth limit to speak of: the parser and the DOM builder use explicit
  // stacks, so this is a clean "truncated" error, not a stack overflow...
  const std::string brackets(600 * 1024, '[');
  std::string message;
  EXPECT_EQ(strict_json_failure(brackets, {.max_bytes = 1 << 20, .max_depth = 1 << 30}, &message),
            FailureKind::NotAJob);
  EXPECT_NE(message.find("not valid JSON"), std::string::npos) << message;
  // ... and a well-formed value 100000 deep is built and destroyed without recursion.
  const int depth = 100'000;
  const std::string deep = std::string(depth, '[') + std::string(depth, ']');
  const json value = parse_strict_json(deep, "t.json", {.max_bytes = 1 << 20, .max_depth = depth});
  int levels = 0;
  const json* v = &value;
  while (v->is_array()) {
    ++levels;
    if (v->empty()) break;
    v = &v->front();
  }
  EXPECT_EQ(levels, depth);
  EXPECT_EQ(strict_json_failure(deep, {.max_bytes = 1 << 20, .max_depth = depth - 1}),
            FailureKind::NotAJob);
}

TEST(StrictJson, DepthLimitIsExact) {
  const auto nested = [](int depth) {
    std::string text;
    for (int i = 0; i < depth; ++i) text += "{\"k\":";
    text += "[]";
    for (int i = 0; i < depth; ++i) text += "}";
    return text;  // depth objects + 1 array
  };
  const JsonLimits limits{.max_bytes = 1 << 20, .max_depth = 32};
  EXPECT_NO_THROW((void)parse_strict_json(nested(31), "t.json", limits));  // 32 levels
  EXPECT_EQ(strict_json_failure(nested(32), limits), FailureKind::NotAJob);
  EXPECT_NO_THROW((void)parse_strict_json("1", "t.json", {.max_bytes = 10, .max_depth = 0}));
  EXPECT_EQ(strict_json_failure("[]", {.max_bytes = 10, .max_depth = 0}), FailureKind::NotAJob);
  // A value at the configuration's largest depth is built, copied and destroyed.
  const json big =
      parse_strict_json(nested(999), "t.json", {.max_bytes = 1 << 20, .max_depth = 1000});
  const json copy = big;
  EXPECT_EQ(copy, big);
}

TEST(StrictJson, SizeLimitIsExact) {
  const std::string text = "[1,2,3]";
  EXPECT_NO_THROW((void)parse_strict_json(text, "t.json", {.max_bytes = 7, .max_depth = 4}));
  std::string message;
  EXPECT_EQ(strict_json_failure(text, {.max_bytes = 6, .max_depth = 4}, &message),
            FailureKind::NotAJob);
  EXPECT_EQ(message, "t.json: 7 bytes is over the limit of 6 bytes");
}

TEST(StrictJson, BuildsTheSameValueAsNlohmann) {
  const std::string text = R"({"a": [1, -2, 3.5, "x\u00e9\n", true, false, null, {}, []],
    "b": {"c": {"d": [[], [{"e": 18446744073709551615}]]}}, "": -9223372036854775808})";
  const json mine = parse_strict_json(text, "t.json", {});
  EXPECT_EQ(mine, json::parse(text));
  EXPECT_EQ(mine.dump(), json::parse(text).dump());
  EXPECT_TRUE(mine["b"]["c"]["d"][1][0]["e"].is_number_unsigned());
  EXPECT_TRUE(mine[""].is_number_integer());
}

TEST(StrictJson, ErrorsAreWellFormedAndSaySo) {
  std::string message;
  EXPECT_EQ(strict_json_failure("{\"a\": 1} x", {}, &message), FailureKind::NotAJob);
  EXPECT_EQ(message.rfind("t.json: not valid JSON (byte ", 0), 0u) << message;
  EXPECT_EQ(strict_json_failure("{\"a\": \"\xff\xfe\"}", {}, &message), FailureKind::NotAJob);
  EXPECT_NO_THROW((void)json(message).dump()) << "message is not valid UTF-8";
  EXPECT_EQ(strict_json_failure(" \r\n\t", {}, &message), FailureKind::NotAJob);
  EXPECT_EQ(message, "t.json: is empty");
  EXPECT_NO_THROW((void)parse_strict_json(" {} \n", "t.json", {}));  // whitespace around is fine
}

TEST(StrictJson, DuplicateKeysNameTheirObject) {
  std::string message;
  EXPECT_EQ(strict_json_failure(R"({"a": [{}, {"k": 1, "k": 2}]})", {}, &message),
            FailureKind::BadJob);
  EXPECT_EQ(message, "t.json: duplicate key 'k' in a[1]");
  EXPECT_EQ(strict_json_failure(R"({"a": {"b": {"x": 1, "y": 2, "x": 3}}})", {}, &message),
            FailureKind::BadJob);
  EXPECT_EQ(message, "t.json: duplicate key 'x' in a.b");
  EXPECT_EQ(strict_json_failure(R"({"x": 1, "x": 1})", {}, &message), FailureKind::BadJob);
  EXPECT_EQ(message, "t.json: duplicate key 'x' at the top level");
  // The same key in different objects is fine.
  EXPECT_NO_THROW(
      (void)parse_strict_json(R"({"x": {"x": 1}, "y": [{"x": 1}, {"x": 2}]})", "t", {}));
  // Malformed beats duplicate: a broken file is not a job at all.
  EXPECT_EQ(strict_json_failure(R"({"x": 1, "x": 2, )", {}), FailureKind::NotAJob);
}

// ---------------------------------------------------------------------------------------------

template <typename F>
std::string reader_error(F&& read) {
  try {
    read();
  } catch (const JobError& e) {
    EXPECT_EQ(e.kind(), FailureKind::BadJob);
    return e.what();
  }
  ADD_FAILURE() << "no error";
  return "";
}

TEST(ObjectReader, IntegersAreIntegers) {
  const json doc = json::parse(
      R"({"i": 1000, "f": 1.5, "g": 1000.0, "b": true, "s": "7", "n": -3, "big": 18446744073709551615})");
  const ObjectReader r(doc, "c.json", "sampling");
  EXPECT_EQ(r.integer("i", 1, 1000), 1000);
  EXPECT_EQ(r.optional_integer("n", -3, 0), -3);
  EXPECT_EQ(r.optional_integer("missing", 0, 1), std::nullopt);
  EXPECT_EQ(reader_error([&] { (void)r.integer("f", 1, 10); }),
            "c.json: sampling.f must be an integer in [1, 10], not 1.5");
  EXPECT_EQ(reader_error([&] { (void)r.integer("g", 1, 10000); }),
            "c.json: sampling.g must be an integer in [1, 10000], not 1000.0");
  EXPECT_NE(reader_error([&] { (void)r.integer("b", 0, 1); }).find("not true"), std::string::npos);
  EXPECT_NE(reader_error([&] { (void)r.integer("s", 0, 10); }).find("not \"7\""),
            std::string::npos);
  EXPECT_NE(reader_error([&] { (void)r.integer("i", 1, 999); }).find("[1, 999], not 1000"),
            std::string::npos);
  EXPECT_NE(reader_error([&] {
              (void)r.integer("big", 0, std::numeric_limits<std::int64_t>::max());
            }).find("not 18446744073709551615"),
            std::string::npos);
  EXPECT_EQ(reader_error([&] { (void)r.integer("missing", 0, 1); }),
            "c.json: sampling.missing is required");
}

TEST(ObjectReader, Uint64TakesTheWholeRange) {
  const json doc = json::parse(R"({"zero": 0, "max": 18446744073709551615, "neg": -1, "f": 1.0,
                      "over": 18446744073709551616, "b": false})");
  const ObjectReader r(doc, "c.json", "");
  EXPECT_EQ(r.optional_uint64("zero"), 0u);
  EXPECT_EQ(r.optional_uint64("max"), std::numeric_limits<std::uint64_t>::max());
  EXPECT_EQ(r.optional_uint64("missing"), std::nullopt);
  for (const char* key : {"neg", "f", "over", "b"}) {
    SCOPED_TRACE(key);
    EXPECT_NE(reader_error([&] { (void)r.optional_uint64(key); })
                  .find("c.json: " + std::string(key) +
                        " must be an integer in [0, 18446744073709551615], not "),
              std::string::npos);
  }
  // A value built in code as a signed integer counts too.
  const json built = {{"s", std::int64_t{5}}};
  EXPECT_EQ(ObjectReader(built, "c", "").optional_uint64("s"), 5u);
}

TEST(ObjectReader, NumbersStringsBoolsEnumsObjects) {
  const json doc = json::parse(R"({"i": 3, "x": 0.5, "s": "fmm", "t": true, "o": {"k": 1},
                                   "z": 0, "long": ")" +
                               std::string(500, 'q') + R"("})");
  const ObjectReader r(doc, "c.json", "");
  EXPECT_EQ(r.optional_number("i", 0, 10), 3.0);  // integers are numbers
  EXPECT_EQ(r.optional_number("x", 0.5, 0.5), 0.5);
  EXPECT_EQ(reader_error([&] { (void)r.optional_number("x", 0.6, 10); }),
            "c.json: x must be a number in [0.6, 10], not 0.5");
  EXPECT_EQ(r.optional_positive_number("x", 1), 0.5);
  EXPECT_EQ(reader_error([&] { (void)r.optional_positive_number("z", 1); }),
            "c.json: z must be a number in (0, 1], not 0");
  EXPECT_EQ(r.string("s"), "fmm");
  EXPECT_EQ(r.optional_string("missing"), std::nullopt);
  EXPECT_EQ(reader_error([&] { (void)r.string("i"); }), "c.json: i must be a string, not 3");
  EXPECT_EQ(r.optional_bool("t"), true);
  EXPECT_EQ(reader_error([&] { (void)r.optional_bool("i"); }),
            "c.json: i must be true or false, not 3");
  EXPECT_EQ(r.optional_enum("s", {"fmm", "dijkstra"}), "fmm");
  EXPECT_EQ(reader_error([&] {
              (void)r.optional_enum("s", {"a", "b", "c"});
            }),
            "c.json: s must be one of \"a\", \"b\", \"c\", not \"fmm\"");
  EXPECT_EQ(r.object("o").integer("k", 0, 1), 1);
  EXPECT_EQ(reader_error([&] { (void)r.object("o").integer("k", 2, 3); }),
            "c.json: o.k must be an integer in [2, 3], not 1");
  EXPECT_EQ(reader_error([&] { (void)r.object("i"); }), "c.json: i must be an object, not 3");
  EXPECT_FALSE(r.optional_object("missing").has_value());
  EXPECT_TRUE(r.has("o"));
  EXPECT_FALSE(r.has("missing"));
  ASSERT_NE(r.find("i"), nullptr);
  EXPECT_EQ(*r.find("i"), 3);
  // Long values are cut in messages.
  const std::string long_error = reader_error([&] { (void)r.optional_bool("long"); });
  EXPECT_LT(long_error.size(), 200u) << long_error;
  EXPECT_NE(long_error.find("..."), std::string::npos) << long_error;
  EXPECT_EQ(reader_error([&] { r.fail("s", "is odd"); }), "c.json: s is odd");
}

TEST(ObjectReader, UnknownKeysListTheAllowedOnes) {
  const json doc = json::parse(R"({"a": 1, "foo": {"bar\n": 2}})");
  const ObjectReader r(doc, "c.json", "");
  EXPECT_EQ(reader_error([&] {
              r.allow_only({"a", "b", "c"});
            }),
            "c.json: unknown key 'foo' at the top level (allowed: a, b, c)");
  EXPECT_NO_THROW(r.allow_only({"a", "foo"}));
  EXPECT_EQ(reader_error([&] { r.object("foo").allow_only({"bar"}); }),
            "c.json: unknown key 'bar\\n' in foo (allowed: bar)");
  EXPECT_EQ(reader_error([] { ObjectReader(json::array(), "c.json", ""); }),
            "c.json: the document must be a JSON object, not an array");
}

// ---------------------------------------------------------------------------------------------

fs::path job_schema() { return bluenoise::testing::source_dir() / "config" / "job.schema.json"; }

std::map<std::string, std::string> validate_or_fail(const fs::path& schema,
                                                    const std::vector<fs::path>& files, bool* ok) {
  try {
    *ok = true;
    return bluenoise::testing::validate_json_schema(schema, files);
  } catch (const std::exception& e) {
    *ok = false;
    ADD_FAILURE() << e.what();
    return {};
  }
}

TEST(JobSchema, AgreesWithTheParserOnEveryCase) {
  struct Entry {
    std::string name;
    fs::path file;
    bool parser_accepts;
    const char* schema_accepts_because;
  };
  const fs::path dir = bluenoise::testing::fresh_temp_dir("job-schema");
  std::vector<Entry> entries;
  const auto add = [&](const std::string& name, const std::string& bytes,
                       const std::string& file_name, const char* because) {
    const fs::path file = dir / ("case-" + std::to_string(entries.size()) + ".json");
    std::ofstream(file, std::ios::binary) << bytes;
    bool accepted = true;
    try {
      (void)parse_job(bytes, file_name, JobLimits{});
    } catch (const JobError&) {
      accepted = false;
    }
    entries.push_back({name, file, accepted, because});
  };
  for (const BadCase& c : bad_cases()) add(c.name, c.bytes, c.file_name, c.schema_accepts_because);
  for (const GoodCase& c : good_cases()) add(c.name, c.bytes, c.file_name, nullptr);

  std::vector<fs::path> files;
  for (const Entry& e : entries) files.push_back(e.file);
  bool ok = false;
  const auto verdicts = validate_or_fail(job_schema(), files, &ok);
  if (!ok) return;

  int disagreements = 0;
  for (const Entry& e : entries) {
    SCOPED_TRACE(e.name);
    const std::string& verdict = verdicts.at(e.file.string());
    const bool schema_valid = verdict == "VALID";
    if (e.schema_accepts_because != nullptr) {
      // A rule only the parser knows: the schema must accept and the parser must reject.
      EXPECT_TRUE(schema_valid) << "listed as '" << e.schema_accepts_because
                                << "' but the schema rejects it: " << verdict;
      EXPECT_FALSE(e.parser_accepts);
      ++disagreements;
    } else {
      EXPECT_EQ(schema_valid, e.parser_accepts)
          << "schema: " << verdict << "; parser " << (e.parser_accepts ? "accepts" : "rejects");
    }
  }
  EXPECT_GT(disagreements, 0);
  fs::remove_all(dir);
}

TEST(JobSchema, ExamplesAreValidJobs) {
  const fs::path examples = bluenoise::testing::source_dir() / "config" / "examples";
  std::vector<fs::path> files;
  for (const auto& entry : fs::directory_iterator(examples))
    if (entry.path().extension() == ".json") files.push_back(entry.path());
  ASSERT_GE(files.size(), 2u) << "config/examples/ should hold example jobs";
  for (const fs::path& file : files) {
    SCOPED_TRACE(file.string());
    JobSpec job;
    ASSERT_NO_THROW(job = parse_job(read_text(file), file.filename().string(), JobLimits{}));
    EXPECT_EQ(job.job_id + ".json", file.filename().string());
  }
  const JobSpec fandisk =
      parse_job(read_text(examples / "fandisk-1000.json"), "fandisk-1000.json", JobLimits{});
  EXPECT_EQ(fandisk.input_mesh, "fandisk.obj");
  EXPECT_EQ(fandisk.target_samples, 1000u);

  bool ok = false;
  const auto verdicts = validate_or_fail(job_schema(), files, &ok);
  if (!ok) return;
  for (const fs::path& file : files) EXPECT_EQ(verdicts.at(file.string()), "VALID") << file;
}

}  // namespace
}  // namespace bluenoise::service

// ---- Bytes after the JSON, over-long names, numbers in messages, the memory estimate --------

#include <spdlog/sinks/ostream_sink.h>
#include <spdlog/spdlog.h>

#include <sstream>

#include "bluenoise/service/event_log.h"
#include "bluenoise/service/job_runner.h"
#include "bluenoise/shapes.h"

namespace bluenoise::service {
namespace {

FailureKind kind_of_parse(const std::string& bytes, std::string* message = nullptr) {
  try {
    (void)parse_job(bytes, "job-1.json", JobLimits{});
  } catch (const JobError& e) {
    if (message) *message = e.what();
    return e.kind();
  }
  return FailureKind::Internal;  // accepted
}

std::string job_with_samples(const std::string& samples, const std::string& n = "100") {
  return R"({"schema_version": 1, "job_id": "job-1", "input": {"mesh": "m.off"},
    "sampling": {"target_samples": )" +
         n + R"(}, "outputs": {"samples": ")" + samples + R"("}})";
}

TEST(JobHardening, ValidJsonFollowedByNulAndGarbageIsNotAJob) {
  ASSERT_EQ(kind_of_parse(job_with_samples("a.ply")), FailureKind::Internal)
      << "the base job is valid";
  std::string bytes = job_with_samples("a.ply");
  bytes.push_back('\0');
  bytes += "garbage";
  EXPECT_EQ(kind_of_parse(bytes), FailureKind::NotAJob);
}

TEST(JobHardening, OutputNameComponentOverNameMaxIsABadJob) {
  std::string message;
  EXPECT_EQ(kind_of_parse(job_with_samples("dir/" + std::string(256, 'x') + ".ply"), &message),
            FailureKind::BadJob);
  EXPECT_NE(message.find("255"), std::string::npos) << message;
  EXPECT_EQ(kind_of_parse(job_with_samples("dir/" + std::string(251, 'x') + ".ply")),
            FailureKind::Internal)
      << "255 bytes is still a valid name";
}

TEST(EventLogText, LinesAreStampedByTheGivenClock) {
  std::ostringstream lines;
  const ManualClock clock(86400.25);
  EventLog log(LogFormat::Text, "info",
               std::make_shared<spdlog::logger>(
                   "t", std::make_shared<spdlog::sinks::ostream_sink_mt>(lines)),
               &clock);
  log.info("started");
  EXPECT_EQ(lines.str(), "1970-01-02T00:00:00.250Z info started\n");
}

TEST(EventLogText, ControlCharactersInFieldsAreEscaped) {
  std::ostringstream lines;
  EventLog log(LogFormat::Text, "info",
               std::make_shared<spdlog::logger>(
                   "t", std::make_shared<spdlog::sinks::ostream_sink_mt>(lines)));
  log.info("job_failed", {{"job", "evil\n2026-01-01T00:00:00.000Z info job_committed x=1\t\x01"}});
  const std::string text = lines.str();
  ASSERT_FALSE(text.empty());
  EXPECT_EQ(text.find('\n'), text.size() - 1) << "one line: " << text;
  EXPECT_NE(text.find("evil\\n2026"), std::string::npos) << text;
  EXPECT_NE(text.find("\\t\\x01"), std::string::npos) << text;
}

TEST(MemoryEstimate, TracksTheRealSubdividedMeshAndUsesTheEdgeFraction) {
  const TriangleMesh cube = make_shape("cube");
  PipelineOptions options;
  options.sampling.target_samples = 500;
  const PipelineResult run = sample_mesh(cube, options);
  const double real = static_cast<double>(run.report.subdivided_vertices) * kBytesPerSubVertex;
  const double estimate = estimate_memory_bytes(cube, options);
  // Midpoint splits jump by 4x steps: the estimate is an upper bound within that step.
  EXPECT_GE(estimate, 0.9 * real);
  EXPECT_LE(estimate, 4.0 * real);
  // The estimate follows auto_edge_fraction (1/h^2): half the fraction, 4x the estimate.
  PipelineOptions finer = options;
  finer.auto_edge_fraction = options.auto_edge_fraction / 2.0;
  EXPECT_NEAR(estimate_memory_bytes(cube, finer) / estimate, 4.0, 0.1);
}

TEST(MemoryEstimate, TenMillionSamplesOnACubeAreRefusedBeforeAllocating) {
  const TriangleMesh cube = make_shape("cube");
  PipelineOptions options;
  options.sampling.target_samples = 10'000'000;
  try {
    check_memory_limit(cube, options, std::uint64_t{8} << 30, "cube.json");
    ADD_FAILURE() << "accepted";
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ErrorCode::Usage);
    const std::string message = e.what();
    EXPECT_NE(message.find("max_memory_bytes"), std::string::npos) << message;
    EXPECT_NE(message.find("8589934592"), std::string::npos) << message;
  }
  options.sampling.target_samples = 1000;
  EXPECT_NO_THROW(check_memory_limit(cube, options, std::uint64_t{8} << 30, "cube.json"));
  EXPECT_GT(default_max_memory_bytes(), 0u);
}

TEST(MemoryEstimate, SampleCommandObeysMaxMemory) {
  const std::filesystem::path dir = bluenoise::testing::fresh_temp_dir("job-memory");
  ASSERT_EQ(bluenoise::testing::run_bluenoise("generate cube -o " + (dir / "cube.ply").string())
                .exit_code,
            0);
  const bluenoise::testing::CommandResult r = bluenoise::testing::run_bluenoise(
      "sample " + (dir / "cube.ply").string() + " -n 10000000 --max-memory 1000000000 -o " +
      (dir / "o.ply").string());
  EXPECT_EQ(r.exit_code, 64) << r.stderr_text;
  EXPECT_NE(r.stderr_text.find("max_memory_bytes"), std::string::npos) << r.stderr_text;
  EXPECT_FALSE(std::filesystem::exists(dir / "o.ply"));
}

}  // namespace
}  // namespace bluenoise::service
