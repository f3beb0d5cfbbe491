// SPDX-License-Identifier: MIT
#include "bluenoise/service/run_one.h"

#include <fmt/format.h>
#include <signal.h>
#include <tbb/global_control.h>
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

bool is_set(const char* name) {
  const char* value = std::getenv(name);
  return value != nullptr && *value != '\0';
}

/// The index in environment variable `name`; nullopt when it is unset or empty.
std::optional<long> index_variable(const char* name) {
  const char* text = std::getenv(name);
  if (text == nullptr || *text == '\0') return std::nullopt;
  long value = -1;
  const char* end = text + std::char_traits<char>::length(text);
  const auto [ptr, ec] = std::from_chars(text, end, value);
  if (ec != std::errc{} || ptr != end || value < 0)
    throw Error(ErrorCode::Usage,
                std::string(name) + "='" + text + "' is not an array index (a number >= 0)");
  return value;
}

/// Removes the temp files write_atomic leaves when a run is killed (".<name>.tmp-<pid>-<n>"
/// next to `path`); only called under the job's lock, so none of them is in use.
int sweep_temp_files(FileSystem& fs, const std::string& path) {
  std::string prefix = ".";  // appended, not operator+: GCC 12's -Wrestrict false positive
  prefix.append(base_name(path)).append(".tmp-");
  int removed = 0;
  for (const DirEntry& e : fs.list(parent_dir(path)))
    if (e.kind == EntryKind::Regular && e.name.starts_with(prefix)) {
      fs.remove(join(parent_dir(path), e.name));
      ++removed;
    }
  return removed;
}

/// The exit code of a committed result (0 when it succeeded).
int committed_exit_code(const nlohmann::json& old) {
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

/// The committed result at `path`, if any; throws Error(Usage) if it is another job's (one
/// --result file shared by the tasks of an array would otherwise lose all jobs but the first).
std::optional<nlohmann::json> committed_result(FileSystem& fs, const std::string& path,
                                               const std::string& job_id) {
  if (fs.kind(path) != EntryKind::Regular) return std::nullopt;
  nlohmann::json old = nlohmann::json::parse(fs.read(path, 64u << 20), nullptr, false);
  const std::string owner =
      old.is_object() && old.contains("job_id") && old["job_id"].is_string() ? old["job_id"] : "";
  if (owner != job_id)
    throw Error(ErrorCode::Usage, "result file '" + path + "' holds the result of job '" + owner +
                                      "', not of '" + job_id +
                                      "': give each job its own --result (the default is "
                                      "<output_root>/<job_id>.result.json)");
  return old;
}

/// Stops the job at its timeout or when SIGTERM/SIGINT arrives. The deadline is a monotonic
/// local timer (steady_clock), not the Clock: a timeout must hold even when the system time is
/// set, and run-one has no fake clock to obey.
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

/// The spec, when the file is a valid job: its timeout and outputs (run_job reports what is
/// wrong with a bad one).
std::optional<JobSpec> try_parse_job(FileSystem& fs, const ServiceConfig& config,
                                     const std::string& job_path, const std::string& file_name) {
  std::optional<JobSpec> spec;
  try {
    spec = parse_job(fs.read(job_path, config.job.json.max_bytes), file_name, config.job);
  } catch (const std::exception&) {
  }
  return spec;
}

/// SIGTERM and SIGINT set g_stop, which the Watchdog and the wait for the lock obey.
void install_stop_handlers() {
  struct sigaction action {};
  action.sa_handler = on_signal;
  sigaction(SIGTERM, &action, nullptr);
  sigaction(SIGINT, &action, nullptr);
}

/// One run of this job at a time: a second waits (for at most the job's timeout and a
/// minute), then finds the first one's result. Null when it gave up (logged as job_stopped).
std::unique_ptr<FileLock> lock_job(FileSystem& fs, EventLog& log, const ServiceConfig& config,
                                   const std::string& job_id, const std::string& file_name,
                                   double timeout_s) {
  fs.make_dirs(config.output_root);
  const std::string lock_path = join(config.output_root, "." + job_id + ".lock");
  std::unique_ptr<FileLock> lock = fs.try_lock(lock_path);
  if (!lock) {
    log.info("job_locked", {{"job", file_name}, {"lock", lock_path}});
    const auto give_up =
        std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s + 60.0);
    while (!lock && !g_stop.load() && std::chrono::steady_clock::now() < give_up) {
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
      lock = fs.try_lock(lock_path);
    }
    if (!lock) log.warn("job_stopped", {{"job", file_name}, {"reason", "locked by another run"}});
  }
  return lock;
}

