// SPDX-License-Identifier: MIT
// The job life cycle on an in-memory file system with a manual clock: discovery, claims,
// commits, failures, deferral and backoff, poison, crash recovery, heartbeat. No sleeping, and
// no threads but the serve loop's workers (driven by a scripted event source); the real server
// and files are covered by test_service.
#include <gtest/gtest.h>
#include <spdlog/sinks/ostream_sink.h>
#include <spdlog/spdlog.h>

#include <chrono>
#include <condition_variable>
#include <deque>
#include <functional>
#include <mutex>
#include <sstream>

#include "bluenoise/service/scheduler.h"
#include "bluenoise/service/serve_loop.h"
#include "bluenoise/service/sha256.h"
#include "bluenoise/shapes.h"
#include "memory_file_system.h"

namespace bluenoise::service {
namespace {

std::string off_text(const TriangleMesh& mesh) {
  std::ostringstream out;
  out.precision(17);
  out << "OFF\n" << mesh.positions.size() << ' ' << mesh.triangles.size() << " 0\n";
  for (const Vec3& p : mesh.positions) out << p.x() << ' ' << p.y() << ' ' << p.z() << '\n';
  for (const Triangle& t : mesh.triangles)
    out << "3 " << t[0] << ' ' << t[1] << ' ' << t[2] << '\n';
  return out.str();
}

std::string job_json(const std::string& id, const std::string& mesh = "cube.off", int n = 60,
                     const std::string& extra = "") {
  return R"({"schema_version": 1, "job_id": ")" + id + R"(", "input": {"mesh": ")" + mesh +
         R"("}, "sampling": {"target_samples": )" + std::to_string(n) +
         R"(, "seed": 3}, "outputs": {"samples": ")" + id + R"(/samples.ply"})" + extra + "}";
}

/// A spool at "spool", meshes under "in", outputs under "out", all in memory.
class SchedulerTest : public ::testing::Test {
 protected:
  SchedulerTest() : fs(clock), log(LogFormat::Json, "info", make_logger(), &clock) {
    config.input_root = "in";
    config.output_root = "out";
    config.backoff_initial_s = 10.0;
    config.heartbeat_interval_s = 2.0;
    fs.make_dirs("in");
    fs.make_dirs("out");
    fs.make_dirs("spool/inbox");
    fs.write_atomic("in/cube.off", off_text(make_shape("cube")), false);
  }

  std::shared_ptr<spdlog::logger> make_logger() {
    return std::make_shared<spdlog::logger>(
        "test", std::make_shared<spdlog::sinks::ostream_sink_mt>(log_lines));
  }

  void submit(const std::string& name, const std::string& text) {
    fs.write_atomic("spool/inbox/" + name, text, false);
  }

  std::unique_ptr<Scheduler> make_scheduler(const std::string& instance) {
    ServiceConfig& c = configs.emplace_back(std::make_unique<ServiceConfig>(config)).operator*();
    c.instance_id = instance;
    return std::make_unique<Scheduler>(fs, clock, c, log, "spool");
  }

  nlohmann::json result(const std::string& name) {
    return nlohmann::json::parse(fs.contents("spool/results/" + name));
  }

  std::vector<std::string> names(const std::string& dir) {
    std::vector<std::string> out;
    for (const DirEntry& e : fs.list(dir)) out.push_back(e.name);
    return out;
  }

  /// The folders a job file is in: exactly one of them for a settled job.
  std::vector<std::string> states_of(const std::string& name) {
    std::vector<std::string> states;
    for (const char* dir : {"inbox", "deferred", "done", "failed", "rejected"})
      if (fs.kind("spool/" + std::string(dir) + "/" + name) != EntryKind::Missing)
        states.emplace_back(dir);
    for (const DirEntry& owner : fs.list("spool/claimed"))
      if (fs.kind("spool/claimed/" + owner.name + "/" + name) != EntryKind::Missing)
        states.push_back("claimed");
    return states;
  }

  ManualClock clock;
  MemoryFileSystem fs;
  std::ostringstream log_lines;
  EventLog log;
  ServiceConfig config;
  std::vector<std::unique_ptr<ServiceConfig>> configs;
};

TEST_F(SchedulerTest, ProcessesJobsPresentBeforeStartAndCommitsEachOnce) {
  for (const char* id : {"a", "b", "c"}) submit(std::string(id) + ".json", job_json(id));
  auto s = make_scheduler("one");
  s->start();
  EXPECT_EQ(s->process_available(), 3u);
  for (const char* id : {"a", "b", "c"}) {
    const std::string name = std::string(id) + ".json";
    EXPECT_EQ(states_of(name), std::vector<std::string>{"done"});
    const nlohmann::json r = result(name);
    EXPECT_EQ(r["status"], "succeeded");
    EXPECT_EQ(r["job_id"], id);
    EXPECT_EQ(r["attempt"], 1);
    EXPECT_TRUE(r["error"].is_null());
    ASSERT_EQ(r["outputs"].size(), 1u);
    const std::string bytes = fs.contents("out/" + std::string(id) + "/samples.ply");
    EXPECT_EQ(r["outputs"][0]["sha256"], sha256_hex(bytes));
    EXPECT_EQ(r["outputs"][0]["bytes"], bytes.size());
    EXPECT_GT(r["report"]["samples"]["count"].get<int>(), 30);
  }
  EXPECT_TRUE(names("spool/claimed/one").empty());
  EXPECT_TRUE(names("spool/work").empty());
  EXPECT_EQ(s->counters().succeeded, 3u);
  EXPECT_NE(log_lines.str().find("\"event\":\"job_committed\""), std::string::npos);
}

