// SPDX-License-Identifier: MIT
#include "bluenoise/service/run_one.h"

#include <signal.h>
#include <unistd.h>

#include <atomic>
#include <charconv>
#include <chrono>
#include <condition_variable>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <mutex>
#include <thread>

#include "bluenoise/errors.h"
#include "bluenoise/service/event_log.h"
#include "bluenoise/service/job.h"
#include "bluenoise/service/job_runner.h"

namespace bluenoise::service {
namespace {

std::atomic<bool> g_stop{false};
void on_signal(int) { g_stop.store(true); }

std::string base_name(const std::string& path) {
  const std::size_t slash = path.rfind('/');
  return slash == std::string::npos ? path : path.substr(slash + 1);
}

std::optional<long> parse_index(const char* text) {
  if (text == nullptr || *text == '\0') return std::nullopt;
  long value = -1;
  const char* end = text + std::char_traits<char>::length(text);
  const auto [ptr, ec] = std::from_chars(text, end, value);
  if (ec != std::errc{} || ptr != end || value < 0)
    throw Error(ErrorCode::Usage, std::string("array index '") + text + "' is not a number >= 0");
  return value;
}

/// Stops the job at its timeout or when SIGTERM/SIGINT arrives.
class Watchdog {
 public:
  Watchdog(double timeout_s, std::atomic<bool>& cancel, std::atomic<bool>& timed_out)
      : thread_([this, timeout_s, &cancel, &timed_out] {
          const auto deadline =
              std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
          std::unique_lock lock(mutex_);
          while (!done_) {
            if (g_stop.load()) {
              cancel = true;
              return;
            }
            if (std::chrono::steady_clock::now() >= deadline) {
              timed_out = true;
              cancel = true;
              return;
            }
            wake_.wait_for(lock, std::chrono::milliseconds(50));
          }
        }) {}
  ~Watchdog() {
    {
      std::scoped_lock lock(mutex_);
      done_ = true;
    }
    wake_.notify_all();
    thread_.join();
  }

