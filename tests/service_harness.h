// SPDX-License-Identifier: MIT
// Drives the real `bluenoise serve` / `run-one` processes for tests/test_service.cpp and
// tests/test_run_one.cpp: a spool with input and output roots in a fresh temp dir, job files
// dropped in atomically, the service as a child process (stderr to a log file) and waits that
// poll with a time limit and fail with the log tail instead of hanging.
#pragma once

#include <sys/types.h>

#include <chrono>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "cli_runner.h"

namespace bluenoise::testing {

/// A job file (schema_version 1) sampling `mesh` (relative to the input root) with N and the
/// seed, writing outputs.samples = "<job_id>/samples.ply".
nlohmann::json make_job(const std::string& job_id, const std::string& mesh, std::size_t n,
                        std::uint64_t seed);

/// Runs `env ENV bluenoise ARGS` (ENV like "JOB_COMPLETION_INDEX=2", both already shell-quoted):
/// the variables are set for the child only.
CommandResult run_bluenoise_env(const std::string& env, const std::string& args,
                                int timeout_s = 120);

/// Names in `dir` (dot-files included), sorted; empty when `dir` does not exist.
std::vector<std::string> list_dir(const std::filesystem::path& dir);
/// Paths of everything that is not a directory below `dir`, relative to it, sorted.
std::vector<std::string> list_files_below(const std::filesystem::path& dir);
/// True if `p` exists as any kind of entry (a dangling symlink counts; nothing is followed).
bool entry_exists(const std::filesystem::path& p);
/// The JSON in `p`, or a discarded value when it is missing or not JSON.
nlohmann::json read_json(const std::filesystem::path& p);
/// `text` as JSON lines: one value per line; lines that are not JSON objects become discarded
/// values, so callers can report them.
std::vector<nlohmann::json> parse_json_lines(const std::string& text);

/// argv of `bluenoise serve --spool SPOOL --config CONFIG`, plus --allow-root when the tests
/// run as root (the service refuses root otherwise).
std::vector<std::string> serve_command(const std::filesystem::path& spool,
                                       const std::filesystem::path& config);
/// The child side of a fork() that runs a service for a test: dies with the parent, default
/// signal handling, stdin/stdout to /dev/null, stderr appended to `log`, then execv(argv) (or
/// execve(argv, envp) when envp is given). Only async-signal-safe calls.
[[noreturn]] void exec_logged_child(pid_t parent, const char* log, char* const* argv,
                                    char* const* envp = nullptr);
/// Seconds of the steady clock since `start`.
double seconds_since(std::chrono::steady_clock::time_point start);
/// The last `lines` lines of `text`.
std::string tail_lines(const std::string& text, std::size_t lines);
/// True if `events` (log_events()) has one named `event` whose "job" is `job` ("" = any job).
bool has_event(const std::vector<nlohmann::json>& events, const std::string& event,
               const std::string& job);

/// A spool, input root and output root in a fresh temp dir, and a `bluenoise serve` on them.
class ServiceHarness {
 public:
  explicit ServiceHarness(const std::string& name);
  /// Kills a service still running (SIGKILL) and removes the temp dir unless the test failed.
  ~ServiceHarness();
  ServiceHarness(const ServiceHarness&) = delete;
  ServiceHarness& operator=(const ServiceHarness&) = delete;

  [[nodiscard]] const std::filesystem::path& root() const { return root_; }
  [[nodiscard]] const std::filesystem::path& spool() const { return spool_; }
  [[nodiscard]] const std::filesystem::path& input_root() const { return input_; }
  [[nodiscard]] const std::filesystem::path& output_root() const { return output_; }
  [[nodiscard]] std::filesystem::path dir(const std::string& sub) const { return spool_ / sub; }
  [[nodiscard]] std::filesystem::path log_path() const { return root_ / "serve.log"; }
  [[nodiscard]] std::filesystem::path config_path() const { return root_ / "service.json"; }

  /// The service configuration written by start(): roots, max_concurrent_jobs 2, threads 2,
  /// short timers (heartbeat 0.2 s, rescan 0.5 s, stale check 0.5 s), JSON log, no free-space
  /// floor. Change it before start().
  nlohmann::json& config() { return config_; }

  /// `bluenoise generate SHAPE` into the input root as `file`; returns the path (fails the test
  /// if generate fails).
  std::filesystem::path generate_mesh(const std::string& shape, const std::string& file);

  /// Writes a file into inbox/ the way producers must: into a staging folder, then rename.
  void drop(const std::string& name, const std::string& contents);
  /// drop("<job_id>.json", job).
  void submit(const nlohmann::json& job);
  /// Creates the spool layout's folders that tests fill before the service starts.
  void make_layout();

  /// Starts `bluenoise serve --spool S --config C EXTRA...` with stderr to log_path().
  void start(const std::vector<std::string>& extra_args = {});
  [[nodiscard]] pid_t pid() const { return pid_; }
  /// True while the child runs (reaps it when it has exited; exit_code() then has the status).
  bool alive();
  /// Sends `sig` and waits up to `timeout_s` for the exit; returns the exit code (128 + signal
  /// when killed by one) or nullopt on timeout (the child is then SIGKILLed and a failure added).
  std::optional<int> stop(int sig, double timeout_s = 20.0);
  [[nodiscard]] std::optional<int> exit_code() const { return exit_code_; }