TEST_F(SchedulerTest, SameJobGivesSameBytesWhateverRanBefore) {
  submit("x.json", job_json("x"));
  auto s = make_scheduler("one");
  s->start();
  s->process_available();
  const std::string first = fs.contents("out/x/samples.ply");
  fs.remove("spool/results/x.json");
  fs.rename("spool/done/x.json", "spool/inbox/x.json", false);
  submit("y.json", job_json("y", "cube.off", 200));
  s->rescan();
  EXPECT_EQ(s->process_available(), 2u);
  EXPECT_EQ(fs.contents("out/x/samples.ply"), first);
}

TEST_F(SchedulerTest, IgnoresDotFilesAndFoldersRejectsLinksSpecialFilesAndBadNames) {
  submit(".staging.json", job_json("staging"));
  fs.make_dirs("spool/inbox/folder.json");
  fs.add_symlink("spool/inbox/link.json", "/etc/passwd");
  fs.add_special("spool/inbox/fifo.json");
  submit("notes.txt", "hello");
  submit("has space.json", job_json("has space"));
  submit("good.json", job_json("good"));
  auto s = make_scheduler("one");
  s->start();
  s->process_available();
  EXPECT_EQ(states_of(".staging.json"), std::vector<std::string>{"inbox"});
  EXPECT_EQ(fs.kind("spool/inbox/folder.json"), EntryKind::Directory);
  EXPECT_EQ(fs.kind("spool/rejected/link.json"), EntryKind::Symlink);  // moved, not followed
  EXPECT_EQ(fs.kind("spool/rejected/fifo.json"), EntryKind::Other);
  for (const char* name : {"link.json", "fifo.json", "notes.txt", "has space.json"}) {
    SCOPED_TRACE(name);
    EXPECT_EQ(states_of(name), std::vector<std::string>{"rejected"});
    const nlohmann::json r = result(name);
    EXPECT_EQ(r["status"], "rejected");
    EXPECT_EQ(r["error"]["code"], "not_a_job");
    EXPECT_FALSE(r["error"]["retryable"].get<bool>());
  }
  EXPECT_EQ(states_of("good.json"), std::vector<std::string>{"done"});
}

TEST_F(SchedulerTest, BadJobsFailWithACodeAndTheServiceGoesOn) {
  const std::vector<std::tuple<std::string, std::string, std::string, std::string>> cases = {
      {"empty.json", "", "rejected", "not_a_job"},
      {"truncated.json", R"({"schema_version": 1, "job_id": "trun)", "rejected", "not_a_job"},
      {"unknown.json", job_json("unknown", "cube.off", 60, R"(, "colour": "red")"), "failed",
       "bad_job"},
      {"mismatch.json", job_json("other"), "failed", "bad_job"},
      {"dotdot.json", job_json("dotdot", "../secret.off"), "failed", "bad_job"},
      {"missing.json", job_json("missing", "nope.off"), "failed", "input_missing"},
  };
  fs.write_atomic("in/broken.off", "OFF\n3 1 0\n0 0 0\n1 0 0\nnan 1 0\n3 0 1 2\n", false);
  for (const auto& [name, text, state, code] : cases) submit(name, text);
  submit("broken.json", job_json("broken", "broken.off"));
  submit("zz-good.json", job_json("zz-good"));
  auto s = make_scheduler("one");
  s->start();
  s->process_available();
  for (const auto& [name, text, state, code] : cases) {
    SCOPED_TRACE(name);
    EXPECT_EQ(states_of(name), std::vector<std::string>{state});
    EXPECT_EQ(result(name)["error"]["code"], code);
    EXPECT_FALSE(result(name)["error"]["message"].get<std::string>().empty());
  }
  EXPECT_EQ(result("broken.json")["error"]["code"], "bad_mesh");
  EXPECT_EQ(states_of("zz-good.json"), std::vector<std::string>{"done"});
}

TEST_F(SchedulerTest, CommittedResultIsRolledForwardNotRunAgain) {
  const std::string old = R"({"status": "succeeded", "job_id": "again"})";
  fs.make_dirs("spool/results");
  fs.write_atomic("spool/results/again.json", old, false);
  submit("again.json", job_json("again"));
  auto s = make_scheduler("one");
  s->start();
  s->process_available();
  EXPECT_EQ(states_of("again.json"), std::vector<std::string>{"done"});
  EXPECT_EQ(fs.contents("spool/results/again.json"), old);
  EXPECT_EQ(fs.kind("out/again/samples.ply"), EntryKind::Missing);
  EXPECT_EQ(s->counters().duplicates, 1u);
}

