// SPDX-License-Identifier: MIT
// `bluenoise run-one` as a real process: one job per process for Kubernetes Indexed Jobs and
// Slurm arrays. Exit codes (sysexits; 124 for a timeout), the result next to the outputs, no
// second run after a commit or while another run holds the job, manifests picked by --index or
// the running engine's variable, errors as JSON log lines.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "bluenoise/service/failure.h"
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

/// The JSON log lines of `stderr_text` with this event.
std::vector<json> events(const std::string& stderr_text, const std::string& event) {
  std::vector<json> found;
  for (const json& e : parse_json_lines(stderr_text))
    if (!e.is_discarded() && e.value("event", "") == event) found.push_back(e);
  return found;
}
bool log_has_event(const std::string& stderr_text, const std::string& event) {
  return !events(stderr_text, event).empty();
}
/// The *.result.json names in `dir`, sorted.
std::vector<std::string> result_files(const fs::path& dir) {
  std::vector<std::string> results;
  for (const std::string& f : list_dir(dir))
    if (f.ends_with(".result.json")) results.push_back(f);
  return results;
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
  // The remesh's progress lines reach the log as job_progress events, the first one its start.
  bool progress = false;
  for (const json& e : parse_json_lines(r.stderr_text))
    if (!e.is_discarded() && e.value("event", "") == "job_progress") {
      EXPECT_EQ(e.value("job", ""), "remeshed.json") << e.dump();
      progress = progress || e.value("message", "").rfind("remesh: the dual of ", 0) == 0;
    }
  EXPECT_TRUE(progress) << r.stderr_text;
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
  // The running engine's variable wins: sbatch exports the submitter's environment, so a stray
  // JOB_COMPLETION_INDEX may reach a Slurm task (SLURM_JOB_ID set), and the other way round a
  // pod has KUBERNETES_SERVICE_HOST. No engine recognisable: the two must agree.
  const std::string no_engine = "-u SLURM_JOB_ID -u KUBERNETES_SERVICE_HOST ";
  struct EnvCase {
    std::string env, out, expected;
  };
  const std::vector<EnvCase> cases = {
      {no_engine + "-u SLURM_ARRAY_TASK_ID JOB_COMPLETION_INDEX=1", "out-k8s", "arr-1"},
      {no_engine + "-u JOB_COMPLETION_INDEX SLURM_ARRAY_TASK_ID=2", "out-slurm", "arr-2"},
      {no_engine + "JOB_COMPLETION_INDEX=1 SLURM_ARRAY_TASK_ID=1", "out-agree", "arr-1"},
      {"-u KUBERNETES_SERVICE_HOST SLURM_JOB_ID=77 SLURM_ARRAY_TASK_ID=2 JOB_COMPLETION_INDEX=0",
       "out-in-slurm", "arr-2"},
      {"-u SLURM_JOB_ID KUBERNETES_SERVICE_HOST=10.0.0.1 JOB_COMPLETION_INDEX=0 "
       "SLURM_ARRAY_TASK_ID=2",
       "out-in-k8s", "arr-0"},
  };
  for (const EnvCase& c : cases) {
    const fs::path out = dir_ / c.out;
    fs::create_directories(out);
    const CommandResult r = run_bluenoise_env(c.env, "run-one " + from_manifest + roots(out));
    EXPECT_EQ(r.exit_code, 0) << c.env << ": " << r.stderr_text;
    EXPECT_EQ(result_files(out), std::vector<std::string>{c.expected + ".result.json"}) << c.env;
  }
  struct BadEnv {
    std::string env, says;
  };
  const std::vector<BadEnv> refused = {
      {no_engine + "JOB_COMPLETION_INDEX=0 SLURM_ARRAY_TASK_ID=2", "disagree"},
      {"-u SLURM_ARRAY_TASK_ID SLURM_JOB_ID=78 JOB_COMPLETION_INDEX=0", "not an array task"},
      {no_engine + "-u SLURM_ARRAY_TASK_ID JOB_COMPLETION_INDEX=-1", "JOB_COMPLETION_INDEX"},
  };
  for (const BadEnv& c : refused) {
    const fs::path out = dir_ / "out-refused";
    const CommandResult r = run_bluenoise_env(c.env, "run-one " + from_manifest + roots(out));
    EXPECT_EQ(r.exit_code, 64) << c.env << ": " << r.stderr_text;
    EXPECT_NE(r.stderr_text.find(c.says), std::string::npos) << c.env << ": " << r.stderr_text;
    EXPECT_EQ(result_files(out), std::vector<std::string>{}) << c.env;
  }
  // --index -1 is an error, not "no --index" (which would fall back to the environment).
  const fs::path out_negative = dir_ / "out-negative";
  const CommandResult negative =
      run_bluenoise_env(no_engine + "JOB_COMPLETION_INDEX=0",
                        "run-one " + from_manifest + " --index -1" + roots(out_negative));
  EXPECT_EQ(negative.exit_code, 64) << negative.stderr_text;
  EXPECT_NE(negative.stderr_text.find("--index -1"), std::string::npos) << negative.stderr_text;
  EXPECT_EQ(result_files(out_negative), std::vector<std::string>{});

  const CommandResult past_end = run(from_manifest + " --index 3" + roots());
  EXPECT_EQ(past_end.exit_code, 64) << past_end.stderr_text;
  EXPECT_NE(past_end.stderr_text.find(manifest.string()), std::string::npos)
      << "the message must name the manifest: " << past_end.stderr_text;
  const CommandResult no_index =
      run_bluenoise_env(no_engine + "-u JOB_COMPLETION_INDEX -u SLURM_ARRAY_TASK_ID",
                        "run-one " + from_manifest + roots());
  EXPECT_EQ(no_index.exit_code, 64) << "no --index and no index variable: " << no_index.stderr_text;
}