  [[nodiscard]] std::string log_text() const;
  [[nodiscard]] std::string log_tail(std::size_t lines = 40) const;
  /// Log lines parsed as JSON (discarded values for lines that are not JSON objects).
  [[nodiscard]] std::vector<nlohmann::json> log_events() const;
  /// True if the log has an event `event` whose "job" field is `job` ("" = any job).
  [[nodiscard]] bool log_has(const std::string& event, const std::string& job = "") const;

  /// Polls `condition` every 50 ms for up to `timeout_s`. On timeout adds a test failure naming
  /// `what`, with the spool listing and the log tail, and returns false. Stops early (false) if
  /// the service exits unexpectedly.
  bool wait_for(const std::function<bool()>& condition, double timeout_s, const std::string& what);
  /// Waits until every job file name is in done/, failed/ or rejected/ with its result committed.
  bool wait_for_terminal(const std::vector<std::string>& names, double timeout_s);

  /// The spool folders holding an entry `name`: any of "inbox", "claimed" (any instance),
  /// "deferred", "done", "failed", "rejected".
  [[nodiscard]] std::vector<std::string> locations(const std::string& name) const;
  /// The single terminal folder of `name` ("done", "failed", "rejected"), or "".
  [[nodiscard]] std::string terminal_folder(const std::string& name) const;
  [[nodiscard]] std::filesystem::path result_path(const std::string& name) const {
    return spool_ / "results" / name;
  }
  [[nodiscard]] nlohmann::json result(const std::string& name) const {
    return read_json(result_path(name));
  }
  /// One line per spool folder with its entries, for failure messages.
  [[nodiscard]] std::string spool_summary() const;

 private:
  std::filesystem::path root_, spool_, input_, output_, staging_;
  nlohmann::json config_;
  pid_t pid_ = -1;
  std::optional<int> exit_code_;
  bool expect_running_ = false;
};

}  // namespace bluenoise::testing

namespace bluenoise::testing {

/// One `bluenoise serve --spool S --config C EXTRA...` child with stderr to its own log file.
/// ServiceHarness runs one service on a spool it owns; several ServiceProcesses may share one
/// spool (tests/test_reliability.cpp), each with its own instance_id (write_instance_config()).
class ServiceProcess {
 public:
  ServiceProcess(std::filesystem::path spool, std::filesystem::path config_file,
                 std::filesystem::path log_file);
  /// SIGKILLs the child if it still runs (paused or not).
  ~ServiceProcess();
  ServiceProcess(const ServiceProcess&) = delete;
  ServiceProcess& operator=(const ServiceProcess&) = delete;

  /// Forks and execs the service; the child dies with the test process (PR_SET_PDEATHSIG).
  void start(const std::vector<std::string>& extra_args = {});
  [[nodiscard]] pid_t pid() const { return pid_; }
  /// True while the child runs or is paused (reaps it when it has exited).
  bool alive();
  /// Sends `sig` and waits up to `timeout_s` for the exit; returns the exit code (128 + signal
  /// when killed by one) or nullopt on timeout (the child is then SIGKILLed, a failure added).
  std::optional<int> stop(int sig, double timeout_s = 20.0);
  [[nodiscard]] std::optional<int> exit_code() const { return exit_code_; }

  [[nodiscard]] const std::filesystem::path& log_path() const { return log_; }
  [[nodiscard]] std::string log_text() const;
  [[nodiscard]] std::string log_tail(std::size_t lines = 40) const;
  /// Log lines parsed as JSON (discarded values for lines that are not JSON objects).
  [[nodiscard]] std::vector<nlohmann::json> log_events() const;
  /// True if the log has an event `event` whose "job" field is `job` ("" = any job).
  [[nodiscard]] bool log_has(const std::string& event, const std::string& job = "") const;

 private:
  std::filesystem::path spool_, config_, log_;
  pid_t pid_ = -1;
  std::optional<int> exit_code_;
};

/// Writes `config` with "instance_id" set to `instance` as <h.root()>/service-<instance>.json
/// and returns its path.
std::filesystem::path write_instance_config(const ServiceHarness& h, nlohmann::json config,
                                            const std::string& instance);

/// Drops many files into h's inbox/ the way producers must (written into a staging folder on
/// the same file system, then renamed in), with plain write+rename and no per-file checks
/// beyond a failure count: fast enough for tens of thousands. Returns how many failed.
std::size_t drop_many(const ServiceHarness& h,
                      const std::vector<std::pair<std::string, std::string>>& files);

/// SIGSTOP to `pid`, then waits until /proc says it is stopped; false on timeout.
bool pause_process(pid_t pid, double timeout_s = 10.0);
/// SIGCONT to `pid`.
void resume_process(pid_t pid);

/// Polls `condition` every `interval_s` for up to `timeout_s`; true as soon as it holds.
bool poll_until(const std::function<bool()>& condition, double timeout_s, double interval_s = 0.02);

}  // namespace bluenoise::testing