TEST_F(SchedulerTest, ResultCommittedMeanwhileWinsOverALateCommit) {
  submit("race.json", job_json("race"));
  auto s = make_scheduler("one");
  s->start();
  std::vector<Claim> claims = s->claim(1);
  ASSERT_EQ(claims.size(), 1u);
  const JobRun run = s->run(claims[0], {});
  const std::string other = R"({"status": "failed", "job_id": "race"})";
  fs.write_atomic("spool/results/race.json", other, false);
  s->complete(claims[0], run);
  EXPECT_EQ(fs.contents("spool/results/race.json"), other);  // at most one commit
  EXPECT_EQ(states_of("race.json"), std::vector<std::string>{"failed"});
}

TEST_F(SchedulerTest, JobThatCrashedTheWorkerMaxAttemptsTimesIsPoison) {
  config.max_attempts = 3;
  for (int a = 1; a <= 3; ++a) fs.make_dirs("spool/work/poison.json/attempt-" + std::to_string(a));
  submit("poison.json", job_json("poison"));
  submit("innocent.json", job_json("innocent"));
  auto s = make_scheduler("one");
  s->start();
  s->process_available();
  EXPECT_EQ(states_of("poison.json"), std::vector<std::string>{"failed"});
  const nlohmann::json r = result("poison.json");
  EXPECT_EQ(r["error"]["code"], "poison");
  EXPECT_EQ(r["attempt"], 4);
  const std::string message = r["error"]["message"];
  for (const char* a : {"attempt-1", "attempt-2", "attempt-3"})
    EXPECT_NE(message.find(a), std::string::npos) << message;
  EXPECT_EQ(fs.kind("out/poison/samples.ply"), EntryKind::Missing);
  EXPECT_EQ(states_of("innocent.json"), std::vector<std::string>{"done"});
  EXPECT_EQ(s->counters().poisoned, 1u);
}

// A suspect (crashed attempts, fewer than max_attempts) waits until nothing is in flight, then
// runs alone; the jobs queued behind it wait for it.
TEST_F(SchedulerTest, ASuspectRunsAloneAndTheQueueBehindItWaits) {
  config.max_attempts = 3;
  fs.make_dirs("spool/work/b-suspect.json/attempt-1");
  for (const char* id : {"a", "b-suspect", "c"}) submit(std::string(id) + ".json", job_json(id));
  auto s = make_scheduler("one");
  s->start();
  const auto names = [](const std::vector<Claim>& claims) {
    std::vector<std::string> out;
    for (const Claim& c : claims) out.push_back(c.name);
    return out;
  };
  const auto finish = [&](const std::vector<Claim>& claims) {
    for (const Claim& c : claims) s->complete(c, s->run(c, {}));
  };
  const std::vector<Claim> first = s->claim(3);
  EXPECT_EQ(names(first), std::vector<std::string>{"a.json"}) << "the suspect is held back";
  EXPECT_FALSE(s->has_pending()) << "nothing is claimable while a.json is in flight";
  EXPECT_TRUE(s->claim(3).empty());
  finish(first);
  ASSERT_TRUE(s->has_pending());
  const std::vector<Claim> second = s->claim(3);
  EXPECT_EQ(names(second), std::vector<std::string>{"b-suspect.json"}) << "alone";
  ASSERT_EQ(second.size(), 1u);
  EXPECT_EQ(second[0].attempt, 2);
  EXPECT_FALSE(s->has_pending()) << "nothing is claimed beside a suspect";
  EXPECT_TRUE(s->claim(3).empty());
  finish(second);
  const std::vector<Claim> third = s->claim(3);
  EXPECT_EQ(names(third), std::vector<std::string>{"c.json"});
  finish(third);
  for (const char* name : {"a.json", "b-suspect.json", "c.json"})
    EXPECT_EQ(states_of(name), std::vector<std::string>{"done"}) << name;
}

TEST_F(SchedulerTest, CrashedInstancesClaimIsRecoveredAndCountedAsAnAttempt) {
  submit("j.json", job_json("j"));
  {
    auto dead = make_scheduler("dead");
    dead->start();
    ASSERT_EQ(dead->claim(1).size(), 1u);
    EXPECT_EQ(states_of("j.json"), std::vector<std::string>{"claimed"});
  }  // the instance dies holding the claim: its lock is released, its claim stays
  EXPECT_EQ(fs.kind("spool/claimed/dead/j.json"), EntryKind::Regular);
  auto survivor = make_scheduler("survivor");
  survivor->start();
  EXPECT_EQ(states_of("j.json"), std::vector<std::string>{"inbox"});
  EXPECT_EQ(fs.kind("spool/claimed/dead"), EntryKind::Missing);
  EXPECT_EQ(fs.kind("spool/instances/dead.lock"), EntryKind::Missing);
  survivor->process_available();
  EXPECT_EQ(states_of("j.json"), std::vector<std::string>{"done"});
  EXPECT_EQ(result("j.json")["attempt"], 2);
  EXPECT_EQ(survivor->counters().recovered, 1u);
}

