// SPDX-License-Identifier: MIT
// `bluenoise serve` as a real process on a real spool (docs/design.md §5): discovery, claims,
// commits, bad input of every kind, recovery of dead instances' claims, SIGTERM drain, timeouts,
// healthcheck, --poll and the JSON log. Every wait has a time limit and fails with the log tail.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <unistd.h>

#include <chrono>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <set>
#include <string>
#include <thread>
#include <vector>

#include "bluenoise/service/sha256.h"
#include "bluenoise/service/spool.h"
#include "cli_runner.h"
#include "service_harness.h"
#include "test_support.h"

namespace bluenoise::testing {
namespace {

namespace fs = std::filesystem;
using json = nlohmann::json;
using Clock = std::chrono::steady_clock;
using Strings = std::vector<std::string>;

fs::path result_schema() { return source_dir() / "config" / "result.schema.json"; }

void write_bytes(const fs::path& p, const std::string& contents) {
  std::ofstream out(p, std::ios::binary | std::ios::trunc);
  out << contents;
  out.close();
  ASSERT_TRUE(out) << "cannot write " << p;
}

/// Every file must be VALID against config/result.schema.json (one python3 run for all).
void expect_schema_valid(const std::vector<fs::path>& files) {
  if (files.empty()) return;
  const std::map<std::string, std::string> verdicts = validate_json_schema(result_schema(), files);
  for (const auto& [file, verdict] : verdicts) EXPECT_EQ(verdict, "VALID") << file;
}

/// The outputs a succeeded result lists exist with the bytes and sha256 it gives.
void expect_outputs_match_result(const ServiceHarness& h, const json& result,
                                 const std::string& name) {
  ASSERT_TRUE(result.is_object()) << name;
  ASSERT_TRUE(result.contains("outputs") && result["outputs"].is_array()) << name;
  ASSERT_EQ(result["outputs"].size(), 1u) << name << ": " << result.dump();
  const json& out = result["outputs"][0];
  EXPECT_EQ(out.value("role", ""), "samples") << name;
  const fs::path file = h.output_root() / out.value("path", "");
  ASSERT_TRUE(fs::is_regular_file(file)) << name << ": " << file;
  const std::string bytes = read_file(file);
  EXPECT_EQ(out.value("bytes", std::uint64_t{0}), bytes.size()) << name;
  EXPECT_EQ(fs::file_size(file), bytes.size()) << name;
  EXPECT_EQ(out.value("sha256", ""), service::sha256_hex(bytes)) << name;
}

/// Waits for the first status.json: the service has started and scanned its inbox.
bool wait_until_serving(ServiceHarness& h) {
  return h.wait_for([&] { return h.log_has("serving") && fs::exists(h.dir("status.json")); }, 30,
                    "the service to start (log event 'serving' and status.json)");
}

TEST(Service, JobsInTheInboxBeforeStartAreAllProcessed) {
  ServiceHarness h("service-prestart");
  h.generate_mesh("cube", "cube.ply");
  h.generate_mesh("sphere", "sphere.ply");
  h.generate_mesh("torus", "meshes/torus.ply");
  struct Job {
    std::string id, mesh;
    std::size_t n;
    std::uint64_t seed;
  };
  const std::vector<Job> jobs = {{"pre-1", "cube.ply", 100, 1},
                                 {"pre-2", "sphere.ply", 200, 2},
                                 {"pre-3", "meshes/torus.ply", 300, 3},
                                 {"pre-4", "cube.ply", 250, 4},
                                 {"pre-5", "sphere.ply", 150, 5}};
  h.make_layout();
  Strings names;
  for (const Job& j : jobs) {
    h.submit(make_job(j.id, j.mesh, j.n, j.seed));
    names.push_back(j.id + ".json");
  }
  h.start();
  ASSERT_TRUE(h.wait_for_terminal(names, 60));

  std::vector<fs::path> results;
  for (const Job& j : jobs) {
    const std::string name = j.id + ".json";
    EXPECT_EQ(h.locations(name), Strings{"done"}) << name;
    json r = h.result(name);
    ASSERT_TRUE(r.is_object()) << name;
    EXPECT_EQ(r.value("status", ""), "succeeded") << name << ": " << r.dump();
    EXPECT_TRUE(r["error"].is_null()) << name;
    EXPECT_EQ(r.value("job_id", ""), j.id);
    EXPECT_EQ(r.value("attempt", 0), 1) << name;
    EXPECT_GT(r["report"]["samples"].value("count", 0), 0) << name;
    EXPECT_EQ(r["outputs"][0].value("path", ""), j.id + "/samples.ply");
    expect_outputs_match_result(h, r, name);
    results.push_back(h.result_path(name));
  }
  expect_schema_valid(results);
  EXPECT_TRUE(h.alive());
  EXPECT_EQ(h.stop(SIGTERM), 0);
}

TEST(Service, InboxEntriesThatAreNotJobsAreIgnoredOrRejectedWithoutBlocking) {
  ServiceHarness h("service-odd-entries");
  h.generate_mesh("cube", "cube.ply");
  h.start();
  ASSERT_TRUE(wait_until_serving(h));

  const fs::path inbox = h.dir("inbox");
  // A producer's staging file (dot-file) and a folder: ignored, left as they are.
  const std::string partial = R"({"schema_version": 1, "job_id": "part)";
  write_bytes(inbox / ".part.json", partial);
  fs::create_directory(inbox / "folder.json");
  write_bytes(inbox / "folder.json" / "inner.json",
              make_job("inner", "cube.ply", 100, 1).dump() + "\n");
  // A FIFO: opening it for reading would block without a writer.
  ASSERT_EQ(::mkfifo((inbox / "pipe.json").c_str(), 0644), 0);
  // A symlink to a job file outside the spool: rejected as a link, never followed.
  const fs::path outside = h.root() / "outside.json";
  const std::string outside_text = make_job("link", "cube.ply", 100, 1).dump(2) + "\n";
  write_bytes(outside, outside_text);
  fs::create_symlink(outside, inbox / "link.json");
  // A regular file whose name is not <job_id>.json.
  h.drop("notes.txt", "remember the milk\n");
  // And a valid job after all of them.
  h.submit(make_job("good", "cube.ply", 150, 1));