/// Removes what killed runs of this job left behind: temp files next to its result (the
/// default one) and next to its outputs (when the spec names them).
void remove_stale_temp_files(FileSystem& fs, EventLog& log, const RunOneOptions& options,
                             const std::optional<JobSpec>& spec, const std::string& result_path,
                             const std::string& file_name) {
  const ServiceConfig& config = options.config;
  int swept = options.result.empty() ? sweep_temp_files(fs, result_path) : 0;
  if (spec) {
    swept += sweep_temp_files(fs, join(config.output_root, spec->samples_out));
    if (!spec->mesh_out.empty())
      swept += sweep_temp_files(fs, join(config.output_root, spec->mesh_out));
  }
  if (swept > 0) log.info("temp_files_removed", {{"job", file_name}, {"count", swept}});
}

/// Where and when the job runs, and how it is logged.
struct RunSetting {
  FileSystem& fs;
  const ServiceConfig& config;
  EventLog& log;
  const std::string& job_path;
  const std::string& file_name;
  double timeout_s = 0.0;
  const WorkerInfo& worker;
  const Clock& clock;
  double claimed = 0.0;
};

/// Runs the job under a Watchdog, logging its start, stages and progress; `timed_out` tells
/// whether the watchdog stopped it at its timeout (else a cancelled run was stopped by a signal).
JobRun run_watched(const RunSetting& s, bool& timed_out) {
  std::atomic<bool> cancel{false}, watchdog_timed_out{false};
  JobRun run;
  {
    Watchdog watchdog(s.timeout_s, cancel, watchdog_timed_out);
    const JobContext context{
        .fs = s.fs,
        .config = s.config,
        .worker = s.worker,
        .clock = s.clock,
        .cancel = CancelFlag{&cancel},
        .spool_root = {},  // no spool: only the output root's free space counts
        .on_stage =
            [&](std::string_view stage, double ms) {
              s.log.info("job_stage", {{"job", s.file_name}, {"stage", stage}, {"ms", ms}});
            },
        .on_progress =
            [&](std::string_view line) {
              s.log.info("job_progress", {{"job", s.file_name}, {"message", line}});
            },
    };
    s.log.info("job_started", {{"job", s.file_name},
                               {"path", s.job_path},
                               {"threads", tbb::global_control::active_value(
                                               tbb::global_control::max_allowed_parallelism)}});
    run = run_job(context, s.job_path, s.file_name, 1, JobTimes{std::nullopt, s.claimed});
  }
  timed_out = watchdog_timed_out;
  return run;
}

/// Turns a run the watchdog stopped at its timeout into a failed one with a timeout result.
void fail_as_timed_out(JobRun& run, const RunSetting& s) {
  const JobFailure failure{
      FailureKind::Timeout,
      s.file_name + ": stopped after limits.timeout_s = " + fmt::format("{}", s.timeout_s) + " s"};
  run.disposition = Disposition::Failed;
  run.failure = failure;
  run.result = failure_result(run.job_id, failure, 1, s.worker, JobTimes{std::nullopt, s.claimed},
                              s.claimed);
}

/// Commits the run's result (unless it was deferred) and logs the outcome; returns the exit code.
int commit_run(FileSystem& fs, EventLog& log, const JobRun& run, const std::string& result_path,
               const std::string& job_id, const std::string& file_name) {
  if (run.disposition == Disposition::Deferred) {  // transient: no result, the task is retried
    log.warn("job_deferred", {{"job", file_name},
                              {"code", failure_code(run.failure->kind)},
                              {"message", run.failure->message}});
    return exit_code(run.failure->kind);
  }
  fs.make_dirs(parent_dir(result_path));
  if (!fs.write_atomic(result_path, json_text(run.result), true)) {
    // Not another run of this job (the lock), so another job's result (a shared --result),
    // which committed_result reports; or a result of this job written without the lock.
    if (const std::optional<nlohmann::json> old = committed_result(fs, result_path, job_id)) {
      log.warn("result_exists", {{"job", file_name}, {"result", result_path}});
      return committed_exit_code(*old);
    }
  }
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

}  // namespace