TEST_F(SchedulerTest, LiveInstancesClaimsAreLeftAlone) {
  submit("j.json", job_json("j"));
  auto alive = make_scheduler("alive");
  alive->start();
  const std::vector<Claim> claims = alive->claim(1);
  ASSERT_EQ(claims.size(), 1u);
  auto other = make_scheduler("other");
  other->start();
  clock.advance(3600);
  other->maintain("running");
  EXPECT_EQ(other->recover_dead_instances(), 0u);
  EXPECT_EQ(states_of("j.json"), std::vector<std::string>{"claimed"});
  alive->complete(claims[0], alive->run(claims[0], {}));
  EXPECT_EQ(states_of("j.json"), std::vector<std::string>{"done"});
}

TEST_F(SchedulerTest, ALockFileLeftWithoutAClaimFolderIsRemovedOnlyWhenItsInstanceIsDead) {
  // An instance killed between taking its lock and creating claimed/<id>/ leaves just the lock.
  fs.make_dirs("spool/instances");
  fs.write_atomic("spool/instances/killed.lock", "", false);
  auto alive = make_scheduler("alive");
  alive->start();
  auto s = make_scheduler("one");
  s->start();
  EXPECT_EQ(fs.kind("spool/instances/killed.lock"), EntryKind::Missing);
  EXPECT_EQ(fs.kind("spool/instances/alive.lock"), EntryKind::Regular);  // held: left alone
  EXPECT_EQ(fs.kind("spool/instances/one.lock"), EntryKind::Regular);
  EXPECT_EQ(s->recover_dead_instances(), 0u);
  EXPECT_EQ(fs.kind("spool/instances/alive.lock"), EntryKind::Regular);
}

TEST_F(SchedulerTest, StaleClaimWithCommittedResultIsRolledForward) {
  fs.make_dirs("spool/claimed/gone");
  fs.write_atomic("spool/claimed/gone/k.json", job_json("k"), false);
  fs.make_dirs("spool/results");
  fs.write_atomic("spool/results/k.json", R"({"status": "succeeded"})", false);
  auto s = make_scheduler("one");
  s->start();
  EXPECT_EQ(states_of("k.json"), std::vector<std::string>{"done"});
  EXPECT_EQ(s->process_available(), 0u);
}

TEST_F(SchedulerTest, DiskFullDefersWithBackoffThenRecovers) {
  config.min_free_bytes = 1000;
  fs.set_free_bytes(10);
  submit("full.json", job_json("full"));
  auto s = make_scheduler("one");
  s->start();
  s->process_available();
  EXPECT_EQ(states_of("full.json"), std::vector<std::string>{"deferred"});
  EXPECT_EQ(fs.kind("spool/results/full.json"), EntryKind::Missing);
  EXPECT_DOUBLE_EQ(fs.mtime("spool/deferred/full.json"), clock.now() + 10.0);
  s->write_status("running");
  EXPECT_TRUE(nlohmann::json::parse(fs.contents("spool/status.json"))["conditions"]["disk_low"]);

  clock.advance(5.0);
  s->maintain("running");
  EXPECT_EQ(states_of("full.json"), std::vector<std::string>{"deferred"});
  clock.advance(5.0);
  s->maintain("running");
  EXPECT_EQ(states_of("full.json"), std::vector<std::string>{"inbox"});

  s->process_available();  // still full: deferred again, with twice the backoff
  EXPECT_EQ(states_of("full.json"), std::vector<std::string>{"deferred"});
  EXPECT_DOUBLE_EQ(fs.mtime("spool/deferred/full.json"), clock.now() + 20.0);

  fs.set_free_bytes(1u << 30);
  clock.advance(20.0);
  s->maintain("running");
  s->process_available();
  EXPECT_EQ(states_of("full.json"), std::vector<std::string>{"done"});
  EXPECT_EQ(result("full.json")["attempt"], 3);  // deferred attempts count, they are not crashes
  EXPECT_EQ(s->counters().deferred, 2u);
}

TEST_F(SchedulerTest, FailedOutputWriteDefersAndPublishesNothing) {
  fs.fail_writes_with(ErrorCode::Temporary, "out/");
  submit("w.json", job_json("w"));
  auto s = make_scheduler("one");
  s->start();
  s->process_available();
  EXPECT_EQ(states_of("w.json"), std::vector<std::string>{"deferred"});
  EXPECT_TRUE(fs.files_under("out").empty());
  EXPECT_EQ(fs.kind("spool/results/w.json"), EntryKind::Missing);
  const Spool::Attempts attempts = s->spool().attempts("w.json");
  EXPECT_EQ(attempts.deferred, 1);
  EXPECT_EQ(attempts.crashed, 0);
}