  ASSERT_TRUE(h.wait_for_terminal({"pipe.json", "link.json", "notes.txt", "good.json"}, 30));
  EXPECT_EQ(h.locations("good.json"), Strings{"done"});
  EXPECT_EQ(h.result("good.json").value("status", ""), "succeeded");
  for (const std::string name : {"pipe.json", "link.json", "notes.txt"}) {
    EXPECT_EQ(h.locations(name), Strings{"rejected"}) << name;
    json r = h.result(name);
    ASSERT_TRUE(r.is_object()) << name;
    EXPECT_EQ(r.value("status", ""), "rejected") << name;
    EXPECT_EQ(r["error"].value("code", ""), "not_a_job") << name << ": " << r.dump();
    EXPECT_FALSE(r["error"].value("message", "").empty()) << name;
  }

  struct stat st {};
  ASSERT_EQ(::lstat(h.dir("rejected/pipe.json").c_str(), &st), 0);
  EXPECT_TRUE(S_ISFIFO(st.st_mode)) << "the FIFO is moved as it is";
  ASSERT_EQ(::lstat(h.dir("rejected/link.json").c_str(), &st), 0);
  EXPECT_TRUE(S_ISLNK(st.st_mode)) << "the link itself is moved, not its target";
  EXPECT_EQ(fs::read_symlink(h.dir("rejected/link.json")), outside);
  EXPECT_EQ(read_file(outside), outside_text) << "the link's target must not change";
  EXPECT_FALSE(entry_exists(h.output_root() / "link")) << "the linked job must not run";
  EXPECT_EQ(read_file(h.dir("rejected/notes.txt")), "remember the milk\n");

