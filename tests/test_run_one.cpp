// SPDX-License-Identifier: MIT
// `bluenoise run-one` as a real process: one job per process for Kubernetes Indexed Jobs and
// Slurm arrays. Exit codes (sysexits, SPEC 4), the result next to the outputs, no second run
// after a commit, and manifests picked by --index, JOB_COMPLETION_INDEX or SLURM_ARRAY_TASK_ID.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <string>
#include <thread>
#include <vector>

#include "bluenoise/service/sha256.h"
#include "cli_runner.h"
#include "service_harness.h"
#include "test_support.h"

namespace bluenoise::testing {
namespace {

namespace fs = std::filesystem;
using json = nlohmann::json;

void write_bytes(const fs::path& p, const std::string& contents) {
  fs::create_directories(p.parent_path());
  std::ofstream out(p, std::ios::binary | std::ios::trunc);
  out << contents;
  out.close();
  ASSERT_TRUE(out) << "cannot write " << p;
}

bool log_has_event(const std::string& stderr_text, const std::string& event) {
  for (const json& e : parse_json_lines(stderr_text))
    if (!e.is_discarded() && e.value("event", "") == event) return true;
  return false;
}

/// A temp dir with in/ (a generated cube and sphere), out/, jobs/ and a config file with JSON
/// logs and no free-space floor.
class RunOne : public ::testing::Test {
 protected:
  void SetUp() override {
    const std::string test = ::testing::UnitTest::GetInstance()->current_test_info()->name();
    dir_ = fresh_temp_dir("run-one-" + test);
    in_ = dir_ / "in";
    out_ = dir_ / "out";
    fs::create_directories(in_);
    fs::create_directories(out_);
    for (const char* shape : {"cube", "sphere"}) {
      const CommandResult r = run_bluenoise(std::string("generate ") + shape + " -o " +
                                            quoted(in_ / (std::string(shape) + ".ply")));
      ASSERT_EQ(r.exit_code, 0) << r.stderr_text;
    }
    config_ = dir_ / "service.json";
    write_bytes(config_, R"({"log_format": "json", "min_free_bytes": 0, "threads": 2})");
  }
  void TearDown() override {
    if (HasFailure())
      std::printf("[ run-one ] kept %s for inspection\n", dir_.c_str());
    else
      fs::remove_all(dir_);
  }

  /// Writes jobs/<name> (or `path` when given) and returns its path.
  fs::path write_job(const json& job, const std::string& name = "") {
    const fs::path p =
        dir_ / "jobs" / (name.empty() ? job.at("job_id").get<std::string>() + ".json" : name);
    write_bytes(p, job.dump(2) + "\n");
    return p;
  }
  /// The common flags: --config and both roots (out/ unless `out` is given).
  std::string roots(const fs::path& out = {}) const {
    return " --config " + quoted(config_) + " --input-root " + quoted(in_) + " --output-root " +
           quoted(out.empty() ? out_ : out);
  }
  CommandResult run(const std::string& args) { return run_bluenoise("run-one " + args, 120); }