TEST_F(SchedulerTest, FailedResultWriteLeavesNoResultAndDefers) {
  fs.fail_writes_with(ErrorCode::Temporary, "spool/results/");
  submit("r.json", job_json("r"));
  auto s = make_scheduler("one");
  s->start();
  s->process_available();
  EXPECT_EQ(states_of("r.json"), std::vector<std::string>{"deferred"});
  EXPECT_EQ(fs.kind("spool/results/r.json"), EntryKind::Missing);
}

TEST_F(SchedulerTest, ReleasedClaimIsNotAnAttempt) {
  submit("rel.json", job_json("rel"));
  auto s = make_scheduler("one");
  s->start();
  std::vector<Claim> claims = s->claim(1);
  ASSERT_EQ(claims.size(), 1u);
  EXPECT_EQ(fs.kind("spool/work/rel.json/attempt-1"), EntryKind::Directory);
  s->release(claims[0]);
  EXPECT_EQ(states_of("rel.json"), std::vector<std::string>{"inbox"});
  EXPECT_EQ(fs.kind("spool/work/rel.json"), EntryKind::Missing);
  s->rescan();
  s->process_available();
  EXPECT_EQ(result("rel.json")["attempt"], 1);
}

TEST_F(SchedulerTest, TimedOutJobFails) {
  submit("slow.json", job_json("slow"));
  auto s = make_scheduler("one");
  s->start();
  std::vector<Claim> claims = s->claim(1);
  ASSERT_EQ(claims.size(), 1u);
  s->complete(claims[0], s->timed_out(claims[0], 0.5));
  EXPECT_EQ(states_of("slow.json"), std::vector<std::string>{"failed"});
  EXPECT_EQ(result("slow.json")["error"]["code"], "timeout");
}

TEST_F(SchedulerTest, HeartbeatFollowsItsTimerAndCountsEachFolder) {
  submit("a.json", job_json("a"));
  submit("bad.json", "[");
  auto s = make_scheduler("one");
  s->start();
  s->process_available();
  s->maintain("running");
  const nlohmann::json first = nlohmann::json::parse(fs.contents("spool/status.json"));
  EXPECT_EQ(first["state"], "running");
  EXPECT_EQ(first["spool"]["done"], 1);
  EXPECT_EQ(first["spool"]["rejected"], 1);
  EXPECT_EQ(first["spool"]["inbox"], 0);
  EXPECT_EQ(first["processed"]["succeeded"], 1);
  clock.advance(1.0);
  s->maintain("running");
  EXPECT_EQ(nlohmann::json::parse(fs.contents("spool/status.json"))["updated_at"],
            first["updated_at"]);
  clock.advance(1.5);
  s->maintain("draining");
  const nlohmann::json later = nlohmann::json::parse(fs.contents("spool/status.json"));
  EXPECT_NE(later["updated_at"], first["updated_at"]);
  EXPECT_EQ(later["state"], "draining");
  s->stop();
  EXPECT_EQ(nlohmann::json::parse(fs.contents("spool/status.json"))["state"], "stopped");
  EXPECT_EQ(fs.kind("spool/instances/one.lock"), EntryKind::Missing);
}

TEST_F(SchedulerTest, InotifyHintsAndRescansFindNewJobsOnce) {
  auto s = make_scheduler("one");
  s->start();
  EXPECT_FALSE(s->has_pending());
  submit("late.json", job_json("late"));
  s->notice("late.json");
  s->notice("late.json");
  s->rescan();
  EXPECT_EQ(s->process_available(), 1u);
  submit("timer.json", job_json("timer"));
  s->maintain("running");  // before the rescan timer: not seen yet
  EXPECT_FALSE(s->has_pending());
  clock.advance(config.rescan_interval_s);
  s->maintain("running");
  EXPECT_TRUE(s->has_pending());
  EXPECT_EQ(s->process_available(), 1u);
  EXPECT_EQ(states_of("timer.json"), std::vector<std::string>{"done"});
}

TEST_F(SchedulerTest, MetricsTextfileHasCountersAndNoJobIds) {
  config.metrics_file = "metrics/bluenoise.prom";
  fs.make_dirs("metrics");
  submit("secret-part-7.json", job_json("secret-part-7"));
  submit("broken.json", "{");
  auto s = make_scheduler("one");
  s->start();
  s->process_available();
  s->write_status("running");
  const std::string text = fs.contents("metrics/bluenoise.prom");
  EXPECT_NE(text.find("bluenoise_jobs_total{outcome=\"succeeded\"} 1\n"), std::string::npos)
      << text;
  EXPECT_NE(text.find("bluenoise_jobs_total{outcome=\"rejected\"} 1\n"), std::string::npos) << text;
  EXPECT_NE(text.find("bluenoise_spool_jobs{folder=\"done\"} 1\n"), std::string::npos) << text;
  EXPECT_NE(text.find("bluenoise_stage_seconds_count{stage=\"sample\"} 1\n"), std::string::npos)
      << text;
  EXPECT_EQ(text.find("secret-part-7"), std::string::npos);
}