  // The scan that found the FIFO (created after them) listed these too: still untouched.
  EXPECT_EQ(h.locations(".part.json"), Strings{"inbox"});
  EXPECT_EQ(read_file(inbox / ".part.json"), partial);
  EXPECT_TRUE(fs::is_directory(inbox / "folder.json"));
  EXPECT_TRUE(fs::is_regular_file(inbox / "folder.json" / "inner.json"));
  EXPECT_FALSE(entry_exists(h.result_path(".part.json")));
  EXPECT_FALSE(entry_exists(h.result_path("folder.json")));
  EXPECT_TRUE(h.alive());
  EXPECT_EQ(h.stop(SIGTERM), 0);
}

// A 255-byte inbox name (the longest a file name can be) is claimed under its shortened spool
// name and rejected as not_a_job at once; it never stalls the claims of the jobs around it
// (each waited 5 s per retry of the long name while its result name was over NAME_MAX).
TEST(Service, A255ByteInboxNameIsRejectedAtOnceAndDelaysNoOtherJob) {
  ServiceHarness h("service-long-name");
  h.generate_mesh("cube", "cube.ply");
  h.start();
  ASSERT_TRUE(wait_until_serving(h));
  const std::string long_name = std::string(250, 'L') + ".json";
  ASSERT_EQ(long_name.size(), 255u);
  const std::string short_name = service::spool_name(long_name);
  ASSERT_LE(short_name.size(), service::kMaxSpoolNameBytes);
  // Written under a short name beside the spool, then renamed in (a producer's staging file
  // name would be over NAME_MAX).
  auto drop_long = [&](const std::string& name, const std::string& contents) {
    const fs::path staged = h.root() / "long.staged";
    write_bytes(staged, contents);
    fs::rename(staged, h.dir("inbox") / name);
  };
  drop_long(long_name, make_job("long", "cube.ply", 100, 1).dump() + "\n");
  ASSERT_TRUE(h.wait_for_terminal({short_name}, 10));
  EXPECT_EQ(h.locations(short_name), Strings{"rejected"});
  const json rejected = h.result(short_name);
  ASSERT_TRUE(rejected.is_object());
  EXPECT_EQ(rejected["error"].value("code", ""), "not_a_job") << rejected.dump();
  EXPECT_TRUE(h.locations(long_name).empty()) << "the long name left the inbox";

  // Jobs one after another, a second long name dropped beside each: no claim waits for it.
  for (int i = 0; i < 3; ++i) {
    const std::string id = "after-" + std::to_string(i);
    drop_long(std::string(249, static_cast<char>('a' + i)) + "x.json", "{}\n");
    h.submit(make_job(id, "cube.ply", 100, static_cast<std::uint64_t>(i)));
    ASSERT_TRUE(h.wait_for_terminal({id + ".json"}, 20));
    const json r = h.result(id + ".json");
    ASSERT_TRUE(r.is_object()) << id;
    EXPECT_EQ(r.value("status", ""), "succeeded") << r.dump();
    EXPECT_LT(r["timings_ms"].value("queue_wait", 1e9), 1000.0) << id << ": " << r.dump();
  }
  EXPECT_FALSE(h.log_has("job_deferred")) << "nothing is deferred\n" << h.log_tail();
  EXPECT_TRUE(h.alive());
  EXPECT_EQ(h.stop(SIGTERM), 0);
}

struct BadJob {
  std::string name;      // file name in the inbox
  std::string contents;  // the job file's bytes
  std::string folder;    // expected terminal folder
  std::string code;      // expected error.code
};

std::string replace_once(std::string text, const std::string& from, const std::string& to) {
  const std::size_t at = text.find(from);
  if (at != std::string::npos) text.replace(at, from.size(), to);
  return text;
}

std::vector<BadJob> bad_job_table(const fs::path& input_root) {
  const auto job = [](const std::string& id) { return make_job(id, "cube.ply", 100, 1); };
  std::vector<BadJob> table;
  const auto rejected = [&](const std::string& name, std::string contents) {
    table.push_back({name, std::move(contents), "rejected", "not_a_job"});
  };
  const auto failed = [&](const std::string& name, const json& j, const std::string& code) {
    table.push_back({name, j.dump(2) + "\n", "failed", code});
  };

  rejected("empty.json", "");
  const std::string whole = job("truncated").dump();
  rejected("truncated.json", whole.substr(0, whole.size() / 2));
  std::string binary;
  for (int i = 0; i < 4096; ++i) binary += static_cast<char>((i * 131 + 7) % 256);
  rejected("binary.json", binary);
  rejected("bad-utf8.json", replace_once(job("bad-utf8").dump(), "cube.ply", "cube\xC3\x28.ply"));
  rejected("brackets.json", std::string(600 * 1024, '['));
  rejected("deep.json", std::string(1000, '[') + std::string(1000, ']'));
  std::string array = "[";  // a JSON array holding a job: valid JSON, not a job
  array += job("array").dump();
  array += "]";
  rejected("array.json", array);

  table.push_back({"dup-keys.json",
                   replace_once(job("dup-keys").dump(), "{", R"({"schema_version":1,)"), "failed",
                   "bad_job"});
  json wrong_type = job("wrong-type");
  wrong_type["sampling"]["target_samples"] = "100";
  failed("wrong-type.json", wrong_type, "bad_job");
  json zero_n = job("zero-n");
  zero_n["sampling"]["target_samples"] = 0;
  failed("zero-n.json", zero_n, "bad_job");
  json unknown = job("unknown-key");
  unknown["priority"] = 5;
  failed("unknown-key.json", unknown, "bad_job");
  json unknown_nested = job("unknown-nested");
  unknown_nested["sampling"]["quality"] = "high";
  failed("unknown-nested.json", unknown_nested, "bad_job");
  failed("mismatch.json", job("other-id"), "bad_job");
  json dotdot = job("dotdot");
  dotdot["input"]["mesh"] = "../x.ply";
  failed("dotdot.json", dotdot, "bad_job");
  json absolute = job("absolute");
  absolute["input"]["mesh"] = (input_root / "cube.ply").string();
  failed("absolute.json", absolute, "bad_job");
  json out_dotdot = job("out-dotdot");
  out_dotdot["outputs"]["samples"] = "../escaped.ply";
  failed("out-dotdot.json", out_dotdot, "bad_job");
  json via_link = job("via-link");
  via_link["input"]["mesh"] = "link.ply";  // a symlink inside the input root
  failed("via-link.json", via_link, "bad_job");
  json missing = job("no-mesh");
  missing["input"]["mesh"] = "missing.ply";
  failed("no-mesh.json", missing, "input_missing");
  json not_a_file = job("mesh-dir");
  not_a_file["input"]["mesh"] = "subdir";
  failed("mesh-dir.json", not_a_file, "bad_mesh");
  json garbage = job("garbage-mesh");
  garbage["input"]["mesh"] = "garbage.ply";
  failed("garbage-mesh.json", garbage, "bad_mesh");
  return table;
}

/// Drops every entry of `table` into the running service, then a good job; checks each ends where
/// expected with the expected code, and that the service is still serving.
void run_bad_job_table(ServiceHarness& h, const std::vector<BadJob>& table) {
  h.start();
  ASSERT_TRUE(wait_until_serving(h));
  Strings names;
  for (const BadJob& b : table) {
    h.drop(b.name, b.contents);
    names.push_back(b.name);
  }
  ASSERT_TRUE(h.wait_for_terminal(names, 60));
  h.submit(make_job("good-after", "cube.ply", 120, 9));
  ASSERT_TRUE(h.wait_for_terminal({"good-after.json"}, 30));

  for (const BadJob& b : table) {
    EXPECT_EQ(h.locations(b.name), Strings{b.folder}) << b.name;
    json r = h.result(b.name);
    ASSERT_TRUE(r.is_object()) << b.name << ": no readable result";
    if (b.folder == "done") {
      EXPECT_EQ(r.value("status", ""), "succeeded") << b.name << ": " << r.dump();
      expect_outputs_match_result(h, r, b.name);
      continue;
    }
    EXPECT_EQ(r.value("status", ""), b.folder == "rejected" ? "rejected" : "failed") << b.name;
    ASSERT_TRUE(r["error"].is_object()) << b.name << ": " << r.dump();
    EXPECT_EQ(r["error"].value("code", ""), b.code) << b.name << ": " << r["error"].dump();
    EXPECT_FALSE(r["error"].value("message", "").empty()) << b.name;
    EXPECT_FALSE(r["error"].value("retryable", true)) << b.name;
    EXPECT_TRUE(r["outputs"].empty()) << b.name;
  }
  EXPECT_EQ(h.locations("good-after.json"), Strings{"done"});
  EXPECT_EQ(h.result("good-after.json").value("status", ""), "succeeded");
  EXPECT_FALSE(entry_exists(h.root() / "escaped.ply"));
  EXPECT_TRUE(h.alive()) << "the service must survive every bad job";
  EXPECT_EQ(h.stop(SIGTERM), 0);
}

TEST(Service, BadJobFilesEndInFailedOrRejectedWithTheirErrorCode) {
  ServiceHarness h("service-bad-jobs");
  h.generate_mesh("cube", "cube.ply");
  fs::create_symlink(h.input_root() / "cube.ply", h.input_root() / "link.ply");
  fs::create_directory(h.input_root() / "subdir");
  write_bytes(h.input_root() / "garbage.ply", "ply\nformat binary_little_endian 1.0\nnonsense\n");
  run_bad_job_table(h, bad_job_table(h.input_root()));
}

TEST(Service, BrokenSharedMeshesFailAsBadMeshAndRepairableOnesSucceed) {
  BLUENOISE_REQUIRE_SHARED_MESHES();
  // /work/shared/meshes/SOURCES.md, "Bad / degenerate inputs": the files that cannot be sampled
  // fail with bad_mesh; the ones the repair stage fixes (duplicate faces, coincident vertices,
  // geometric non-manifold edges) are sampled, as `bluenoise sample` does with them.
  const std::map<std::string, std::string> expected = {
      {"bad_invalid.off", "bad_mesh"},        // malformed OFF: cannot be parsed
      {"bad_points_only.ply", "bad_mesh"},    // no faces
      {"bad_degtri_single.off", "bad_mesh"},  // one zero-area triangle: nothing to sample
      {"bad_degenerated.obj", ""},            // duplicate faces: repaired
      {"bad_degtri_nullface.off", ""},        // coincident vertices: repaired
      {"bad_nm_edges_simple.off", ""},        // geometric non-manifold edge: repaired
  };
  ServiceHarness h("service-shared-bad");
  h.generate_mesh("cube", "cube.ply");
  std::vector<BadJob> table;
  std::set<std::string> seen;
  for (const std::string& file : list_dir(shared_mesh_dir())) {
    if (!file.starts_with("bad_")) continue;
    seen.insert(file);
    const auto it = expected.find(file);
    if (it == expected.end()) {
      ADD_FAILURE() << "new broken mesh " << file << " in " << shared_mesh_dir()
                    << ": add its expected outcome to this test";
      continue;
    }
    fs::copy_file(shared_mesh_dir() / file, h.input_root() / file);
    const std::string id = "shared-" + file;
    json j = make_job(id, file, 200, 1);
    table.push_back(
        {id + ".json", j.dump(2) + "\n", it->second.empty() ? "done" : "failed", it->second});
  }
  for (const auto& [file, code] : expected) EXPECT_TRUE(seen.count(file)) << file << " is missing";
  ASSERT_FALSE(table.empty());
  run_bad_job_table(h, table);
}

// Results of jobs that did not succeed (including not_a_job files settled without running,
// poison and timeouts) match config/result.schema.json too.
TEST(Service, FailureResultsMatchTheResultSchema) {
  ServiceHarness h("service-failure-schema");
  h.generate_mesh("cube", "cube.ply");
  h.start();
  ASSERT_TRUE(wait_until_serving(h));
  json wrong_type = make_job("wrong-type", "cube.ply", 100, 1);
  wrong_type["sampling"]["target_samples"] = "100";
  h.submit(wrong_type);
  h.submit(make_job("no-mesh", "missing.ply", 100, 1));
  h.drop("notes.txt", "not a job\n");
  h.drop("empty.json", "");
  h.submit(make_job("good", "cube.ply", 100, 1));
  const Strings names = {"wrong-type.json", "no-mesh.json", "notes.txt", "empty.json", "good.json"};
  ASSERT_TRUE(h.wait_for_terminal(names, 30));
  std::vector<fs::path> results;
  for (const std::string& name : names) results.push_back(h.result_path(name));
  expect_schema_valid(results);
  EXPECT_EQ(h.stop(SIGTERM), 0);
}

TEST(Service, ACommittedJobDroppedAgainIsNotRunTwice) {
  ServiceHarness h("service-duplicate");
  h.generate_mesh("cube", "cube.ply");
  h.start();
  ASSERT_TRUE(wait_until_serving(h));
  h.submit(make_job("once", "cube.ply", 100, 1));
  ASSERT_TRUE(h.wait_for_terminal({"once.json"}, 30));
  const std::string result = read_file(h.result_path("once.json"));
  const std::string samples = read_file(h.output_root() / "once" / "samples.ply");
  // The same job id again (another seed): its result is committed, so it must not run.
  h.submit(make_job("once", "cube.ply", 100, 2));
  ASSERT_TRUE(h.wait_for(
      [&] {
        // Kept: the original in done/; the copy is rejected as duplicate_job under its own name.
        return h.log_has("job_failed", "once.json") && h.locations("once.json") == Strings{"done"};
      },
      30, "the second once.json to be settled without running"));
  EXPECT_EQ(read_file(h.result_path("once.json")), result);
  EXPECT_EQ(read_file(h.output_root() / "once" / "samples.ply"), samples);
  std::size_t started = 0;
  for (const json& e : h.log_events())
    if (e.value("event", "") == "job_started" && e.value("job", "") == "once.json") ++started;
  EXPECT_EQ(started, 1u);
  EXPECT_EQ(h.stop(SIGTERM), 0);
  EXPECT_EQ(read_json(h.dir("status.json"))["processed"].value("duplicates", 0), 1);
}

TEST(Service, BulkJobsEachEndInExactlyOneTerminalStateWithCliIdenticalSamples) {
  ServiceHarness h("service-200");
  struct Combo {
    std::string mesh;
    std::size_t n;
    std::uint64_t seed;
  };
  const std::vector<Combo> combos = {{"cube.ply", 100, 11},
                                     {"sphere.ply", 150, 12},
                                     {"torus.ply", 120, 13},
                                     {"cylinder.ply", 100, 14},
                                     {"cube.ply", 200, 15}};
  for (const char* shape : {"cube", "sphere", "torus", "cylinder"})
    h.generate_mesh(shape, std::string(shape) + ".ply");
  // The reference bytes: `bluenoise sample` once per combination.
  std::vector<std::string> reference;
  for (std::size_t i = 0; i < combos.size(); ++i) {
    const fs::path out = h.root() / ("reference-" + std::to_string(i) + ".ply");
    const CommandResult r = run_bluenoise("sample " + quoted(h.input_root() / combos[i].mesh) +
                                          " -n " + std::to_string(combos[i].n) + " --seed " +
                                          std::to_string(combos[i].seed) + " -o " + quoted(out));
    ASSERT_EQ(r.exit_code, 0) << r.stderr_text;
    reference.push_back(read_file(out));
    ASSERT_FALSE(reference.back().empty());
  }
  constexpr int kJobs = kThreadSanitizer ? 40 : 200;  // TSan runs the service ~10x slower
  const auto id_of = [](int i) {
    char id[32];  // room for any int, so -Wformat-truncation has nothing to prove
    std::snprintf(id, sizeof id, "bulk-%03d", i);
    return std::string(id);
  };
  const auto job_of = [&](int i) {
    const Combo& c = combos[static_cast<std::size_t>(i) % combos.size()];
    return make_job(id_of(i), c.mesh, c.n, c.seed);
  };
  // Half before start (initial scan), half while it runs (inotify).
  h.make_layout();
  for (int i = 0; i < kJobs / 2; ++i) h.submit(job_of(i));
  const auto start = Clock::now();
  h.start();
  for (int i = kJobs / 2; i < kJobs; ++i) h.submit(job_of(i));
  Strings names;
  for (int i = 0; i < kJobs; ++i) names.push_back(id_of(i) + ".json");
  ASSERT_TRUE(h.wait_for_terminal(names, kThreadSanitizer ? 300 : 150));
  std::printf("[ timing  ] %d jobs in %.1f s\n", kJobs, seconds_since(start));

  std::vector<fs::path> results;
  for (int i = 0; i < kJobs; ++i) {
    const std::string& name = names[static_cast<std::size_t>(i)];
    EXPECT_EQ(h.locations(name), Strings{"done"}) << name;
    json r = h.result(name);
    EXPECT_EQ(r.value("status", ""), "succeeded") << name;
    const std::string samples = read_file(h.output_root() / id_of(i) / "samples.ply");
    EXPECT_TRUE(samples == reference[static_cast<std::size_t>(i) % combos.size()])
        << name << ": samples differ from `bluenoise sample` with the same mesh, N and seed";
    results.push_back(h.result_path(name));
  }
  EXPECT_EQ(list_files_below(h.dir("claimed")), Strings{});
  EXPECT_EQ(list_dir(h.dir("inbox")), Strings{});
  EXPECT_EQ(list_dir(h.dir("deferred")), Strings{});
  EXPECT_EQ(list_dir(h.dir("results")), names) << "one result per job, no stray files";
  EXPECT_EQ(list_dir(h.dir("done")), names);
  EXPECT_EQ(list_dir(h.dir("failed")), Strings{});
  EXPECT_EQ(list_dir(h.dir("rejected")), Strings{});
  expect_schema_valid(results);

  EXPECT_EQ(h.stop(SIGTERM), 0);
  EXPECT_EQ(list_dir(h.dir("claimed")), Strings{}) << "the instance's claim folder is removed";
  EXPECT_EQ(list_dir(h.dir("work")), Strings{}) << "committed jobs leave no work folders";
  EXPECT_EQ(list_dir(h.dir("instances")), Strings{}) << "the lock file is removed on exit";
  json status = read_json(h.dir("status.json"));
  EXPECT_EQ(status.value("state", ""), "stopped");
  EXPECT_EQ(status["processed"].value("succeeded", 0), kJobs);
  EXPECT_EQ(status["spool"].value("done", 0), kJobs);
}

/// An open file with an flock held, closed (and so released) on destruction.
class HeldLock {
 public:
  explicit HeldLock(const fs::path& p)
      : fd_(::open(p.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644)) {
    locked_ = fd_ >= 0 && ::flock(fd_, LOCK_EX | LOCK_NB) == 0;
  }
  ~HeldLock() { release(); }
  HeldLock(const HeldLock&) = delete;
  HeldLock& operator=(const HeldLock&) = delete;
  [[nodiscard]] bool locked() const { return locked_; }
  void release() {
    if (fd_ >= 0) ::close(fd_);
    fd_ = -1;
  }