  fs::path dir_, in_, out_, config_;
};

TEST_F(RunOne, GoodJobExitsZeroWithASchemaValidResultAndCliIdenticalSamples) {
  const fs::path job = write_job(make_job("good", "sphere.ply", 200, 7));
  const CommandResult r = run(quoted(job) + roots());
  ASSERT_EQ(r.exit_code, 0) << r.stderr_text;
  EXPECT_TRUE(log_has_event(r.stderr_text, "job_committed")) << r.stderr_text;

  const fs::path result_file = out_ / "good.result.json";
  ASSERT_TRUE(fs::is_regular_file(result_file));
  const auto verdicts =
      validate_json_schema(source_dir() / "config" / "result.schema.json", {result_file});
  EXPECT_EQ(verdicts.at(result_file.string()), "VALID");
  json result = read_json(result_file);
  ASSERT_TRUE(result.is_object());
  EXPECT_EQ(result.value("status", ""), "succeeded");
  EXPECT_TRUE(result["error"].is_null());
  EXPECT_EQ(result.value("job_id", ""), "good");
  EXPECT_EQ(result.value("attempt", 0), 1);
  ASSERT_EQ(result["outputs"].size(), 1u) << result.dump();
  json& output = result["outputs"][0];
  EXPECT_EQ(output.value("path", ""), "good/samples.ply");
  const std::string samples = read_file(out_ / "good" / "samples.ply");
  ASSERT_FALSE(samples.empty());
  EXPECT_EQ(output.value("bytes", std::uint64_t{0}), samples.size());
  EXPECT_EQ(output.value("sha256", ""), service::sha256_hex(samples));

  const fs::path reference = dir_ / "reference.ply";
  const CommandResult cli = run_bluenoise("sample " + quoted(in_ / "sphere.ply") +
                                          " -n 200 --seed 7 -o " + quoted(reference));
  ASSERT_EQ(cli.exit_code, 0) << cli.stderr_text;
  EXPECT_TRUE(read_file(reference) == samples)
      << "run-one's samples differ from `bluenoise sample` with the same mesh, N and seed";
}

TEST_F(RunOne, ExitCodesFollowSysexitsAndFailuresWriteAResult) {
  json wrong_type = make_job("bad", "cube.ply", 100, 1);
  wrong_type["sampling"]["target_samples"] = "100";
  CommandResult r = run(quoted(write_job(wrong_type)) + roots());
  EXPECT_EQ(r.exit_code, 65) << r.stderr_text;
  json result = read_json(out_ / "bad.result.json");
  ASSERT_TRUE(result.is_object()) << "a bad job still gets a result";
  EXPECT_EQ(result.value("status", ""), "failed");
  EXPECT_EQ(result["error"].value("code", ""), "bad_job") << result.dump();

  r = run(quoted(write_job(make_job("no-mesh", "missing.ply", 100, 1))) + roots());
  EXPECT_EQ(r.exit_code, 66) << r.stderr_text;
  result = read_json(out_ / "no-mesh.result.json");
  ASSERT_TRUE(result.is_object());
  EXPECT_EQ(result["error"].value("code", ""), "input_missing") << result.dump();

  const fs::path empty = dir_ / "jobs" / "empty.json";
  write_bytes(empty, "");
  r = run(quoted(empty) + roots());
  EXPECT_EQ(r.exit_code, 65) << r.stderr_text;
  result = read_json(out_ / "empty.result.json");
  ASSERT_TRUE(result.is_object());
  EXPECT_EQ(result["error"].value("code", ""), "not_a_job") << result.dump();

  r = run(quoted(dir_ / "jobs" / "nowhere.json") + roots());
  EXPECT_EQ(r.exit_code, 66) << "missing job file: " << r.stderr_text;
  EXPECT_NE(r.stderr_text.find("nowhere.json"), std::string::npos) << r.stderr_text;
  EXPECT_FALSE(fs::exists(out_ / "nowhere.result.json"));

  r = run(roots());
  EXPECT_EQ(r.exit_code, 64) << "no job and no manifest: " << r.stderr_text;
  const fs::path manifest = dir_ / "manifest.txt";
  write_bytes(manifest, "jobs/bad.json\n");
  r = run(quoted(dir_ / "jobs" / "bad.json") + " --manifest " + quoted(manifest) + roots());
  EXPECT_EQ(r.exit_code, 64) << "a job and a manifest: " << r.stderr_text;
}

// Failed jobs' results carry every stage the schema requires (0 where not reached).
TEST_F(RunOne, FailureResultsMatchTheResultSchema) {
  json wrong_type = make_job("bad", "cube.ply", 100, 1);
  wrong_type["sampling"]["target_samples"] = "100";
  EXPECT_EQ(run(quoted(write_job(wrong_type)) + roots()).exit_code, 65);
  EXPECT_EQ(run(quoted(write_job(make_job("no-mesh", "missing.ply", 100, 1))) + roots()).exit_code,
            66);
  const std::vector<fs::path> files = {out_ / "bad.result.json", out_ / "no-mesh.result.json"};
  const auto verdicts = validate_json_schema(source_dir() / "config" / "result.schema.json", files);
  for (const auto& [file, verdict] : verdicts) EXPECT_EQ(verdict, "VALID") << file;
}

// A missing output root is created like the folders below it (not reported as input_missing).
// outputs.mesh (relaxed, outputs.mesh_relax): the remesh is a second output with its own sha256,
// the report describes it, and the result still matches the schema.
TEST_F(RunOne, AJobWithOutputsMeshWritesTheRemeshAsASecondOutput) {
  json job = make_job("remeshed", "sphere.ply", 300, 5);
  job["outputs"]["mesh"] = "remeshed/remesh.off";
  job["outputs"]["mesh_relax"] = 3;
  const fs::path job_file = write_job(job);
  const CommandResult r = run(quoted(job_file) + roots());
  ASSERT_EQ(r.exit_code, 0) << r.stderr_text;
  const fs::path result_file = out_ / "remeshed.result.json";
  const auto verdicts =
      validate_json_schema(source_dir() / "config" / "result.schema.json", {result_file});
  EXPECT_EQ(verdicts.at(result_file.string()), "VALID");
  const json result = read_json(result_file);
  ASSERT_EQ(result["outputs"].size(), 2u) << result.dump(2);
  const json& mesh = result["outputs"][1];
  EXPECT_EQ(mesh.value("role", ""), "mesh");
  EXPECT_EQ(mesh.value("path", ""), "remeshed/remesh.off");
  const std::string bytes = read_file(out_ / "remeshed" / "remesh.off");
  ASSERT_EQ(bytes.rfind("OFF", 0), 0u) << "an OFF file, chosen by the extension";
  EXPECT_EQ(mesh.value("bytes", std::uint64_t{0}), bytes.size());
  EXPECT_EQ(mesh.value("sha256", ""), service::sha256_hex(bytes));
  const json& remesh = result["report"]["remesh"];
  ASSERT_TRUE(remesh.is_object()) << result["report"].dump(2);
  EXPECT_EQ(remesh["output"]["genus"], 0);
  EXPECT_EQ(remesh["output"]["boundary_loops"], 0);
  EXPECT_EQ(remesh["output"]["vertices"], result["report"]["samples"]["count"]);
  EXPECT_EQ(remesh["meets_guarantees"], true);
  EXPECT_EQ(result["report"]["triangulation"]["relax_iterations"], 3);
  EXPECT_GT(result["report"]["triangulation"]["relaxed_vertices"].get<int>(), 0);
  EXPECT_GT(result["timings_ms"].value("triangulate", 0.0), 0.0);
}

TEST_F(RunOne, MissingOutputRootIsCreatedLikeTheFoldersBelowIt) {
  const fs::path job = write_job(make_job("fresh-root", "cube.ply", 100, 1));
  const fs::path fresh = dir_ / "not-yet" / "out";
  const CommandResult r = run(quoted(job) + roots(fresh));
  EXPECT_EQ(r.exit_code, 0) << r.stderr_text;
  json result = read_json(fresh / "fresh-root.result.json");
  ASSERT_TRUE(result.is_object()) << r.stderr_text;
  EXPECT_EQ(result.value("status", ""), "succeeded") << result.dump();
  EXPECT_TRUE(fs::is_regular_file(fresh / "fresh-root" / "samples.ply"));
}

TEST_F(RunOne, RunningACommittedJobAgainDoesNothing) {
  const fs::path job = write_job(make_job("twice", "cube.ply", 150, 3));
  CommandResult r = run(quoted(job) + roots());
  ASSERT_EQ(r.exit_code, 0) << r.stderr_text;
  const fs::path result_file = out_ / "twice.result.json";
  const fs::path samples_file = out_ / "twice" / "samples.ply";
  const std::string result_bytes = read_file(result_file);
  const auto result_mtime = fs::last_write_time(result_file);
  const auto samples_mtime = fs::last_write_time(samples_file);
  ASSERT_FALSE(result_bytes.empty());
  std::this_thread::sleep_for(std::chrono::milliseconds(20));  // a rewrite would change mtimes

  r = run(quoted(job) + roots());
  EXPECT_EQ(r.exit_code, 0) << r.stderr_text;
  EXPECT_TRUE(log_has_event(r.stderr_text, "already_committed")) << r.stderr_text;
  EXPECT_FALSE(log_has_event(r.stderr_text, "job_started")) << r.stderr_text;
  EXPECT_EQ(read_file(result_file), result_bytes);
  EXPECT_EQ(fs::last_write_time(result_file), result_mtime);
  EXPECT_EQ(fs::last_write_time(samples_file), samples_mtime) << "the job must not run again";

  // A committed failure is final too: the same exit code, without running.
  json wrong_type = make_job("bad-twice", "cube.ply", 100, 1);
  wrong_type["sampling"]["target_samples"] = "100";
  const fs::path bad = write_job(wrong_type);
  EXPECT_EQ(run(quoted(bad) + roots()).exit_code, 65);
  const std::string bad_bytes = read_file(out_ / "bad-twice.result.json");
  r = run(quoted(bad) + roots());
  EXPECT_EQ(r.exit_code, 65) << r.stderr_text;
  EXPECT_TRUE(log_has_event(r.stderr_text, "already_committed")) << r.stderr_text;
  EXPECT_EQ(read_file(out_ / "bad-twice.result.json"), bad_bytes);
}

TEST_F(RunOne, ManifestArrayTasksPickTheirJobByIndexOrEnvironment) {
  // batch/manifest.txt lists three jobs relative to its own folder, with a comment and a blank
  // line that do not count.
  const fs::path batch = dir_ / "batch";
  const std::vector<std::string> ids = {"arr-0", "arr-1", "arr-2"};
  const std::vector<std::string> rel = {"jobs/arr-0.json", "jobs/more/arr-1.json",
                                        "jobs/arr-2.json"};
  for (std::size_t i = 0; i < ids.size(); ++i)
    write_bytes(batch / rel[i],
                make_job(ids[i], i == 1 ? "sphere.ply" : "cube.ply", 100 + 20 * i, i).dump(2));
  const fs::path manifest = batch / "manifest.txt";
  write_bytes(manifest, "# three jobs for an array of 3 tasks\n" + rel[0] + "\n\n" + rel[1] + "\n" +
                            rel[2] + "\n");
  const std::string from_manifest = "--manifest " + quoted(manifest);

  for (int i = 0; i < 3; ++i) {
    const CommandResult r = run(from_manifest + " --index " + std::to_string(i) + roots());
    EXPECT_EQ(r.exit_code, 0) << "index " << i << ": " << r.stderr_text;
  }
  for (const std::string& id : ids) {
    json result = read_json(out_ / (id + ".result.json"));
    ASSERT_TRUE(result.is_object()) << id;
    EXPECT_EQ(result.value("status", ""), "succeeded") << id;
    EXPECT_TRUE(fs::is_regular_file(out_ / id / "samples.ply")) << id;
  }

  // The index from the environment (set for the child only), each into its own output root so
  // that the job it picked is the only result there.
  struct EnvCase {
    std::string env, out, expected;
  };
  const std::vector<EnvCase> cases = {
      {"JOB_COMPLETION_INDEX=1", "out-k8s", "arr-1"},
      {"SLURM_ARRAY_TASK_ID=2", "out-slurm", "arr-2"},
      {"JOB_COMPLETION_INDEX=0 SLURM_ARRAY_TASK_ID=2", "out-both", "arr-0"},  // Kubernetes first
  };
  for (const EnvCase& c : cases) {
    const fs::path out = dir_ / c.out;
    fs::create_directories(out);
    const CommandResult r = run_bluenoise_env(c.env, "run-one " + from_manifest + roots(out));
    EXPECT_EQ(r.exit_code, 0) << c.env << ": " << r.stderr_text;
    std::vector<std::string> results;
    for (const std::string& f : list_dir(out))
      if (f.ends_with(".result.json")) results.push_back(f);
    EXPECT_EQ(results, std::vector<std::string>{c.expected + ".result.json"}) << c.env;
  }

  const CommandResult past_end = run(from_manifest + " --index 3" + roots());
  EXPECT_EQ(past_end.exit_code, 64) << past_end.stderr_text;
  EXPECT_NE(past_end.stderr_text.find(manifest.string()), std::string::npos)
      << "the message must name the manifest: " << past_end.stderr_text;
  const CommandResult no_index = run_bluenoise_env("-u JOB_COMPLETION_INDEX -u SLURM_ARRAY_TASK_ID",
                                                   "run-one " + from_manifest + roots());
  EXPECT_EQ(no_index.exit_code, 64) << "no --index and no index variable: " << no_index.stderr_text;
}

}  // namespace
}  // namespace bluenoise::testing