TEST_F(SchedulerTest, InstanceIdInUseIsRefused) {
  auto a = make_scheduler("same");
  a->start();
  auto b = make_scheduler("same");
  EXPECT_THROW(b->start(), Error);
}

}  // namespace
}  // namespace bluenoise::service

// ---- Resubmission, output ownership, stranded commits, status files ------------------------

namespace bluenoise::service {
namespace {

std::string job_with_output(const std::string& id, const std::string& samples, int seed = 3) {
  return R"({"schema_version": 1, "job_id": ")" + id +
         R"(", "input": {"mesh": "cube.off"}, "sampling": {"target_samples": 60, "seed": )" +
         std::to_string(seed) + R"(}, "outputs": {"samples": ")" + samples + R"("}})";
}

// An id resubmitted while a live instance runs it must not be claimed and run by another: the
// copy waits, and once the first run committed it is a duplicate. The committed checksum
// matches the file throughout.
TEST_F(SchedulerTest, ResubmittedWhileAnotherInstanceRunsItIsNotRunTwice) {
  auto a = make_scheduler("a");
  auto b = make_scheduler("b");
  a->start();
  b->start();
  submit("dup.json", job_json("dup"));
  a->rescan();
  std::vector<Claim> claims = a->claim(1);
  ASSERT_EQ(claims.size(), 1u);
  submit("dup.json", job_json("dup", "cube.off", 60, R"(, "limits": {"timeout_s": 30})"));
  b->rescan();
  EXPECT_EQ(b->process_available(), 0u) << "b must not run a job a runs";
  EXPECT_EQ(b->counters().succeeded, 0u);
  EXPECT_EQ(b->counters().recovered, 0u);
  EXPECT_EQ(states_of("dup.json"), (std::vector<std::string>{"deferred", "claimed"}));
  EXPECT_NE(log_lines.str().find("job_in_flight"), std::string::npos);
  a->complete(claims[0], a->run(claims[0], {}));
  const std::string committed = fs.contents("spool/results/dup.json");
  clock.advance(config.backoff_initial_s + 1.0);
  b->maintain("running");
  b->process_available();
  EXPECT_EQ(fs.contents("spool/results/dup.json"), committed);
  EXPECT_EQ(states_of("dup.json"), std::vector<std::string>{"done"});
  EXPECT_EQ(result("dup.json")["outputs"][0]["sha256"],
            sha256_hex(fs.contents("out/dup/samples.ply")));
  EXPECT_EQ(b->counters().duplicates, 1u);
}

TEST_F(SchedulerTest, ResubmittingACommittedIdKeepsTheOriginalAndRejectsTheCopy) {
  auto s = make_scheduler("one");
  s->start();
  submit("a.json", job_json("a"));
  s->rescan();
  ASSERT_EQ(s->process_available(), 1u);
  const std::string original_job = fs.contents("spool/done/a.json");
  const std::string original_result = fs.contents("spool/results/a.json");
  const std::string copy = job_json("a", "cube.off", 61);
  submit("a.json", copy);
  s->rescan();
  s->process_available();
  EXPECT_EQ(fs.contents("spool/done/a.json"), original_job);
  EXPECT_EQ(fs.contents("spool/results/a.json"), original_result);
  const std::string dup = duplicate_name("a.json", copy);
  EXPECT_EQ(fs.contents("spool/rejected/" + dup), copy);
  const nlohmann::json r = result(dup);
  EXPECT_EQ(r["status"], "rejected");
  EXPECT_EQ(r["error"]["code"], "duplicate_job");
  EXPECT_EQ(names("spool/inbox"), std::vector<std::string>{});
}

TEST_F(SchedulerTest, TwoJobsWithTheSameOutputPathTheSecondIsRefusedBeforeComputing) {
  auto s = make_scheduler("one");
  s->start();
  submit("x.json", job_with_output("x", "shared/s.ply", 3));
  s->rescan();
  ASSERT_EQ(s->process_available(), 1u);
  const std::string x_bytes = fs.contents("out/shared/s.ply");
  submit("y.json", job_with_output("y", "shared/s.ply", 4));
  s->rescan();
  ASSERT_EQ(s->process_available(), 1u);
  const nlohmann::json ry = result("y.json");
  EXPECT_EQ(ry["status"], "failed");
  EXPECT_EQ(ry["error"]["code"], "bad_job");
  EXPECT_NE(ry["error"]["message"].get<std::string>().find("x.json"), std::string::npos);
  EXPECT_EQ(ry["report"], nullptr) << "refused before computing";
  EXPECT_EQ(fs.contents("out/shared/s.ply"), x_bytes);
  EXPECT_EQ(result("x.json")["outputs"][0]["sha256"], sha256_hex(x_bytes));
  // A failed owner does not keep the path: z may use a path a failed job asked for.
  submit("f.json", R"({"schema_version": 1, "job_id": "f", "input": {"mesh": "missing.off"},
      "sampling": {"target_samples": 60}, "outputs": {"samples": "free/s.ply"}})");
  s->rescan();
  submit("z.json", job_with_output("z", "free/s.ply"));
  s->rescan();
  s->process_available();
  EXPECT_EQ(result("f.json")["status"], "failed");
  EXPECT_EQ(result("z.json")["status"], "succeeded");
}

