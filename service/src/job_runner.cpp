// SPDX-License-Identifier: MIT
#include "bluenoise/service/job_runner.h"

#include <sys/resource.h>
#include <unistd.h>

#include <chrono>
#include <new>
#include <vector>

#include "bluenoise/mesh_io.h"
#include "bluenoise/pipeline.h"
#include "bluenoise/service/crash_point.h"
#include "bluenoise/service/event_log.h"
#include "bluenoise/service/job.h"
#include "bluenoise/service/report_json.h"
#include "bluenoise/service/sha256.h"

namespace bluenoise::service {
namespace {

double wall_now() {
  return std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
}

double thread_cpu_ms() {
  rusage usage{};
  getrusage(RUSAGE_THREAD, &usage);
  return static_cast<double>(usage.ru_utime.tv_sec + usage.ru_stime.tv_sec) * 1e3 +
         static_cast<double>(usage.ru_utime.tv_usec + usage.ru_stime.tv_usec) * 1e-3;
}

class Stopwatch {
 public:
  double lap() {
    const auto now = std::chrono::steady_clock::now();
    const double ms = std::chrono::duration<double, std::milli>(now - last_).count();
    last_ = now;
    return ms;
  }

 private:
  std::chrono::steady_clock::time_point last_ = std::chrono::steady_clock::now();
};

std::vector<std::string> split_path(const std::string& relative) {
  std::vector<std::string> parts;
  std::size_t begin = 0;
  while (begin <= relative.size()) {
    const std::size_t end = std::min(relative.find('/', begin), relative.size());
    parts.push_back(relative.substr(begin, end - begin));
    begin = end + 1;
  }
  return parts;
}

/// Maps an exception from reading or sampling to a failure (Cancelled is handled by the caller).
JobFailure failure_from_current_exception() {
  try {
    throw;
  } catch (const JobError& e) {
    return e.failure();
  } catch (const Error& e) {
    return {failure_kind(e.code()), e.what()};
  } catch (const std::bad_alloc&) {
    return {FailureKind::Internal, "out of memory"};
  } catch (const std::exception& e) {
    return {FailureKind::Internal, std::string("internal error: ") + e.what()};
  }
}

const char* status_of(Disposition d) {
  switch (d) {
    case Disposition::Done:
      return "succeeded";
    case Disposition::Rejected:
      return "rejected";
    default:
      return "failed";
  }
}

nlohmann::json error_json(const std::optional<JobFailure>& failure) {
  if (!failure) return nullptr;
  return {{"code", failure_code(failure->kind)},
          {"message", failure->message},
          {"retryable", retryable(failure->kind)}};
}

void check_free_space(FileSystem& fs, const std::string& dir, const std::string& what,
                      std::uint64_t min_free_bytes) {
  const std::uint64_t free = fs.free_bytes(dir);
  if (free < min_free_bytes)
    throw JobError(FailureKind::DiskFull, "the " + what + " file system has " +
                                              std::to_string(free) +
                                              " bytes free, below min_free_bytes (" +
                                              std::to_string(min_free_bytes) + ")");
}

// Every result carries the stages of the schema; a stage a failed job never reached is 0.
nlohmann::json base_timings(const JobTimes& times) {
  return {
      {"queue_wait", times.enqueued ? std::max(0.0, times.claimed - *times.enqueued) * 1e3 : 0.0},
      {"parse", 0.0},
      {"run", 0.0},
      {"commit", 0.0},
      {"total", 0.0}};
}

nlohmann::json result_skeleton(const std::string& job_id, Disposition d,
                               const std::optional<JobFailure>& failure, int attempt,
                               const WorkerInfo& worker, const JobTimes& times, double started,
                               double finished) {
  return {{"schema_version", 1},
          {"job_id", job_id},
          {"status", status_of(d)},
          {"error", error_json(failure)},
          {"attempt", attempt},
          {"worker",
           {{"instance", worker.instance},
            {"host", worker.host},
            {"pid", worker.pid},
            {"version", worker.version}}},
          {"report", nullptr},
          {"outputs", nlohmann::json::array()},
          {"timings_ms", base_timings(times)},
          {"resources", {{"cpu_ms", 0.0}, {"max_rss_bytes", peak_rss_bytes()}}},
          {"timestamps",
           {{"enqueued", times.enqueued ? nlohmann::json(rfc3339(*times.enqueued)) : nullptr},
            {"claimed", rfc3339(times.claimed)},
            {"started", rfc3339(started)},
            {"finished", rfc3339(finished)}}}};
}

}  // namespace

std::string json_text(const nlohmann::json& value) {
  return value.dump(2, ' ', false, nlohmann::json::error_handler_t::replace) + "\n";
}

WorkerInfo this_worker(std::string instance) {
  char host[256] = {};
  gethostname(host, sizeof host - 1);
  return {std::move(instance), host, static_cast<long>(getpid()), BLUENOISE_VERSION};
}

std::string resolve_input(FileSystem& fs, const std::string& root, const std::string& relative,
                          const std::string& label) {
  std::string path = root;
  const std::vector<std::string> parts = split_path(relative);
  for (std::size_t i = 0; i < parts.size(); ++i) {
    path = join(path, parts[i]);
    const EntryKind kind = fs.kind(path);
    const bool last = i + 1 == parts.size();
    if (kind == EntryKind::Missing)
      throw JobError(FailureKind::InputMissing,
                     label + " '" + relative + "' does not exist under the input root");
    if (kind == EntryKind::Symlink)
      throw JobError(FailureKind::BadJob,
                     label + " '" + relative + "' goes through a symbolic link ('" + parts[i] +
                         "'); job paths may not leave the input root through links");
    if (last ? kind != EntryKind::Regular : kind != EntryKind::Directory)
      throw JobError(FailureKind::BadMesh, label + " '" + relative + "' is not a regular file");
  }
  return path;
}

std::string prepare_output(FileSystem& fs, const std::string& root, const std::string& relative,
                           const std::string& label) {
  std::string path = root;
  const std::vector<std::string> parts = split_path(relative);
  for (std::size_t i = 0; i < parts.size(); ++i) {
    path = join(path, parts[i]);
    const EntryKind kind = fs.kind(path);
    const bool last = i + 1 == parts.size();
    if (kind == EntryKind::Symlink)
      throw JobError(FailureKind::BadJob,
                     label + " '" + relative + "' goes through a symbolic link ('" + parts[i] +
                         "'); job paths may not leave the output root through links");
    if (last) {
      if (kind != EntryKind::Missing && kind != EntryKind::Regular)
        throw JobError(FailureKind::CannotCreateOutput,
                       label + " '" + relative + "' exists and is not a regular file");
    } else if (kind == EntryKind::Missing) {
      fs.make_dirs(path);
    } else if (kind != EntryKind::Directory) {
      throw JobError(
          FailureKind::CannotCreateOutput,
          label + ": cannot create '" + relative + "': '" + parts[i] + "' is not a directory");
    }
  }
  return path;
}

nlohmann::json failure_result(const std::string& job_id, const JobFailure& failure, int attempt,
                              const WorkerInfo& worker, const JobTimes& times, double now) {
  nlohmann::json result =
      result_skeleton(job_id, disposition(failure.kind), failure, attempt, worker, times, now, now);
  return result;
}

JobRun run_job(const JobContext& context, const std::string& job_path, const std::string& file_name,
               int attempt, const JobTimes& times) {
  const double started = wall_now();
  const double cpu_start = thread_cpu_ms();
  Stopwatch clock;
  JobRun run;
  run.job_id = job_id_from_file_name(file_name).value_or(file_name);
  nlohmann::json timings = base_timings(times);
  nlohmann::json report = nullptr;
  nlohmann::json outputs = nlohmann::json::array();
  const ServiceConfig& config = context.config;
  FileSystem& fs = context.fs;

  try {
    std::string bytes;
    try {
      bytes = fs.read(job_path, config.job.json.max_bytes);
    } catch (const Error& e) {
      if (e.code() == ErrorCode::InvalidInput) throw JobError(FailureKind::NotAJob, e.what());
      if (e.code() == ErrorCode::Temporary) throw JobError(FailureKind::InputChanged, e.what());
      throw;
    }
    const JobSpec job = parse_job(bytes, file_name, config.job);
    run.job_id = job.job_id;
    timings["parse"] = clock.lap();

    // The output root is created like the folders below it, so a fresh deployment works and
    // the free-space check below measures the right file system.
    fs.make_dirs(config.output_root);
    check_free_space(fs, config.output_root, "output", config.min_free_bytes);
    if (!context.spool_root.empty())
      check_free_space(fs, context.spool_root, "spool", config.min_free_bytes);

    PipelineOptions options = pipeline_options(job);
    options.sampling.cancel = context.cancel;
    options.on_stage = [&](std::string_view stage, double ms) {
      timings[std::string(stage)] = ms;
      if (context.on_stage) context.on_stage(stage, ms);
    };
    std::string mesh_bytes;
    try {
      mesh_bytes =
          fs.read(resolve_input(fs, config.input_root, job.input_mesh, file_name + ": input.mesh"),
                  config.max_input_bytes);
    } catch (const Error& e) {
      if (e.code() == ErrorCode::InvalidInput)
        throw JobError(FailureKind::BadMesh, file_name + ": input.mesh: " + e.what());
      if (e.code() == ErrorCode::Temporary)  // FileSystem::read: changed while being read
        throw JobError(FailureKind::InputChanged, file_name + ": input.mesh: " + e.what());
      throw;
    }
    Stopwatch load_clock;
    const LoadedMesh loaded = read_mesh_from_memory(mesh_bytes, job.input_mesh);
    mesh_bytes = std::string();
    crash_point("run_job", file_name);
    PipelineResult sampled = sample_loaded(loaded, job.input_mesh, load_clock.lap(), options);
    run.run_ms = clock.lap();
    timings["run"] = run.run_ms;

    const PlyEncoding encoding = job.ascii ? PlyEncoding::Ascii : PlyEncoding::BinaryLittleEndian;
    const std::string ply = samples_ply_bytes(sampled.samples, encoding);
    {
      const CrashPointsInWrite crash_in_write("mid_output", "", file_name);
      fs.write_atomic(
          prepare_output(fs, config.output_root, job.samples_out, file_name + ": outputs.samples"),
          ply, false);
    }
    crash_point("after_output_rename", file_name);
    outputs.push_back({{"role", "samples"},
                       {"path", job.samples_out},
                       {"bytes", ply.size()},
                       {"sha256", sha256_hex(ply)}});
    if (sampled.remesh) {
      const std::string mesh =
          mesh_file_bytes(job.mesh_out, *sampled.remesh, &sampled.remesh_vertices, encoding);
      fs.write_atomic(
          prepare_output(fs, config.output_root, job.mesh_out, file_name + ": outputs.mesh"), mesh,
          false);
      outputs.push_back({{"role", "mesh"},
                         {"path", job.mesh_out},
                         {"bytes", mesh.size()},
                         {"sha256", sha256_hex(mesh)}});
    }
    sampled.report.timings.write = clock.lap();
    timings["write"] = sampled.report.timings.write;
    timings["commit"] = sampled.report.timings.write;
    sampled.report.peak_rss_bytes = peak_rss_bytes();
    report = report_to_json(sampled.report);
    run.samples = sampled.samples.size();
    run.disposition = Disposition::Done;
  } catch (const Cancelled&) {
    run.cancelled = true;
    return run;
  } catch (...) {
    run.failure = failure_from_current_exception();
    run.disposition = disposition(run.failure->kind);
  }

  const double finished = wall_now();
  timings["total"] = (finished - started) * 1e3;
  run.result = result_skeleton(run.job_id, run.disposition, run.failure, attempt, context.worker,
                               times, started, finished);
  run.result["report"] = std::move(report);
  run.result["outputs"] = std::move(outputs);
  run.result["timings_ms"] = std::move(timings);
  run.result["resources"]["cpu_ms"] = thread_cpu_ms() - cpu_start;
  return run;
}

}  // namespace bluenoise::service