 private:
  int fd_;
  bool locked_ = false;
};

TEST(Service, StaleClaimsOfDeadInstancesAreRecoveredAndCommittedOnesRolledForward) {
  ServiceHarness h("service-stale");
  h.generate_mesh("cube", "cube.ply");
  h.make_layout();
  const fs::path dead = h.dir("claimed/dead-instance");
  fs::create_directories(dead);
  write_bytes(h.dir("instances/dead-instance.lock"), "");  // nobody holds it
  // J: claimed by the dead instance, which had begun attempt 1 (its folder has no
  // deferred.json, so spool.h counts it as a crashed attempt: J's next attempt is 2).
  write_bytes(dead / "stale-j.json", make_job("stale-j", "cube.ply", 100, 1).dump(2));
  fs::create_directories(h.dir("work/stale-j.json/attempt-1"));
  write_bytes(h.dir("work/stale-j.json/attempt-1/claim.json"),
              R"({"instance": "dead-instance", "pid": 1, "host": "gone"})");
  // L: claimed, but the instance died before it began an attempt: attempt 1.
  write_bytes(dead / "stale-l.json", make_job("stale-l", "cube.ply", 120, 2).dump(2));
  // K: its result was committed before the instance died; only the move to done/ is missing.
  write_bytes(dead / "stale-k.json", make_job("stale-k", "cube.ply", 100, 3).dump(2));
  fs::create_directories(h.dir("work/stale-k.json/attempt-1"));
  const json k_result = {
      {"schema_version", 1},
      {"job_id", "stale-k"},
      {"status", "succeeded"},
      {"error", nullptr},
      {"attempt", 1},
      {"worker", {{"instance", "dead-instance"}, {"host", "gone"}, {"pid", 1}, {"version", "0"}}},
      {"report", nullptr},
      {"outputs", json::array()},
      {"timings_ms",
       {{"queue_wait", 1.0}, {"parse", 1.0}, {"run", 1.0}, {"commit", 1.0}, {"total", 4.0}}},
      {"resources", {{"cpu_ms", 1.0}, {"max_rss_bytes", 1}}},
      {"timestamps",
       {{"enqueued", nullptr},
        {"claimed", "2026-01-01T00:00:00Z"},
        {"started", "2026-01-01T00:00:00Z"},
        {"finished", "2026-01-01T00:00:01Z"}}}};
  const std::string k_text = k_result.dump(2) + "\n";
  write_bytes(h.result_path("stale-k.json"), k_text);
  const auto k_mtime = fs::last_write_time(h.result_path("stale-k.json"));
  // X: claimed by an instance that is alive (this test holds its lock): must not be touched.
  const fs::path live = h.dir("claimed/live-instance");
  fs::create_directories(live);
  HeldLock live_lock(h.dir("instances/live-instance.lock"));
  ASSERT_TRUE(live_lock.locked());
  write_bytes(live / "live-x.json", make_job("live-x", "cube.ply", 100, 4).dump(2));

  h.start();
  ASSERT_TRUE(h.wait_for_terminal({"stale-j.json", "stale-k.json", "stale-l.json"}, 30));
  for (const std::string name : {"stale-j.json", "stale-k.json", "stale-l.json"})
    EXPECT_EQ(h.locations(name), Strings{"done"}) << name;
  json j = h.result("stale-j.json");
  EXPECT_EQ(j.value("status", ""), "succeeded");
  EXPECT_EQ(j.value("attempt", 0), 2) << "the dead instance's attempt-1 counts (spool.h)";
  EXPECT_EQ(h.result("stale-l.json").value("attempt", 0), 1);
  expect_outputs_match_result(h, j, "stale-j.json");
  // K was not run again: the result is the committed one, byte for byte, and no output exists.
  EXPECT_EQ(read_file(h.result_path("stale-k.json")), k_text);
  EXPECT_EQ(fs::last_write_time(h.result_path("stale-k.json")), k_mtime);
  EXPECT_FALSE(entry_exists(h.output_root() / "stale-k"));
  EXPECT_FALSE(h.log_has("job_started", "stale-k.json"));
  EXPECT_FALSE(entry_exists(dead)) << "the dead instance's claim folder is removed";
  EXPECT_FALSE(entry_exists(h.dir("instances/dead-instance.lock")));
  EXPECT_FALSE(entry_exists(h.dir("work/stale-j.json")));
  EXPECT_FALSE(entry_exists(h.dir("work/stale-k.json")));
  bool rolled_forward = false;
  for (const json& e : h.log_events())
    if (e.value("event", "") == "job_recovered" && e.value("job", "") == "stale-k.json")
      rolled_forward = e.value("action", "") == "rolled_forward" &&
                       e.value("from_instance", "") == "dead-instance";
  EXPECT_TRUE(rolled_forward) << h.log_tail();

  // The live instance's claim survives several stale checks (every 0.5 s) ...
  std::this_thread::sleep_for(std::chrono::milliseconds(1600));
  EXPECT_EQ(h.locations("live-x.json"), Strings{"claimed"});
  EXPECT_TRUE(entry_exists(live / "live-x.json"));
  // ... and is recovered once that instance is gone.
  live_lock.release();
  ASSERT_TRUE(h.wait_for_terminal({"live-x.json"}, 30));
  EXPECT_EQ(h.locations("live-x.json"), Strings{"done"});
  EXPECT_FALSE(entry_exists(live));
  EXPECT_EQ(h.stop(SIGTERM), 0);
}

TEST(Service, SigtermDuringALongJobGivesItBackAndExitsZero) {
  ServiceHarness h("service-sigterm");
  h.config()["drain_timeout_s"] = 0.3;
  h.generate_mesh("sphere", "sphere.ply");
  h.start();
  ASSERT_TRUE(wait_until_serving(h));
  // About 6 s of work here (subdivide, classify and sample take seconds each).
  h.submit(make_job("long", "sphere.ply", 20000, 1));
  ASSERT_TRUE(h.wait_for([&] { return h.log_has("job_started", "long.json"); }, 30,
                         "job_started for long.json"));
  EXPECT_EQ(h.locations("long.json"), Strings{"claimed"});
  const auto signalled = Clock::now();
  const std::optional<int> code = h.stop(SIGTERM, 15 * bluenoise::testing::kSlowdown);
  const double took = seconds_since(signalled);
  EXPECT_EQ(code, 0);
  std::printf("[ timing  ] exit %.2f s after SIGTERM\n", took);
  // Order, not only time: the job was cancelled (released, never committed), so the exit came
  // before the job's end. The time bound (Docker's 10 s grace) scales with sanitizers.
  EXPECT_FALSE(h.log_has("job_committed", "long.json")) << "the job ran to the end";
  EXPECT_LT(took, 9.0 * bluenoise::testing::kSlowdown)
      << "drain_timeout_s is 0.3 s: the job must be stopped well within Docker's 10 s grace";

  EXPECT_EQ(h.locations("long.json"), Strings{"inbox"}) << h.spool_summary();
  EXPECT_FALSE(entry_exists(h.result_path("long.json")));
  EXPECT_FALSE(entry_exists(h.output_root() / "long" / "samples.ply"));
  Strings attempts;
  for (const std::string& e : list_dir(h.dir("work/long.json")))
    if (e.starts_with("attempt-")) attempts.push_back(e);
  EXPECT_EQ(attempts, Strings{}) << "a released attempt is not counted";
  EXPECT_EQ(list_dir(h.dir("claimed")), Strings{});
  EXPECT_TRUE(h.log_has("draining"));
  EXPECT_TRUE(h.log_has("job_released", "long.json"));
  EXPECT_EQ(read_json(h.dir("status.json")).value("state", ""), "stopped");
}

TEST(Service, HealthcheckFollowsTheServiceState) {
  ServiceHarness h("service-health");
  const std::string check = "healthcheck --spool " + quoted(h.spool());
  EXPECT_EQ(run_bluenoise(check).exit_code, 1) << "no status.json yet";
  h.start();
  ASSERT_TRUE(wait_until_serving(h));
  EXPECT_EQ(run_bluenoise(check).exit_code, 0);
  EXPECT_EQ(h.stop(SIGTERM), 0);
  EXPECT_EQ(run_bluenoise(check).exit_code, 1) << "status.json says stopped";
  // A "running" status whose heartbeat stopped long ago: the instance died without a word.
  json status = read_json(h.dir("status.json"));
  ASSERT_TRUE(status.is_object());
  status["state"] = "running";
  status["updated_at_s"] = status.value("updated_at_s", 0.0) - 3600.0;
  write_bytes(h.dir("status.json"), status.dump(2));
  EXPECT_EQ(run_bluenoise(check).exit_code, 1) << "stale heartbeat";
  const fs::path empty = h.root() / "empty-spool";
  fs::create_directories(empty);
  EXPECT_EQ(run_bluenoise("healthcheck --spool " + quoted(empty)).exit_code, 1);
}

// docs/design.md §5: a root service would write outputs as root; it needs --allow-root.
TEST(Service, RefusesToRunAsRootWithoutAllowRoot) {
  if (::geteuid() != 0)
    GTEST_SKIP() << "needs effective UID 0 (the non-root start is covered by every other test "
                    "and by scripts/container-test.sh)";
  const fs::path root = fresh_temp_dir("service-root");
  const fs::path spool = root / "spool";
  const CommandResult r = run_bluenoise("serve --spool " + quoted(spool), 30);
  EXPECT_EQ(r.exit_code, 64) << r.stderr_text;
  EXPECT_NE(r.stderr_text.find("refusing to run as root"), std::string::npos) << r.stderr_text;
  EXPECT_NE(r.stderr_text.find("--allow-root"), std::string::npos) << r.stderr_text;
  EXPECT_FALSE(entry_exists(spool)) << "nothing is created before the refusal";
  fs::remove_all(root);
}

TEST(Service, PollModeFindsJobsDroppedAfterStart) {
  ServiceHarness h("service-poll");
  h.generate_mesh("cube", "cube.ply");
  h.start({"--poll"});
  ASSERT_TRUE(wait_until_serving(h));
  bool polling = false;
  for (const json& e : h.log_events())
    if (e.value("event", "") == "serving") polling = e.value("discovery", "") == "poll";
  EXPECT_TRUE(polling) << h.log_tail();
  const Strings names = {"poll-1.json", "poll-2.json", "poll-3.json"};
  for (int i = 1; i <= 3; ++i)
    h.submit(make_job("poll-" + std::to_string(i), "cube.ply", 100, static_cast<unsigned>(i)));
  ASSERT_TRUE(h.wait_for_terminal(names, 30));
  for (const std::string& name : names) {
    EXPECT_EQ(h.locations(name), Strings{"done"}) << name;
    EXPECT_EQ(h.result(name).value("status", ""), "succeeded") << name;
  }
  EXPECT_EQ(h.stop(SIGTERM), 0);
}

TEST(Service, JobOverItsTimeoutFailsAndTheServiceKeepsServing) {
  ServiceHarness h("service-timeout");
  h.generate_mesh("sphere", "sphere.ply");
  h.generate_mesh("cube", "cube.ply");
  h.start();
  ASSERT_TRUE(wait_until_serving(h));
  json slow = make_job("slow", "sphere.ply", 20000, 1);  // seconds of work
  slow["limits"] = {{"timeout_s", 0.2}};
  h.submit(slow);
  const auto submitted = Clock::now();
  ASSERT_TRUE(h.wait_for_terminal({"slow.json"}, 30));
  std::printf("[ timing  ] timed-out job settled after %.2f s\n", seconds_since(submitted));
  EXPECT_EQ(h.locations("slow.json"), Strings{"failed"});
  json r = h.result("slow.json");
  EXPECT_EQ(r.value("status", ""), "failed");
  EXPECT_EQ(r["error"].value("code", ""), "timeout") << r.dump();
  EXPECT_FALSE(r["error"].value("retryable", true));
  EXPECT_FALSE(entry_exists(h.output_root() / "slow" / "samples.ply"));
  EXPECT_FALSE(entry_exists(h.dir("work/slow.json")));

  h.submit(make_job("after", "cube.ply", 100, 2));
  ASSERT_TRUE(h.wait_for_terminal({"after.json"}, 30));
  EXPECT_EQ(h.result("after.json").value("status", ""), "succeeded");
  EXPECT_TRUE(h.alive());
  EXPECT_EQ(h.stop(SIGTERM), 0);
}

TEST(Service, LogIsOneJsonObjectPerLineWithTheJobLifeCycle) {
  ServiceHarness h("service-log");
  h.generate_mesh("torus", "torus.ply");
  h.start();
  ASSERT_TRUE(wait_until_serving(h));
  h.submit(make_job("logged", "torus.ply", 150, 3));
  ASSERT_TRUE(h.wait_for_terminal({"logged.json"}, 30));
  EXPECT_EQ(h.stop(SIGTERM), 0);

  const std::string text = h.log_text();
  ASSERT_FALSE(text.empty());
  EXPECT_EQ(text.back(), '\n');
  const std::vector<json> events = parse_json_lines(text);
  std::map<std::string, std::size_t> first;  // event -> first line for the job
  std::set<std::string> stages;
  for (std::size_t i = 0; i < events.size(); ++i) {
    const json& e = events[i];
    ASSERT_FALSE(e.is_discarded()) << "line " << i + 1 << " is not a JSON object:\n" << text;
    EXPECT_TRUE(e.contains("ts") && e["ts"].is_string()) << e.dump();
    EXPECT_TRUE(e.contains("level") && e["level"].is_string()) << e.dump();
    ASSERT_TRUE(e.contains("event") && e["event"].is_string()) << e.dump();
    const std::string event = e["event"];
    if (e.value("job", "") != "logged.json") continue;
    first.emplace(event, i);
    if (event == "job_stage") {
      ASSERT_TRUE(e.contains("stage") && e["stage"].is_string()) << e.dump();
      ASSERT_TRUE(e.contains("ms") && e["ms"].is_number()) << e.dump();
      EXPECT_GE(e["ms"].get<double>(), 0.0);
      stages.insert(e["stage"].get<std::string>());
    }
  }
  for (const char* event : {"job_claimed", "job_started", "job_stage", "job_committed"})
    ASSERT_TRUE(first.count(event)) << event << " missing:\n" << text;
  EXPECT_LT(first["job_claimed"], first["job_started"]);
  EXPECT_LT(first["job_started"], first["job_stage"]);
  EXPECT_LT(first["job_stage"], first["job_committed"]);
  for (const char* stage : {"load", "subdivide", "classify", "sample"})
    EXPECT_TRUE(stages.count(stage)) << "no job_stage for " << stage;
  for (const char* event : {"instance_started", "serving", "stopped"})
    EXPECT_TRUE(h.log_has(event)) << event;
}

}  // namespace
}  // namespace bluenoise::testing