TEST_F(SchedulerTest, AnOutputThatIsTheJobsInputIsRefused) {
  config.output_root = "in";  // both roots the same folder
  auto s = make_scheduler("one");
  s->start();
  fs.write_atomic("in/cube.ply", fs.contents("in/cube.off"), false);  // OFF text, .ply name
  const std::string mesh = fs.contents("in/cube.ply");
  submit("self.json", R"({"schema_version": 1, "job_id": "self", "input": {"mesh": "cube.ply"},
      "sampling": {"target_samples": 60}, "outputs": {"samples": "cube.ply"}})");
  s->rescan();
  ASSERT_EQ(s->process_available(), 1u);
  const nlohmann::json r = result("self.json");
  EXPECT_EQ(r["error"]["code"], "bad_job");
  EXPECT_NE(r["error"]["message"].get<std::string>().find("input"), std::string::npos) << r.dump();
  EXPECT_EQ(fs.contents("in/cube.ply"), mesh);
}

TEST_F(SchedulerTest, CommitWithResultsFolderDeletedRecreatesItAndCommits) {
  auto s = make_scheduler("one");
  s->start();
  submit("r.json", job_json("r"));
  s->rescan();
  std::vector<Claim> claims = s->claim(1);
  ASSERT_EQ(claims.size(), 1u);
  const JobRun run = s->run(claims[0], {});
  fs.remove_tree("spool/results");
  s->complete(claims[0], run);
  EXPECT_EQ(states_of("r.json"), std::vector<std::string>{"done"});
  EXPECT_EQ(result("r.json")["status"], "succeeded");
  EXPECT_EQ(s->counters().succeeded, 1u);
  EXPECT_NE(log_lines.str().find("spool_folder_recreated"), std::string::npos);
}

TEST_F(SchedulerTest, CommitThatKeepsFailingIsDeferredCountedAndRetried) {
  auto s = make_scheduler("one");
  s->start();
  submit("k.json", job_json("k"));
  s->rescan();
  std::vector<Claim> claims = s->claim(1);
  ASSERT_EQ(claims.size(), 1u);
  const JobRun run = s->run(claims[0], {});
  fs.fail_writes_with(ErrorCode::Io, "spool/results");
  s->complete(claims[0], run);
  EXPECT_EQ(states_of("k.json"), std::vector<std::string>{"deferred"});
  EXPECT_EQ(s->counters().deferred, 1u);
  EXPECT_NE(log_lines.str().find("\"job_deferred\""), std::string::npos);
  fs.fail_writes_with(ErrorCode::Io, "");
  clock.advance(config.backoff_initial_s + 1.0);
  s->maintain("running");
  EXPECT_EQ(s->process_available(), 1u);
  EXPECT_EQ(states_of("k.json"), std::vector<std::string>{"done"});
  s->write_status("running");
  const nlohmann::json st = nlohmann::json::parse(fs.contents("spool/instances/one.status.json"));
  EXPECT_EQ(st["processed"]["deferred"], 1);
  EXPECT_EQ(st["processed"]["succeeded"], 1);
}

TEST_F(SchedulerTest, DeletedInboxIsRecreatedAtTheNextHeartbeat) {
  auto s = make_scheduler("one");
  s->start();
  s->maintain("running");
  fs.remove_tree("spool/inbox");
  clock.advance(config.heartbeat_interval_s + 0.5);
  s->maintain("running");
  EXPECT_EQ(fs.kind("spool/inbox"), EntryKind::Directory);
  EXPECT_TRUE(s->take_inbox_recreated());
  EXPECT_FALSE(s->take_inbox_recreated());
  submit("after.json", job_json("after"));
  s->rescan();
  s->rescan();
  EXPECT_EQ(s->process_available(), 1u);
}

TEST_F(SchedulerTest, EachInstanceWritesItsOwnStatusFile) {
  auto a = make_scheduler("a");
  auto b = make_scheduler("b");
  a->start();
  b->start();
  a->write_status("running");
  clock.advance(1.0);
  b->write_status("draining");
  const nlohmann::json sa = nlohmann::json::parse(fs.contents("spool/instances/a.status.json"));
  const nlohmann::json sb = nlohmann::json::parse(fs.contents("spool/instances/b.status.json"));
  EXPECT_EQ(sa["instance"], "a");
  EXPECT_EQ(sa["state"], "running");
  EXPECT_EQ(sb["instance"], "b");
  EXPECT_EQ(sb["state"], "draining");
  EXPECT_EQ(sa["conditions"]["spool_ok"], true);
}