long array_index(const std::optional<long>& flag) {
  if (flag) {
    if (*flag < 0)
      throw Error(ErrorCode::Usage,
                  "--index " + std::to_string(*flag) + " is negative: manifest lines count from 0");
    return *flag;
  }
  const std::optional<long> kubernetes = index_variable("JOB_COMPLETION_INDEX");
  const std::optional<long> slurm = index_variable("SLURM_ARRAY_TASK_ID");
  if (is_set("SLURM_JOB_ID")) {  // Slurm sets it in every task; sbatch exports the rest
    if (!slurm)
      throw Error(ErrorCode::Usage,
                  "running in Slurm job " + std::string(std::getenv("SLURM_JOB_ID")) +
                      ", which is not an array task (no SLURM_ARRAY_TASK_ID): submit with "
                      "sbatch --array=0-(N-1), or pass --index");
    return *slurm;
  }
  if (is_set("KUBERNETES_SERVICE_HOST") && kubernetes) return *kubernetes;
  if (kubernetes && slurm && *kubernetes != *slurm)
    throw Error(ErrorCode::Usage,
                "JOB_COMPLETION_INDEX=" + std::to_string(*kubernetes) +
                    " and SLURM_ARRAY_TASK_ID=" + std::to_string(*slurm) +
                    " disagree and neither engine is recognisable (no SLURM_JOB_ID, no "
                    "KUBERNETES_SERVICE_HOST): unset the stray one or pass --index");
  if (kubernetes) return *kubernetes;
  if (slurm) return *slurm;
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
  PosixFileSystem fs;
  if (fs.kind(job_path) == EntryKind::Missing)
    throw Error(ErrorCode::InputMissing, "job file '" + job_path + "' does not exist");
  const std::optional<JobSpec> spec = try_parse_job(fs, config, job_path, file_name);
  const std::string job_id =
      spec ? spec->job_id : job_id_from_file_name(file_name).value_or(file_name);
  const std::string result_path =
      options.result.empty() ? join(config.output_root, job_id + ".result.json") : options.result;
  const double timeout_s = spec ? spec->timeout_s : config.job.default_timeout_s;
  install_stop_handlers();

  const std::unique_ptr<FileLock> lock = lock_job(fs, log, config, job_id, file_name, timeout_s);
  if (!lock) return static_cast<int>(ErrorCode::Temporary);
  if (const std::optional<nlohmann::json> old = committed_result(fs, result_path, job_id)) {
    log.info("already_committed", {{"job", file_name}, {"result", result_path}});
    return committed_exit_code(*old);
  }
  remove_stale_temp_files(fs, log, options, spec, result_path, file_name);

  std::optional<tbb::global_control> threads;  // `threads` of --config (0: every core)
  if (config.threads > 0)
    threads.emplace(tbb::global_control::max_allowed_parallelism,
                    static_cast<std::size_t>(config.threads));
  const WorkerInfo worker = this_worker("run-one-" + std::to_string(getpid()));
  const SystemClock clock;
  const RunSetting setting{.fs = fs,
                           .config = config,
                           .log = log,
                           .job_path = job_path,
                           .file_name = file_name,
                           .timeout_s = timeout_s,
                           .worker = worker,
                           .clock = clock,
                           .claimed = clock.now()};
  bool timed_out = false;
  JobRun run = run_watched(setting, timed_out);
  if (run.cancelled && !timed_out) {
    log.warn("job_stopped", {{"job", file_name}, {"reason", "signal"}});
    return static_cast<int>(ErrorCode::Temporary);
  }
  if (run.cancelled) fail_as_timed_out(run, setting);
  return commit_run(fs, log, run, result_path, job_id, file_name);
}

int run_one_command(RunOneOptions options, const std::function<ServiceConfig()>& load_config) {
  LogFormat format = LogFormat::Json;  // until the configuration says otherwise
  std::string level = "info";
  const auto failed = [&](int code, const std::string& message) {
    EventLog(format, level).error("run_one_failed", {{"exit_code", code}, {"message", message}});
    return code;
  };
  try {
    if (options.job.empty() == options.manifest.empty())
      throw Error(ErrorCode::Usage, "run-one needs a job file or --manifest (not both)");
    options.config = load_config();
    format = parse_log_format(options.config.log_format);
    level = options.config.log_level;
    return run_one(options);
  } catch (const Error& e) {
    return failed(e.exit_code(), e.what());
  } catch (const std::bad_alloc&) {
    return failed(static_cast<int>(ErrorCode::Internal), "out of memory");
  } catch (const std::exception& e) {
    return failed(static_cast<int>(ErrorCode::Internal),
                  std::string("internal error: ") + e.what());
  }
}

}  // namespace bluenoise::service
