// SPDX-License-Identifier: MIT
// Crash recovery of `bluenoise serve` on a real spool (docs/design.md §5): the service is made to
// die at each step of the claim/commit protocol (the test-only BLUENOISE_CRASH_AT switch of
// service/include/bluenoise/service/crash_point.h), a job that kills the worker every time must
// end as poison, and a kill -9 soak at random moments must lose and duplicate nothing. After
// every scenario the spool must be consistent: each job in exactly one terminal folder with its
// result, outputs complete with the result's sha256, no temp files, nothing claimed, committed
// at most once.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <functional>
#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <ostream>
#include <random>
#include <set>
#include <string>
#include <thread>
#include <vector>

#include "bluenoise/service/sha256.h"
#include "service_harness.h"
#include "test_support.h"

extern char** environ;

namespace bluenoise::testing {
namespace {

namespace fs = std::filesystem;
using json = nlohmann::json;
using Clock = std::chrono::steady_clock;
using Strings = std::vector<std::string>;

constexpr int kCrashExitCode = 86;  // crash_point.h: kCrashPointExitCode
constexpr std::size_t kSamples = 100;

int decode_status(int status) {
  if (WIFEXITED(status)) return WEXITSTATUS(status);
  if (WIFSIGNALED(status)) return 128 + WTERMSIG(status);
  return -1;
}

/// This process's environment without BLUENOISE_CRASH_AT, plus BLUENOISE_CRASH_AT=crash_at
/// when it is not empty: the child alone gets the switch.
Strings child_environment(const std::string& crash_at) {
  Strings env;
  for (char** e = environ; *e != nullptr; ++e)
    if (std::strncmp(*e, "BLUENOISE_CRASH_AT=", 19) != 0) env.emplace_back(*e);
  if (!crash_at.empty()) env.push_back("BLUENOISE_CRASH_AT=" + crash_at);
  return env;
}

/// `bluenoise serve` on a harness's spool and config, stderr appended to the harness's log.
/// ServiceHarness runs one service per harness; these tests restart it on the same spool many
/// times, so they start it themselves.
class ServeProcess {
 public:
  ServeProcess(const ServiceHarness& h, const std::string& crash_at) {
    std::vector<std::string> args = serve_command(h.spool(), h.config_path());
    Strings env = child_environment(crash_at);
    std::vector<char*> argv, envp;
    for (std::string& a : args) argv.push_back(a.data());
    argv.push_back(nullptr);
    for (std::string& e : env) envp.push_back(e.data());
    envp.push_back(nullptr);
    const std::string log = h.log_path().string();
    const pid_t parent = ::getpid();
    pid_ = ::fork();
    if (pid_ == 0) exec_logged_child(parent, log.c_str(), argv.data(), envp.data());
    EXPECT_GT(pid_, 0) << "fork failed";
  }
  ~ServeProcess() {
    if (running()) kill_and_reap(SIGKILL);
  }
  ServeProcess(const ServeProcess&) = delete;
  ServeProcess& operator=(const ServeProcess&) = delete;

  [[nodiscard]] pid_t pid() const { return pid_; }
  /// True while the child runs; reaps it once it has exited.
  bool running() {
    if (pid_ <= 0 || exit_code_) return false;
    int status = 0;
    const pid_t r = ::waitpid(pid_, &status, WNOHANG);
    if (r == 0) return true;
    if (r == pid_) exit_code_ = decode_status(status);
    return false;
  }
  /// The exit code once the child exits within `timeout_s`, else nullopt.
  std::optional<int> wait_exit(double timeout_s) {
    const auto start = Clock::now();
    while (running() && seconds_since(start) < timeout_s)
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    return exit_code_;
  }
  /// Sends `sig` and waits for the exit (20 s, then SIGKILL); returns the exit code.
  std::optional<int> stop(int sig) {
    if (!running()) return exit_code_;
    ::kill(pid_, sig);
    if (wait_exit(20.0)) return exit_code_;
    ADD_FAILURE() << "serve did not exit within 20 s of signal " << sig;
    return kill_and_reap(SIGKILL);
  }

 private:
  std::optional<int> kill_and_reap(int sig) {
    ::kill(pid_, sig);
    int status = 0;
    if (::waitpid(pid_, &status, 0) == pid_) exit_code_ = decode_status(status);
    return exit_code_;
  }