// One --result shared by two jobs (an array with a fixed --result) would keep the first job's
// result and report the second as committed; the second is refused instead.
TEST_F(RunOne, AResultFileHoldingAnotherJobsResultIsRefused) {
  const fs::path shared = dir_ / "shared.result.json";
  const fs::path first = write_job(make_job("first", "cube.ply", 100, 1));
  const fs::path second = write_job(make_job("second", "cube.ply", 120, 2));
  CommandResult r = run(quoted(first) + " --result " + quoted(shared) + roots());
  ASSERT_EQ(r.exit_code, 0) << r.stderr_text;
  const std::string committed = read_file(shared);

  r = run(quoted(second) + " --result " + quoted(shared) + roots());
  EXPECT_EQ(r.exit_code, 64) << r.stderr_text;
  const std::vector<json> failed = events(r.stderr_text, "run_one_failed");
  ASSERT_EQ(failed.size(), 1u) << r.stderr_text;
  const std::string message = failed[0].value("message", "");
  EXPECT_NE(message.find(shared.string()), std::string::npos) << message;
  EXPECT_NE(message.find("'first'"), std::string::npos) << message;
  EXPECT_FALSE(log_has_event(r.stderr_text, "job_started")) << r.stderr_text;
  EXPECT_FALSE(fs::exists(out_ / "second" / "samples.ply"));
  EXPECT_EQ(read_file(shared), committed);
  // The first job run again still finds its own result.
  EXPECT_EQ(run(quoted(first) + " --result " + quoted(shared) + roots()).exit_code, 0);
}

