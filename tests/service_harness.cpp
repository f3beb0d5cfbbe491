// SPDX-License-Identifier: MIT
#include "service_harness.h"

#include <fcntl.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <thread>

#include "test_support.h"

namespace bluenoise::testing {
namespace {

namespace fs = std::filesystem;

using Clock = std::chrono::steady_clock;

void write_bytes(const fs::path& p, const std::string& contents) {
  std::ofstream out(p, std::ios::binary | std::ios::trunc);
  out << contents;
  out.close();
  if (!out) ADD_FAILURE() << "cannot write " << p;
}

int decode_status(int status) {
  if (WIFEXITED(status)) return WEXITSTATUS(status);
  if (WIFSIGNALED(status)) return 128 + WTERMSIG(status);
  return -1;
}

}  // namespace

void exec_logged_child(pid_t parent, const char* log, char* const* argv, char* const* envp) {
  ::prctl(PR_SET_PDEATHSIG, SIGKILL);
  if (::getppid() != parent) ::_exit(127);
  sigset_t none;
  sigemptyset(&none);
  ::sigprocmask(SIG_SETMASK, &none, nullptr);
  for (const int sig : {SIGTERM, SIGINT, SIGPIPE}) ::signal(sig, SIG_DFL);
  const int log_fd = ::open(log, O_WRONLY | O_CREAT | O_APPEND, 0644);
  const int null_fd = ::open("/dev/null", O_RDWR);
  if (log_fd < 0 || null_fd < 0) ::_exit(127);
  ::dup2(null_fd, 0);
  ::dup2(null_fd, 1);
  ::dup2(log_fd, 2);
  if (envp != nullptr) {
    ::execve(argv[0], argv, envp);
  } else {
    ::execv(argv[0], argv);
  }
  ::_exit(127);
}

double seconds_since(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

std::string tail_lines(const std::string& text, std::size_t lines) {
  std::size_t begin = text.size();
  for (std::size_t n = 0; begin > 0 && n <= lines;) {
    --begin;
    if (text[begin] == '\n') ++n;
  }
  return text.substr(begin);
}

std::vector<std::string> serve_command(const std::filesystem::path& spool,
                                       const std::filesystem::path& config) {
  std::vector<std::string> args = {
      bluenoise_binary().string(), "serve", "--spool", spool.string(), "--config", config.string()};
  if (::geteuid() == 0) args.emplace_back("--allow-root");
  return args;
}

bool has_event(const std::vector<nlohmann::json>& events, const std::string& event,
               const std::string& job) {
  for (const nlohmann::json& e : events) {
    if (e.is_discarded() || e.value("event", "") != event) continue;
    if (job.empty() || e.value("job", "") == job) return true;
  }
  return false;
}

nlohmann::json make_job(const std::string& job_id, const std::string& mesh, std::size_t n,
                        std::uint64_t seed) {
  return {{"schema_version", 1},
          {"job_id", job_id},
          {"input", {{"mesh", mesh}}},
          {"sampling", {{"target_samples", n}, {"seed", seed}}},
          {"outputs", {{"samples", job_id + "/samples.ply"}}}};
}

CommandResult run_bluenoise_env(const std::string& env, const std::string& args, int timeout_s) {
  const auto err =
      fs::temp_directory_path() / ("bluenoise-stderr-env-" + std::to_string(::getpid()) + ".txt");
  const std::string cmd = "env " + env + " timeout -s KILL " + std::to_string(timeout_s) + " " +
                          quoted(bluenoise_binary()) + " " + args + " 2>" + quoted(err) +
                          " >/dev/null";
  const int status = std::system(cmd.c_str());
  CommandResult r;
  r.stderr_text = read_file(err);
  fs::remove(err);
  r.exit_code = decode_status(status);
  return r;
}

std::vector<std::string> list_dir(const fs::path& dir) {
  std::vector<std::string> names;
  std::error_code ec;
  for (fs::directory_iterator it(dir, ec), end; !ec && it != end; it.increment(ec))
    names.push_back(it->path().filename().string());
  std::sort(names.begin(), names.end());
  return names;
}

std::vector<std::string> list_files_below(const fs::path& dir) {
  std::vector<std::string> files;
  std::error_code ec;
  for (fs::recursive_directory_iterator it(dir, ec), end; !ec && it != end; it.increment(ec)) {
    if (!it->is_directory(ec)) files.push_back(fs::relative(it->path(), dir).string());
  }
  std::sort(files.begin(), files.end());
  return files;
}

bool entry_exists(const fs::path& p) {
  std::error_code ec;
  return fs::symlink_status(p, ec).type() != fs::file_type::not_found && !ec;
}

nlohmann::json read_json(const fs::path& p) {
  std::error_code ec;
  if (!fs::is_regular_file(p, ec)) return nlohmann::json::value_t::discarded;
  return nlohmann::json::parse(read_file(p), nullptr, false);
}

std::vector<nlohmann::json> parse_json_lines(const std::string& text) {
  std::vector<nlohmann::json> values;
  std::istringstream lines(text);
  for (std::string line; std::getline(lines, line);) {
    nlohmann::json value = nlohmann::json::parse(line, nullptr, false);
    if (!value.is_object()) value = nlohmann::json::value_t::discarded;
    values.push_back(std::move(value));
  }
  return values;
}

ServiceHarness::ServiceHarness(const std::string& name)
    : root_(fresh_temp_dir(name)),
      spool_(root_ / "spool"),
      input_(root_ / "in"),
      output_(root_ / "out"),
      staging_(root_ / "staging") {
  for (const fs::path& p : {spool_, input_, output_, staging_}) fs::create_directories(p);
  config_ = {{"input_root", input_.string()}, {"output_root", output_.string()},
             {"max_concurrent_jobs", 2},      {"threads", 2},
             {"heartbeat_interval_s", 0.2},   {"rescan_interval_s", 0.5},
             {"stale_check_interval_s", 0.5}, {"drain_timeout_s", 5.0},
             {"backoff_initial_s", 0.2},      {"backoff_max_s", 1.0},
             {"log_format", "json"},          {"min_free_bytes", 0}};
}

ServiceHarness::~ServiceHarness() {
  if (pid_ > 0 && !exit_code_) {
    ::kill(pid_, SIGKILL);
    int status = 0;
    if (::waitpid(pid_, &status, 0) == pid_) exit_code_ = decode_status(status);
  }
  if (::testing::Test::HasFailure()) {
    std::printf("[ harness ] kept %s for inspection (service log: %s)\n", root_.c_str(),
                log_path().c_str());
  } else {
    std::error_code ec;
    fs::remove_all(root_, ec);
  }
}

fs::path ServiceHarness::generate_mesh(const std::string& shape, const std::string& file) {
  const fs::path out = input_ / file;
  fs::create_directories(out.parent_path());
  const CommandResult r = run_bluenoise("generate " + shape + " -o " + quoted(out), 60);
  EXPECT_EQ(r.exit_code, 0) << "bluenoise generate " << shape << ": " << r.stderr_text;
  return out;
}

void ServiceHarness::make_layout() {
  for (const char* sub : {"inbox", "claimed", "work", "deferred", "done", "failed", "rejected",
                          "results", "instances"})
    fs::create_directories(spool_ / sub);
}

void ServiceHarness::drop(const std::string& name, const std::string& contents) {
  fs::create_directories(spool_ / "inbox");
  const fs::path staged = staging_ / (name + ".staged");
  write_bytes(staged, contents);
  std::error_code ec;
  fs::rename(staged, spool_ / "inbox" / name, ec);
  if (ec) ADD_FAILURE() << "cannot rename " << staged << " into inbox/: " << ec.message();
}

void ServiceHarness::submit(const nlohmann::json& job) {
  drop(job.at("job_id").get<std::string>() + ".json", job.dump(2) + "\n");
}

void ServiceHarness::start(const std::vector<std::string>& extra_args) {
  ASSERT_LT(pid_, 0) << "the harness runs one service at a time";
  write_bytes(config_path(), config_.dump(2) + "\n");
  std::vector<std::string> args = serve_command(spool_, config_path());
  args.insert(args.end(), extra_args.begin(), extra_args.end());
  std::vector<char*> argv;
  for (std::string& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  const std::string log = log_path().string();

  const pid_t parent = ::getpid();
  const pid_t pid = ::fork();
  ASSERT_GE(pid, 0) << "fork failed";
  if (pid == 0) exec_logged_child(parent, log.c_str(), argv.data());
  pid_ = pid;
  exit_code_.reset();
  expect_running_ = true;
}

bool ServiceHarness::alive() {
  if (pid_ <= 0 || exit_code_) return false;
  int status = 0;
  const pid_t r = ::waitpid(pid_, &status, WNOHANG);
  if (r == 0) return true;
  if (r == pid_) exit_code_ = decode_status(status);
  return false;
}

std::optional<int> ServiceHarness::stop(int sig, double timeout_s) {
  if (!alive()) {
    ADD_FAILURE() << "stop(" << sig << "): the service is not running (exit code "
                  << (exit_code_ ? std::to_string(*exit_code_) : "none") << ")\nlog tail:\n"
                  << log_tail();
    return exit_code_;
  }
  expect_running_ = false;
  ::kill(pid_, sig);
  const auto start = Clock::now();
  while (seconds_since(start) < timeout_s) {
    if (!alive()) return exit_code_;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  ADD_FAILURE() << "the service did not exit within " << timeout_s << " s of signal " << sig
                << "; killing it\n"
                << spool_summary() << "log tail:\n"
                << log_tail();
  ::kill(pid_, SIGKILL);
  int status = 0;
  if (::waitpid(pid_, &status, 0) == pid_) exit_code_ = decode_status(status);
  return std::nullopt;
}

std::string ServiceHarness::log_text() const { return read_file(log_path()); }

std::string ServiceHarness::log_tail(std::size_t lines) const {
  return tail_lines(log_text(), lines);
}

std::vector<nlohmann::json> ServiceHarness::log_events() const {
  return parse_json_lines(log_text());
}

bool ServiceHarness::log_has(const std::string& event, const std::string& job) const {
  return has_event(log_events(), event, job);
}

bool ServiceHarness::wait_for(const std::function<bool()>& condition, double timeout_s,
                              const std::string& what) {
  const auto start = Clock::now();
  for (;;) {
    if (condition()) return true;
    if (expect_running_ && !alive()) {
      if (condition()) return true;
      ADD_FAILURE() << "while waiting for " << what << ": the service exited with code "
                    << (exit_code_ ? std::to_string(*exit_code_) : "?") << " after "
                    << seconds_since(start) << " s\n"
                    << spool_summary() << "log tail:\n"
                    << log_tail();
      return false;
    }
    if (seconds_since(start) > timeout_s) {
      ADD_FAILURE() << "timed out after " << timeout_s << " s waiting for " << what << "\n"
                    << spool_summary() << "log tail:\n"
                    << log_tail();
      return false;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
}

bool ServiceHarness::wait_for_terminal(const std::vector<std::string>& names, double timeout_s) {
  std::size_t settled = 0;  // names before this one are known to be terminal
  return wait_for(
      [&] {
        while (settled < names.size() && !terminal_folder(names[settled]).empty() &&
               entry_exists(result_path(names[settled])))
          ++settled;
        return settled == names.size();
      },
      timeout_s, std::to_string(names.size()) + " job(s) to reach done/, failed/ or rejected/");
}

std::vector<std::string> ServiceHarness::locations(const std::string& name) const {
  std::vector<std::string> found;
  for (const char* sub : {"inbox", "deferred", "done", "failed", "rejected"})
    if (entry_exists(spool_ / sub / name)) found.emplace_back(sub);
  for (const std::string& instance : list_dir(spool_ / "claimed"))
    if (entry_exists(spool_ / "claimed" / instance / name)) found.emplace_back("claimed");
  return found;
}

std::string ServiceHarness::terminal_folder(const std::string& name) const {
  for (const char* sub : {"done", "failed", "rejected"})
    if (entry_exists(spool_ / sub / name)) return sub;
  return "";
}

std::string ServiceHarness::spool_summary() const {
  std::ostringstream out;
  out << "spool " << spool_.string() << ":\n";
  for (const char* sub : {"inbox", "claimed", "deferred", "done", "failed", "rejected", "results",
                          "work", "instances"}) {
    const std::vector<std::string> files = list_files_below(spool_ / sub);
    out << "  " << sub << "/ (" << files.size() << "):";
    for (std::size_t i = 0; i < files.size() && i < 12; ++i) out << " " << files[i];
    if (files.size() > 12) out << " ...";
    out << "\n";
  }
  return out.str();
}

}  // namespace bluenoise::testing

// ---- Several services on one spool (tests/test_reliability.cpp) ----

namespace bluenoise::testing {
namespace {

/// The state letter of /proc/<pid>/stat ('R', 'S', 'T' ...), or '?' if it cannot be read.
char process_state(pid_t pid) {
  const std::string stat = read_file("/proc/" + std::to_string(pid) + "/stat");
  const std::size_t paren = stat.rfind(')');  // the command name may contain spaces
  return paren != std::string::npos && paren + 2 < stat.size() ? stat[paren + 2] : '?';
}

}  // namespace

ServiceProcess::ServiceProcess(fs::path spool, fs::path config_file, fs::path log_file)
    : spool_(std::move(spool)), config_(std::move(config_file)), log_(std::move(log_file)) {}

ServiceProcess::~ServiceProcess() {
  if (pid_ <= 0 || exit_code_) return;
  ::kill(pid_, SIGKILL);
  int status = 0;
  if (::waitpid(pid_, &status, 0) == pid_) exit_code_ = decode_status(status);
}

void ServiceProcess::start(const std::vector<std::string>& extra_args) {
  ASSERT_TRUE(pid_ < 0 || exit_code_) << "this ServiceProcess is already running";
  std::vector<std::string> args = serve_command(spool_, config_);
  args.insert(args.end(), extra_args.begin(), extra_args.end());
  std::vector<char*> argv;
  for (std::string& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  const std::string log = log_.string();
  const pid_t parent = ::getpid();
  const pid_t pid = ::fork();
  ASSERT_GE(pid, 0) << "fork failed";
  if (pid == 0) exec_logged_child(parent, log.c_str(), argv.data());
  pid_ = pid;
  exit_code_.reset();
}

bool ServiceProcess::alive() {
  if (pid_ <= 0 || exit_code_) return false;
  int status = 0;
  const pid_t r = ::waitpid(pid_, &status, WNOHANG);
  if (r == 0) return true;
  if (r == pid_) exit_code_ = decode_status(status);
  return false;
}

std::optional<int> ServiceProcess::stop(int sig, double timeout_s) {
  if (!alive()) {
    ADD_FAILURE() << "stop(" << sig << "): " << log_ << " is not running (exit code "
                  << (exit_code_ ? std::to_string(*exit_code_) : "none") << ")\nlog tail:\n"
                  << log_tail();
    return exit_code_;
  }
  ::kill(pid_, sig);
  if (poll_until([&] { return !alive(); }, timeout_s)) return exit_code_;
  ADD_FAILURE() << "the service did not exit within " << timeout_s << " s of signal " << sig
                << "; killing it\nlog tail (" << log_ << "):\n"
                << log_tail();
  ::kill(pid_, SIGKILL);
  int status = 0;
  if (::waitpid(pid_, &status, 0) == pid_) exit_code_ = decode_status(status);
  return std::nullopt;
}

std::string ServiceProcess::log_text() const { return read_file(log_); }

std::string ServiceProcess::log_tail(std::size_t lines) const {
  return tail_lines(log_text(), lines);
}

std::vector<nlohmann::json> ServiceProcess::log_events() const {
  return parse_json_lines(log_text());
}

bool ServiceProcess::log_has(const std::string& event, const std::string& job) const {
  return has_event(log_events(), event, job);
}

fs::path write_instance_config(const ServiceHarness& h, nlohmann::json config,
                               const std::string& instance) {
  config["instance_id"] = instance;
  const fs::path path = h.root() / ("service-" + instance + ".json");
  write_bytes(path, config.dump(2) + "\n");
  return path;
}

std::size_t drop_many(const ServiceHarness& h,
                      const std::vector<std::pair<std::string, std::string>>& files) {
  const fs::path staging = h.root() / "bulk-staging";
  const fs::path inbox = h.spool() / "inbox";
  fs::create_directories(staging);
  fs::create_directories(inbox);
  std::size_t failures = 0;
  for (const auto& [name, contents] : files) {
    const std::string staged = (staging / name).string();
    const int fd = ::open(staged.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
    const bool written = fd >= 0 && ::write(fd, contents.data(), contents.size()) ==
                                        static_cast<ssize_t>(contents.size());
    if (fd >= 0) ::close(fd);
    if (!written || ::rename(staged.c_str(), (inbox / name).c_str()) != 0) ++failures;
  }
  return failures;
}

bool pause_process(pid_t pid, double timeout_s) {
  if (::kill(pid, SIGSTOP) != 0) return false;
  return poll_until([&] { return process_state(pid) == 'T'; }, timeout_s);
}

void resume_process(pid_t pid) { ::kill(pid, SIGCONT); }

bool poll_until(const std::function<bool()>& condition, double timeout_s, double interval_s) {
  const auto start = Clock::now();
  for (;;) {
    if (condition()) return true;
    if (seconds_since(start) > timeout_s) return condition();
    std::this_thread::sleep_for(std::chrono::duration<double>(interval_s));
  }
}

}  // namespace bluenoise::testing