TEST_F(SchedulerTest, TimedOutResultHasRealTimings) {
  auto s = make_scheduler("one");
  s->start();
  submit("t.json", job_json("t"));
  s->rescan();
  std::vector<Claim> claims = s->claim(1);
  ASSERT_EQ(claims.size(), 1u);
  clock.advance(1e-3 * 2500.0);
  const JobRun run = s->timed_out(claims[0], 1e-9);
  EXPECT_NEAR(run.result["timings_ms"]["total"].get<double>(), 2500.0, 1.0);
  EXPECT_NEAR(run.result["timings_ms"]["run"].get<double>(), 2500.0, 1.0);
  EXPECT_LT(run.result["timestamps"]["started"].get<std::string>(),
            run.result["timestamps"]["finished"].get<std::string>());
  EXPECT_NE(run.failure->message.find("1e-09"), std::string::npos) << run.failure->message;
}

TEST_F(SchedulerTest, AFailedJobLeavesNoOutputsAndListsNone) {
  auto s = make_scheduler("one");
  s->start();
  submit("m.json", R"({"schema_version": 1, "job_id": "m", "input": {"mesh": "cube.off"},
      "sampling": {"target_samples": 400, "seed": 1},
      "outputs": {"samples": "m/samples.ply", "mesh": "m/remesh.ply"}})");
  s->rescan();
  fs.fail_writes_with(ErrorCode::InvalidInput, "out/m/remesh");
  ASSERT_EQ(s->process_available(), 1u);
  const nlohmann::json r = result("m.json");
  EXPECT_NE(r["status"], "succeeded");
  EXPECT_EQ(r["outputs"].size(), 0u) << r.dump();
  EXPECT_EQ(fs.kind("out/m/samples.ply"), EntryKind::Missing);
}

/// A scripted EventSource for run_serve_loop(): each wait() runs the next step of the script and
/// returns its events; once the script is done, a wait() returns nothing, after a wake() or a
/// short real-time pause.
class ScriptedEvents final : public EventSource {
 public:
  std::deque<std::function<LoopEvents()>> script;

  [[nodiscard]] bool watching() const override { return true; }
  bool rewatch() override { return true; }
  LoopEvents wait(double /*timeout_s*/) override {
    if (!script.empty()) {
      const std::function<LoopEvents()> step = std::move(script.front());
      script.pop_front();
      return step();
    }
    std::unique_lock lock(mutex_);
    woken_cv_.wait_for(lock, std::chrono::milliseconds(50), [&] { return woken_; });
    woken_ = false;
    return {};
  }
  void wake() override {
    std::scoped_lock lock(mutex_);
    woken_ = true;
    woken_cv_.notify_all();
  }

 private:
  std::mutex mutex_;
  std::condition_variable woken_cv_;
  bool woken_ = false;
};

TEST_F(SchedulerTest, ServeLoopClaimsANewEntryAndAStopDrainsItWithoutClaimingMore) {
  config.max_concurrent_jobs = 1;
  config.threads = 1;
  auto s = make_scheduler("one");
  s->start();
  ScriptedEvents events;
  events.script.emplace_back([&] {
    submit("late.json", job_json("late"));  // after start's scan: only the event announces it
    LoopEvents e;
    e.names = {"late.json"};
    return e;
  });
  events.script.emplace_back([&] {
    submit("after.json", job_json("after"));
    LoopEvents e;
    e.names = {"after.json"};
    e.stop = "SIGTERM";
    return e;
  });
  run_serve_loop(
      {.scheduler = *s, .events = events, .clock = clock, .fs = fs, .config = config, .log = log});
  EXPECT_TRUE(events.script.empty());
  EXPECT_EQ(states_of("late.json"), std::vector<std::string>{"done"});
  EXPECT_EQ(result("late.json")["status"], "succeeded");
  EXPECT_EQ(states_of("after.json"), std::vector<std::string>{"inbox"})
      << "noticed with the stop: a draining loop claims nothing";
  EXPECT_EQ(s->counters().succeeded, 1u);
  EXPECT_NE(log_lines.str().find("\"event\":\"draining\""), std::string::npos) << log_lines.str();
}

TEST_F(SchedulerTest, ServeLoopRescansTheInboxWhenEventsWereLost) {
  auto s = make_scheduler("one");
  s->start();
  ScriptedEvents events;
  events.script.emplace_back([&] {
    submit("missed.json", job_json("missed"));
    LoopEvents e;
    e.overflow = true;  // no name: only a rescan finds it
    return e;
  });
  events.script.emplace_back([] { return LoopEvents{}; });
  events.script.emplace_back([&] {
    // Claimed by now (a pending job is claimed before the next wait); let it finish first.
    LoopEvents e;
    e.stop = "SIGINT";
    return e;
  });
  run_serve_loop(
      {.scheduler = *s, .events = events, .clock = clock, .fs = fs, .config = config, .log = log});
  EXPECT_EQ(states_of("missed.json"), std::vector<std::string>{"done"});
  EXPECT_NE(log_lines.str().find("inotify_overflow"), std::string::npos) << log_lines.str();
}

}  // namespace
}  // namespace bluenoise::service