// A timeout is final (retrying the same job with the same limit cannot help): exit 124, not
// 75, a committed "timeout" result, and the Kubernetes pod-failure policy stops on it.
TEST_F(RunOne, ATimeoutExitsWithItsOwnNonRetryableCode) {
  json job = make_job("slow", "sphere.ply", 50000, 1);  // far beyond 0.05 s, within memory
  job["limits"] = {{"timeout_s", 0.05}};
  const fs::path job_file = write_job(job);
  CommandResult r = run(quoted(job_file) + roots());
  EXPECT_EQ(r.exit_code, 124) << r.stderr_text;
  const fs::path result_file = out_ / "slow.result.json";
  const json result = read_json(result_file);
  ASSERT_TRUE(result.is_object()) << r.stderr_text;
  EXPECT_EQ(result["error"].value("code", ""), "timeout") << result.dump();
  EXPECT_EQ(validate_json_schema(source_dir() / "config" / "result.schema.json", {result_file})
                .at(result_file.string()),
            "VALID");
  r = run(quoted(job_file) + roots());
  EXPECT_EQ(r.exit_code, 124) << "a committed timeout is final: " << r.stderr_text;
  EXPECT_TRUE(log_has_event(r.stderr_text, "already_committed")) << r.stderr_text;

  // docker/array/k8s-indexed-job.yaml: FailIndex lists exactly the exit codes of the kinds a
  // retry cannot help (and 64, a bad command line).
  const std::string yaml = read_file(source_dir() / "docker" / "array" / "k8s-indexed-job.yaml");
  const std::size_t at = yaml.find("values: [");
  ASSERT_NE(at, std::string::npos) << "no onExitCodes values in the Kubernetes Job";
  std::set<int> listed;
  std::istringstream values(yaml.substr(at + 9, yaml.find(']', at) - at - 9));
  for (std::string item; std::getline(values, item, ',');) listed.insert(std::stoi(item));
  std::set<int> final_codes = {64};
  for (service::FailureKind k :
       {service::FailureKind::NotAJob, service::FailureKind::BadJob, service::FailureKind::BadMesh,
        service::FailureKind::InputMissing, service::FailureKind::CannotCreateOutput,
        service::FailureKind::Io, service::FailureKind::DiskFull,
        service::FailureKind::InputChanged, service::FailureKind::Timeout,
        service::FailureKind::Poison, service::FailureKind::Internal})
    if (!service::retryable(k)) final_codes.insert(service::exit_code(k));
  EXPECT_EQ(listed, final_codes);
  EXPECT_EQ(listed.count(75), 0u) << "75 means retry";
}

// Two runs of one job at once (a requeue while the first still runs, two arrays over one
// manifest): the job lock lets one run; the other waits and finds its result.
TEST_F(RunOne, TwoRunsOfOneJobAtOnceRunItOnce) {
  const fs::path job = write_job(make_job("both", "sphere.ply", 20000, 4));
  const fs::path err_a = dir_ / "a.err", err_b = dir_ / "b.err";
  const std::string run_one = quoted(bluenoise_binary()) + " run-one " + quoted(job) + roots();
  const fs::path script = dir_ / "both.sh";
  write_bytes(script, run_one + " 2>" + quoted(err_a) + " &\n" + run_one + " 2>" + quoted(err_b) +
                          " &\ns=0\nwait %1 || s=$?\nwait %2 || s=$((s + $?))\nexit $s\n");
  EXPECT_EQ(std::system(("bash " + quoted(script)).c_str()), 0);
  const std::string a = read_file(err_a), b = read_file(err_b);
  EXPECT_EQ(events(a, "job_started").size() + events(b, "job_started").size(), 1u) << "A:\n"
                                                                                   << a << "B:\n"
                                                                                   << b;
  EXPECT_EQ(events(a, "job_committed").size() + events(b, "job_committed").size(), 1u);
  EXPECT_EQ(events(a, "already_committed").size() + events(b, "already_committed").size(), 1u);
  const json result = read_json(out_ / "both.result.json");
  ASSERT_TRUE(result.is_object());
  EXPECT_EQ(result["outputs"][0].value("sha256", ""),
            service::sha256_hex(read_file(out_ / "both" / "samples.ply")));
}

// Temp files a killed run left next to the job's outputs and result are removed by the next
// run of that job (under its lock); other jobs' temp files are not touched.
TEST_F(RunOne, StaleTempFilesOfTheJobAreRemoved) {
  const fs::path job = write_job(make_job("swept", "cube.ply", 100, 1));
  const std::vector<fs::path> stale = {out_ / ".swept.result.json.tmp-99999-0",
                                       out_ / "swept" / ".samples.ply.tmp-99999-3"};
  const fs::path other = out_ / ".other.result.json.tmp-99999-1";
  for (const fs::path& p : stale) write_bytes(p, "partial");
  write_bytes(other, "partial");
  const CommandResult r = run(quoted(job) + roots());
  ASSERT_EQ(r.exit_code, 0) << r.stderr_text;
  for (const fs::path& p : stale) EXPECT_FALSE(entry_exists(p)) << p;
  EXPECT_TRUE(entry_exists(other)) << "another job's temp file";
  const std::vector<json> removed = events(r.stderr_text, "temp_files_removed");
  ASSERT_EQ(removed.size(), 1u) << r.stderr_text;
  EXPECT_EQ(removed[0].value("count", 0), 2);
}