 private:
  std::mutex mutex_;
  std::condition_variable wake_;
  bool done_ = false;
  std::thread thread_;
};

}  // namespace

long array_index(const std::optional<long>& flag) {
  if (flag) {
    if (*flag < 0) throw Error(ErrorCode::Usage, "--index must be >= 0");
    return *flag;
  }
  for (const char* name : {"JOB_COMPLETION_INDEX", "SLURM_ARRAY_TASK_ID"})
    if (const std::optional<long> value = parse_index(std::getenv(name))) return *value;
  throw Error(ErrorCode::Usage,
              "--manifest needs --index N, JOB_COMPLETION_INDEX or SLURM_ARRAY_TASK_ID");
}

std::string manifest_entry(const std::string& manifest, long index) {
  std::ifstream in(manifest);
  if (!in) throw Error(ErrorCode::InputMissing, "cannot open manifest '" + manifest + "'");
  std::string line;
  long n = 0;
  while (std::getline(in, line)) {
    while (!line.empty() && (line.back() == '\r' || line.back() == ' ')) line.pop_back();
    if (line.empty() || line.front() == '#') continue;
    if (n++ == index) {
      if (line.front() == '/') return line;
      const std::size_t slash = manifest.rfind('/');
      return slash == std::string::npos ? line : manifest.substr(0, slash + 1) + line;
    }
  }
  throw Error(ErrorCode::Usage, "manifest '" + manifest + "' has " + std::to_string(n) +
                                    " jobs; index " + std::to_string(index) + " is out of range");
}

int run_one(const RunOneOptions& options) {
  const ServiceConfig& config = options.config;
  EventLog log(parse_log_format(config.log_format), config.log_level);
  const std::string job_path = options.job.empty()
                                   ? manifest_entry(options.manifest, array_index(options.index))
                                   : options.job;
  const std::string file_name = base_name(job_path);
  const std::string job_id = job_id_from_file_name(file_name).value_or(file_name);
  const std::string result_path =
      options.result.empty() ? join(config.output_root, job_id + ".result.json") : options.result;
  PosixFileSystem fs;
  if (fs.kind(job_path) == EntryKind::Missing)
    throw Error(ErrorCode::InputMissing, "job file '" + job_path + "' does not exist");

  if (fs.kind(result_path) == EntryKind::Regular) {  // committed by an earlier try
    const nlohmann::json old =
        nlohmann::json::parse(fs.read(result_path, 64u << 20), nullptr, false);
    log.info("already_committed", {{"job", file_name}, {"result", result_path}});
    if (old.is_object() && old.value("status", "") == "succeeded") return 0;
    if (old.is_object() && old.contains("error") && old["error"].is_object()) {
      const std::string code = old["error"].value("code", "internal");
      for (FailureKind k : {FailureKind::NotAJob, FailureKind::BadJob, FailureKind::BadMesh,
                            FailureKind::InputMissing, FailureKind::CannotCreateOutput,
                            FailureKind::Timeout, FailureKind::Poison})
        if (code == failure_code(k)) return exit_code(k);
    }
    return static_cast<int>(ErrorCode::Internal);
  }

  struct sigaction action {};
  action.sa_handler = on_signal;
  sigaction(SIGTERM, &action, nullptr);
  sigaction(SIGINT, &action, nullptr);

  const WorkerInfo worker = this_worker("run-one-" + std::to_string(getpid()));
  std::atomic<bool> cancel{false}, timed_out{false};
  double timeout_s = config.job.default_timeout_s;
  try {
    timeout_s =
        parse_job(fs.read(job_path, config.job.json.max_bytes), file_name, config.job).timeout_s;
  } catch (const std::exception&) {
    // run_job below reports what is wrong with the file
  }
  const double claimed =
      std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
  JobRun run;
  {
    Watchdog watchdog(timeout_s, cancel, timed_out);
    const JobContext context{
        .fs = fs,
        .config = config,
        .worker = worker,
        .cancel = CancelFlag{&cancel},
        .spool_root = {},  // no spool: only the output root's free space counts
        .on_stage = [&](std::string_view stage, double ms) {
          log.info("job_stage", {{"job", file_name}, {"stage", stage}, {"ms", ms}});
        }};
    log.info("job_started", {{"job", file_name}, {"path", job_path}});
    run = run_job(context, job_path, file_name, 1, JobTimes{std::nullopt, claimed});
  }
  if (run.cancelled && !timed_out) {
    log.warn("job_stopped", {{"job", file_name}, {"reason", "signal"}});
    return static_cast<int>(ErrorCode::Temporary);
  }
  if (run.cancelled) {
    const JobFailure failure{
        FailureKind::Timeout,
        file_name + ": stopped after limits.timeout_s = " + std::to_string(timeout_s) + " s"};
    run.disposition = Disposition::Failed;
    run.failure = failure;
    run.result =
        failure_result(run.job_id, failure, 1, worker, JobTimes{std::nullopt, claimed}, claimed);
  }
  if (run.disposition == Disposition::Deferred) {  // transient: no result, the task is retried
    log.warn("job_deferred", {{"job", file_name},
                              {"code", failure_code(run.failure->kind)},
                              {"message", run.failure->message}});
    return exit_code(run.failure->kind);
  }
  fs.make_dirs(parent_dir(result_path));
  if (!fs.write_atomic(result_path, json_text(run.result), true))
    log.warn("result_exists", {{"job", file_name}, {"result", result_path}});
  if (run.failure) {
    log.error("job_failed", {{"job", file_name},
                             {"code", failure_code(run.failure->kind)},
                             {"message", run.failure->message},
                             {"result", result_path}});
    return exit_code(run.failure->kind);
  }
  log.info("job_committed", {{"job", file_name},
                             {"samples", run.samples},
                             {"ms", run.result["timings_ms"].value("total", 0.0)},
                             {"result", result_path}});
  return 0;
}

}  // namespace bluenoise::service