  pid_t pid_ = -1;
  std::optional<int> exit_code_;
};

void write_config(const ServiceHarness& h, const json& config) {
  std::ofstream out(h.config_path(), std::ios::binary | std::ios::trunc);
  out << config.dump(2) << "\n";
  out.close();
  ASSERT_TRUE(out) << "cannot write " << h.config_path();
}

/// Generates cube.ply and submits `count` jobs `<prefix>-<i>.json` sampling it with distinct
/// seeds (feature-preserving, or uniform when `features` is false); returns the job file names.
Strings submit_cube_jobs(ServiceHarness& h, std::size_t count, const std::string& prefix,
                         bool features = true) {
  if (!fs::exists(h.input_root() / "cube.ply")) h.generate_mesh("cube", "cube.ply");
  Strings names;
  for (std::size_t i = 0; i < count; ++i) {
    char id[64];
    std::snprintf(id, sizeof id, "%s-%03zu", prefix.c_str(), i);
    json job = make_job(id, "cube.ply", kSamples, 1000 + i);
    if (!features) job["sampling"]["features"] = false;
    h.submit(job);
    names.push_back(std::string(id) + ".json");
  }
  return names;
}

bool all_terminal(const ServiceHarness& h, const Strings& names) {
  for (const std::string& n : names)
    if (h.terminal_folder(n).empty() || !entry_exists(h.result_path(n))) return false;
  return true;
}

/// Polls until every job is terminal (true), the service exits, or `timeout_s` passes.
bool wait_terminal_or_exit(const ServiceHarness& h, ServeProcess& serve, const Strings& names,
                           double timeout_s) {
  const auto start = Clock::now();
  while (seconds_since(start) < timeout_s) {
    if (all_terminal(h, names)) return true;
    if (!serve.running()) return all_terminal(h, names);
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  return false;
}

/// Polls until done/ holds more than `before` files, every job is terminal, the service exits
/// or `timeout_s` passes; true in the first two cases.
bool wait_for_a_commit(const ServiceHarness& h, ServeProcess& serve, const Strings& names,
                       std::size_t before, double timeout_s) {
  const auto start = Clock::now();
  while (seconds_since(start) < timeout_s && serve.running()) {
    if (list_dir(h.dir("done")).size() > before || all_terminal(h, names)) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  return false;
}

/// Polls until status.json comes from this process in state "running": it has recovered the
/// spool and takes SIGTERM through its signalfd (before that, SIGTERM kills it outright).
bool wait_until_running(const ServiceHarness& h, ServeProcess& serve, double timeout_s) {
  const auto start = Clock::now();
  while (seconds_since(start) < timeout_s && serve.running()) {
    const json status = read_json(h.dir("status.json"));
    if (status.is_object() && status.value("pid", 0L) == serve.pid() &&
        status.value("state", "") == "running")
      return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  return false;
}

/// SIGTERM once the service runs; it must drain and exit 0.
void stop_gracefully(const ServiceHarness& h, ServeProcess& serve) {
  EXPECT_TRUE(wait_until_running(h, serve, 30.0)) << h.log_tail();
  EXPECT_EQ(serve.stop(SIGTERM), 0) << h.log_tail();
}

/// Runs a service without the switch until every job is terminal, then stops it with SIGTERM.
void finish_without_crashes(const ServiceHarness& h, const Strings& names, double timeout_s) {
  ServeProcess serve(h, "");
  EXPECT_TRUE(wait_terminal_or_exit(h, serve, names, timeout_s))
      << "not every job became terminal within " << timeout_s << " s\n"
      << h.spool_summary() << h.log_tail();
  stop_gracefully(h, serve);
}

bool is_temp_file(const std::string& relative) {
  return relative.find(".tmp-") != std::string::npos;
}

/// Log events `event` for `job`, over every run (all runs append to one log).
std::size_t count_events(const std::vector<json>& events, const std::string& event,
                         const std::string& job, const std::string& action = "") {
  std::size_t n = 0;
  for (const json& e : events)
    if (!e.is_discarded() && e.value("event", "") == event && e.value("job", "") == job &&
        (action.empty() || e.value("action", "") == action))
      ++n;
  return n;
}

/// What expect_consistent() allows beyond the default (every job succeeded and left nothing).
struct Consistency {
  std::map<std::string, std::string> folders;  ///< job file -> terminal folder (default "done")
  std::set<std::string> kept_work;             ///< work/ folders that stay (poison evidence)
  /// Each job's commit (or roll-forward) is in the log: not after random kills, which may hit
  /// between the move to done/ and the log line.
  bool logged_commit = true;
  /// Validate the results against config/result.schema.json (a python3 run, about a second).
  bool schema = false;
};

/// What a consistent spool looks like once every job of `names` is terminal and the service has
/// stopped.
void expect_consistent(const ServiceHarness& h, const Strings& names,
                       const Consistency& allow = {}) {
  const std::map<std::string, std::string>& expected = allow.folders;
  const std::vector<json> events = h.log_events();
  std::set<std::string> expected_outputs;
  for (const std::string& name : names) {
    SCOPED_TRACE(name);
    const auto it = expected.find(name);
    const std::string folder = it == expected.end() ? "done" : it->second;
    // Exactly one place, and it is the terminal folder (inbox/claimed/deferred count too).
    EXPECT_EQ(h.locations(name), Strings{folder});
    // A result for every terminal job (docs/design.md §5 and spool.h: rejected ones too), agreeing
    // with it.
    const json result = h.result(name);
    ASSERT_TRUE(result.is_object()) << "no readable results/" << name;
    const std::string status = folder == "done" ? "succeeded" : folder;
    EXPECT_EQ(result.value("status", ""), status);
    EXPECT_EQ(result.value("job_id", "") + ".json", name);
    // Committed at most once; a job whose committing process died is rolled forward instead.
    const std::size_t commits =
        count_events(events, "job_committed", name) + count_events(events, "job_failed", name);
    const std::size_t rolled = count_events(events, "job_recovered", name, "rolled_forward");
    EXPECT_LE(commits, 1u) << "committed more than once";
    if (allow.logged_commit) {
      EXPECT_GE(commits + rolled, 1u) << "neither committed nor rolled forward in the log";
    }
    if (status != "succeeded") continue;
    // A succeeded job's output is complete: the bytes and sha256 the result gives.
    ASSERT_TRUE(result["outputs"].is_array() && result["outputs"].size() == 1) << result.dump();
    const json& out = result["outputs"][0];
    const std::string rel = out.value("path", "");
    expected_outputs.insert(rel);
    const fs::path file = h.output_root() / rel;
    ASSERT_TRUE(fs::is_regular_file(file)) << file;
    const std::string bytes = read_file(file);
    EXPECT_EQ(out.value("bytes", std::uint64_t{0}), bytes.size());
    EXPECT_EQ(out.value("sha256", ""), service::sha256_hex(bytes));
  }
  // Results written by recovery and poison paths follow the schema like any other.
  if (allow.schema) {
    std::vector<fs::path> files;
    for (const std::string& name : names) files.push_back(h.result_path(name));
    for (const auto& [file, verdict] :
         validate_json_schema(source_dir() / "config" / "result.schema.json", files))
      EXPECT_EQ(verdict, "VALID") << file;
  }
  // One result per job and nothing else (no temp files, no strays).
  const Strings results = list_dir(h.dir("results"));
  EXPECT_EQ(std::set<std::string>(results.begin(), results.end()),
            std::set<std::string>(names.begin(), names.end()));
  // The output root holds exactly the succeeded jobs' outputs: no temp files, no halves.
  const Strings outputs = list_files_below(h.output_root());
  EXPECT_EQ(std::set<std::string>(outputs.begin(), outputs.end()), expected_outputs);
  for (const std::string& f : list_files_below(h.spool()))
    EXPECT_FALSE(is_temp_file(f)) << "temp file left in the spool: " << f;
  for (const char* empty : {"inbox", "claimed", "deferred", "instances"})
    EXPECT_EQ(list_dir(h.dir(empty)), Strings{}) << empty << "/ should be empty";
  const Strings work = list_dir(h.dir("work"));
  EXPECT_EQ(std::set<std::string>(work.begin(), work.end()), allow.kept_work) << "work/";
}

// ---------------------------------------------------------------------------------------------
// Crash at every step of the claim/commit protocol.

struct CrashCase {
  std::string step;
  bool same_instance;  ///< restart under the same instance_id (own claims) or a new one (dead)
};

// Readable parameters in test output and in the ctest names gtest_discover_tests makes.
void PrintTo(const CrashCase& c, std::ostream* os) {
  *os << c.step << (c.same_instance ? ", same instance" : ", new instance");
}

std::string case_name(const ::testing::TestParamInfo<CrashCase>& info) {
  return info.param.step + (info.param.same_instance ? "_SameInstance" : "_NewInstance");
}

bool any_file_matches(const fs::path& dir, const std::function<bool(const std::string&)>& pred) {
  for (const std::string& f : list_files_below(dir))
    if (pred(f)) return true;
  return false;
}

/// True if the spool right after the crash shows the step it died at (so the crash point is
/// where its name says): `why` says what was expected.
bool state_shows_step(const ServiceHarness& h, const std::string& step, std::string& why) {
  const bool claimed = any_file_matches(h.dir("claimed"), [](auto&) { return true; });
  const bool result_temp = any_file_matches(h.dir("results"), is_temp_file);
  const bool result = any_file_matches(h.dir("results"), [](auto& f) { return !is_temp_file(f); });
  const bool output_temp = any_file_matches(h.output_root(), is_temp_file);
  const bool output = any_file_matches(h.output_root(), [](auto& f) { return !is_temp_file(f); });
  const bool attempt_dir = any_file_matches(h.dir("work"), [](const std::string& f) {
    return f.find("/attempt-") != std::string::npos && f.ends_with("claim.json");
  });
  if (step == "after_claim" || step == "run_job") {
    why = "a job in claimed/, no output or result yet";
    return claimed && !output && !output_temp && !result;
  }
  if (step == "after_attempt_dir") {
    why = "a job in claimed/ with work/J/attempt-1/claim.json, no output";
    return claimed && attempt_dir && !output && !output_temp;
  }
  if (step == "mid_output") {
    why = "an output temp file, no published output or result";
    return claimed && output_temp && !output && !result;
  }
  if (step == "after_output_rename") {
    why = "a published output, no result";
    return claimed && output && !result && !result_temp;
  }
  if (step == "before_result_rename") {
    why = "a result temp file, no result";
    return claimed && output && result_temp && !result;
  }
  why = "a committed result while the job is still in claimed/";  // after_result_rename,
                                                                  // before_job_move
  return claimed && result;
}

class CrashAtStep : public ::testing::TestWithParam<CrashCase> {};

TEST_P(CrashAtStep, RestartRecoversEveryJobExactlyOnce) {
  const CrashCase& c = GetParam();
  ServiceHarness h("crash-" + c.step);
  const Strings names = submit_cube_jobs(h, 3, "job");
  json config = h.config();
  if (c.same_instance) config["instance_id"] = "crash-test";
  write_config(h, config);

  {
    ServeProcess crashing(h, c.step);
    const std::optional<int> code = crashing.wait_exit(60.0);
    ASSERT_EQ(code, kCrashExitCode) << "the service should die at " << c.step << "\n"
                                    << h.spool_summary() << h.log_tail();
  }
  EXPECT_NE(h.log_text().find("crash point '" + c.step + "'"), std::string::npos) << h.log_tail();
  std::string why;
  EXPECT_TRUE(state_shows_step(h, c.step, why))
      << "after a crash at " << c.step << " the spool should show " << why << "\n"
      << h.spool_summary()
      << "output root:" << ::testing::PrintToString(list_files_below(h.output_root()));

  finish_without_crashes(h, names, 60.0);
  expect_consistent(h, names);
}

std::vector<CrashCase> crash_cases() {
  std::vector<CrashCase> cases;
  for (const char* step :
       {"after_claim", "after_attempt_dir", "run_job", "mid_output", "after_output_rename",
        "before_result_rename", "after_result_rename", "before_job_move"})
    for (bool same : {false, true}) cases.push_back({step, same});
  return cases;
}

INSTANTIATE_TEST_SUITE_P(Steps, CrashAtStep, ::testing::ValuesIn(crash_cases()), case_name);

// ---------------------------------------------------------------------------------------------
// A job that kills the worker every time it runs ends as poison; the others are not harmed.

TEST(CrashRecovery, PoisonJobFailsAfterMaxAttemptsAndInnocentJobsSucceed) {
  constexpr int kMaxAttempts = 3;
  ServiceHarness h("crash-poison");
  Strings names = submit_cube_jobs(h, 4, "innocent");
  h.submit(make_job("poison", "cube.ply", kSamples, 7));
  names.push_back("poison.json");
  json config = h.config();
  config["max_attempts"] = kMaxAttempts;
  // One job at a time, so no innocent job is ever charged (the next test has two slots).
  config["max_concurrent_jobs"] = 1;
  write_config(h, config);

  int crashes = 0;
  for (int run = 0; run < 2 * kMaxAttempts && !all_terminal(h, names); ++run) {
    ServeProcess serve(h, "run_job@poison.json");
    if (wait_terminal_or_exit(h, serve, names, 60.0)) {
      stop_gracefully(h, serve);
      break;
    }
    ASSERT_EQ(serve.wait_exit(1.0), kCrashExitCode) << h.spool_summary() << h.log_tail();
    ++crashes;
  }
  EXPECT_EQ(crashes, kMaxAttempts) << "each run of poison.json kills the worker";
  ASSERT_TRUE(all_terminal(h, names)) << h.spool_summary() << h.log_tail();

  const json result = h.result("poison.json");
  ASSERT_TRUE(result.is_object());
  EXPECT_EQ(result["error"].value("code", ""), "poison") << result.dump(2);
  EXPECT_EQ(result["error"].value("retryable", true), false);
  const std::string message = result["error"].value("message", "");
  EXPECT_NE(message.find("during " + std::to_string(kMaxAttempts) + " attempts"), std::string::npos)
      << message;
  for (int a = 1; a <= kMaxAttempts; ++a)
    EXPECT_NE(message.find("attempt-" + std::to_string(a)), std::string::npos) << message;
  // The result is written by the claim that refused to run it: attempt max_attempts + 1.
  EXPECT_EQ(result.value("attempt", 0), kMaxAttempts + 1);
  EXPECT_EQ(result["outputs"], json::array());
  // work/poison.json/ keeps the evidence: one folder per crashed attempt, none deferred.
  EXPECT_EQ(list_dir(h.dir("work") / "poison.json"),
            (Strings{"attempt-1", "attempt-2", "attempt-3"}));
  for (int a = 1; a <= kMaxAttempts; ++a) {
    const fs::path attempt = h.dir("work") / "poison.json" / ("attempt-" + std::to_string(a));
    EXPECT_TRUE(fs::is_regular_file(attempt / "claim.json")) << attempt;
    EXPECT_FALSE(entry_exists(attempt / "deferred.json")) << attempt;
  }
  Consistency allow;
  allow.folders = {{"poison.json", "failed"}};
  allow.kept_work = {"poison.json"};
  allow.schema = true;
  expect_consistent(h, names, allow);
  for (const std::string& n : names) {
    if (n == "poison.json") continue;
    EXPECT_EQ(h.result(n).value("attempt", 0), 1) << n;
  }
}

// Two slots: the innocent job is in flight beside the poison job when the worker dies, so its
// attempt is charged too. With max_attempts 2 it would fail as poison at the second crash if
// it ran beside the poison job again; suspects run alone, so only the poison job is charged.
TEST(CrashRecovery, SuspectsRunAloneSoAnInnocentJobBesideThePoisonJobIsNotFailed) {
  constexpr int kMaxAttempts = 2;
  ServiceHarness h("crash-poison-beside");
  h.generate_mesh("sphere", "sphere.ply");
  h.submit(make_job("innocent", "sphere.ply", 3000, 5));  // runs long beside the poison job
  if (!fs::exists(h.input_root() / "cube.ply")) h.generate_mesh("cube", "cube.ply");
  h.submit(make_job("poison", "cube.ply", kSamples, 7));
  const Strings names = {"innocent.json", "poison.json"};
  json config = h.config();
  config["max_attempts"] = kMaxAttempts;
  config["max_concurrent_jobs"] = 2;
  write_config(h, config);

  int crashes = 0;
  for (int run = 0; run < 2 * kMaxAttempts + 2 && !all_terminal(h, names); ++run) {
    ServeProcess serve(h, "run_job@poison.json");
    if (wait_terminal_or_exit(h, serve, names, 120.0)) {
      stop_gracefully(h, serve);
      break;
    }
    ASSERT_EQ(serve.wait_exit(1.0), kCrashExitCode) << h.spool_summary() << h.log_tail();
    ++crashes;
  }
  ASSERT_TRUE(all_terminal(h, names)) << h.spool_summary() << h.log_tail();
  EXPECT_EQ(crashes, kMaxAttempts) << "each run of poison.json kills the worker";
  EXPECT_EQ(h.result("poison.json")["error"].value("code", ""), "poison");
  const json innocent = h.result("innocent.json");
  EXPECT_EQ(innocent.value("status", ""), "succeeded") << innocent.dump(2);
  // Charged once (it was in flight at the first crash), then run alone: attempt 2.
  EXPECT_EQ(innocent.value("attempt", 0), 2) << innocent.dump(2);
  EXPECT_TRUE(h.log_has("job_runs_alone", "innocent.json") ||
              h.log_has("job_runs_alone", "poison.json"))
      << h.log_tail();
  Consistency allow;
  allow.folders = {{"poison.json", "failed"}};
  allow.kept_work = {"poison.json"};
  allow.schema = true;
  expect_consistent(h, names, allow);
}

// ---------------------------------------------------------------------------------------------
// kill -9 at random moments until everything is done: nothing lost, nothing committed twice.

std::size_t soak_job_count() {
  const char* value = std::getenv("BLUENOISE_SOAK_JOBS");
  if (value == nullptr || *value == '\0') return kThreadSanitizer ? 40 : 300;
  return static_cast<std::size_t>(std::strtoul(value, nullptr, 10));
}

TEST(CrashRecovery, KillNineSoakLosesAndDuplicatesNothing) {
  const std::size_t jobs = soak_job_count();
  ASSERT_GT(jobs, 0u) << "BLUENOISE_SOAK_JOBS must be a positive number";
  ServiceHarness h("crash-soak");
  // Uniform sampling (no classification): the run is then a small part of each job, so most
  // kills land in the claim/commit protocol and start-up recovery, which is what this tests.
  const Strings names = submit_cube_jobs(h, jobs, "soak", false);
  json config = h.config();
  // A kill of the whole service is not the job's fault; with the default of 3 a job that is in
  // flight at three kills would be failed as poison, which the poison test covers.
  config["max_attempts"] = 100;
  write_config(h, config);

  std::mt19937 rng(20261216);
  std::uniform_int_distribution<int> delay_ms(50, 400);
  constexpr double kTotalTimeout = kThreadSanitizer ? 480.0 : 240.0;
  const auto start = Clock::now();
  int kills = 0;
  bool done = false;
  for (int run = 0; !done && seconds_since(start) < kTotalTimeout; ++run) {
    ServeProcess serve(h, "");
    // Even runs are killed `delay` after the start (start-up, recovery, first claims); odd runs
    // `delay` after their first commit, so every second run makes progress however slow the
    // machine is (a delay shorter than one job would otherwise never let anything finish).
    if (run % 2 == 1) {
      const std::size_t before = list_dir(h.dir("done")).size();
      ASSERT_TRUE(wait_for_a_commit(h, serve, names, before, 60.0))
          << "no commit within 60 s of a restart\n"
          << h.spool_summary() << h.log_tail();
    }
    const double delay = delay_ms(rng) / 1e3;
    done = wait_terminal_or_exit(h, serve, names, delay);
    if (done) {
      // The last job may have committed just before the previous kill, so this run may only
      // be starting: it must recover the dead instance before it is stopped.
      stop_gracefully(h, serve);
    } else {
      ASSERT_TRUE(serve.running()) << "serve exited by itself\n" << h.log_tail();
      EXPECT_EQ(serve.stop(SIGKILL), 128 + SIGKILL);
      ++kills;
    }
  }
  const double seconds = seconds_since(start);
  ASSERT_TRUE(done) << "not every job was terminal after " << kTotalTimeout << " s and " << kills
                    << " kills\n"
                    << h.spool_summary();
  int max_attempt = 0, retried = 0;
  for (const std::string& n : names) {
    const int attempt = h.result(n).value("attempt", 0);
    max_attempt = std::max(max_attempt, attempt);
    if (attempt > 1) ++retried;
  }
  const std::vector<json> events = h.log_events();
  std::size_t recovered = 0, rolled_forward = 0;
  for (const json& e : events) {
    if (e.is_discarded() || e.value("event", "") != "job_recovered") continue;
    ++recovered;
    if (e.value("action", "") == "rolled_forward") ++rolled_forward;
  }
  std::printf(
      "[ soak ] %zu jobs, %d kills (SIGKILL), %.1f s, %d jobs ran more than once "
      "(max attempt %d), %zu claims recovered (%zu rolled forward)\n",
      jobs, kills, seconds, retried, max_attempt, recovered, rolled_forward);
  RecordProperty("kills", kills);
  // Kills must have hit jobs in flight, or this tested nothing.
  EXPECT_GT(kills, 0);
  EXPECT_GT(retried, 0) << "no job was ever interrupted";
  Consistency allow;
  allow.logged_commit = false;
  allow.schema = true;
  expect_consistent(h, names, allow);
}

}  // namespace
}  // namespace bluenoise::testing