// `threads` of --config bounds oneTBB as it does for `serve` (0: every core).
TEST_F(RunOne, ThreadsFromTheConfigurationBoundTheJob) {
  const fs::path job = write_job(make_job("one-thread", "cube.ply", 100, 1));
  write_bytes(config_, R"({"log_format": "json", "min_free_bytes": 0, "threads": 1})");
  CommandResult r = run(quoted(job) + roots());
  ASSERT_EQ(r.exit_code, 0) << r.stderr_text;
  std::vector<json> started = events(r.stderr_text, "job_started");
  ASSERT_EQ(started.size(), 1u) << r.stderr_text;
  EXPECT_EQ(started[0].value("threads", 0), 1) << r.stderr_text;

  write_bytes(config_, R"({"log_format": "json", "min_free_bytes": 0, "threads": 0})");
  r = run(quoted(write_job(make_job("all-cores", "cube.ply", 100, 1))) + roots());
  ASSERT_EQ(r.exit_code, 0) << r.stderr_text;
  started = events(r.stderr_text, "job_started");
  ASSERT_EQ(started.size(), 1u) << r.stderr_text;
  EXPECT_EQ(started[0].value("threads", 0),
            static_cast<int>(std::max(1u, std::thread::hardware_concurrency())));
}

// What stops run-one before a job starts is a JSON log line like the rest, naming the cause.
TEST_F(RunOne, ErrorsBeforeTheJobStartsAreJsonLogLines) {
  struct Case {
    std::string args;
    int exit_code;
    std::string names;
  };
  const std::vector<Case> cases = {
      {quoted(dir_ / "jobs" / "nowhere.json") + roots(), 66, "nowhere.json"},
      {"--manifest " + quoted(dir_ / "no-manifest.txt") + " --index 0" + roots(), 66,
       "no-manifest.txt"},
      {roots(), 64, "--manifest"},
      {quoted(dir_ / "jobs" / "x.json") + " --config " + quoted(dir_ / "no-config.json"), 66,
       "no-config.json"},
  };
  for (const Case& c : cases) {
    const CommandResult r = run(c.args);
    EXPECT_EQ(r.exit_code, c.exit_code) << c.args << ": " << r.stderr_text;
    const std::vector<json> lines = parse_json_lines(r.stderr_text);
    ASSERT_FALSE(lines.empty()) << c.args;
    for (const json& line : lines) EXPECT_FALSE(line.is_discarded()) << r.stderr_text;
    const std::vector<json> failed = events(r.stderr_text, "run_one_failed");
    ASSERT_EQ(failed.size(), 1u) << r.stderr_text;
    EXPECT_EQ(failed[0].value("exit_code", 0), c.exit_code);
    EXPECT_EQ(failed[0].value("level", ""), "error");
    EXPECT_NE(failed[0].value("message", "").find(c.names), std::string::npos) << r.stderr_text;
  }
}

// docker/array/run-array-locally.sh runs every index even when one fails, and then exits
// non-zero.
TEST_F(RunOne, TheLocalArrayScriptRunsEveryTaskPastAFailure) {
  const fs::path array = dir_ / "array";
  write_bytes(array / "jobs" / "ok-0.json", make_job("ok-0", "cube.ply", 100, 1).dump());
  json bad = make_job("bad-1", "cube.ply", 100, 1);
  bad["sampling"]["target_samples"] = "many";
  write_bytes(array / "jobs" / "bad-1.json", bad.dump());
  write_bytes(array / "jobs" / "ok-2.json", make_job("ok-2", "sphere.ply", 100, 2).dump());
  write_bytes(array / "manifest.txt", "jobs/ok-0.json\njobs/bad-1.json\njobs/ok-2.json\n");
  fs::copy(in_, array / "meshes");
  const std::string cmd = "bash " +
                          quoted(source_dir() / "docker" / "array" / "run-array-locally.sh") + " " +
                          quoted(bluenoise_binary()) + " " + quoted(array) + " >" +
                          quoted(dir_ / "array.out") + " 2>&1";
  const int status = std::system(cmd.c_str());
  EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) != 0)
      << "a failed task makes the script fail: " << read_file(dir_ / "array.out");
  EXPECT_EQ(result_files(array / "outputs"),
            (std::vector<std::string>{"bad-1.result.json", "ok-0.result.json", "ok-2.result.json"}))
      << read_file(dir_ / "array.out");
}

}  // namespace
}  // namespace bluenoise::testing
