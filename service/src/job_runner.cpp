// SPDX-License-Identifier: MIT
#include "bluenoise/service/job_runner.h"

#include <sys/resource.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <new>
#include <vector>

#include "bluenoise/mesh_io.h"
#include "bluenoise/pipeline.h"
#include "bluenoise/service/crash_point.h"
#include "bluenoise/service/event_log.h"
#include "bluenoise/service/job.h"
#include "bluenoise/service/process_resources.h"
#include "bluenoise/service/report_json.h"
#include "bluenoise/service/sha256.h"
#include "bluenoise/stopwatch.h"

namespace bluenoise::service {
namespace {

double thread_cpu_ms() {
  rusage usage{};
  getrusage(RUSAGE_THREAD, &usage);
  return static_cast<double>(usage.ru_utime.tv_sec + usage.ru_stime.tv_sec) * 1e3 +
         static_cast<double>(usage.ru_utime.tv_usec + usage.ru_stime.tv_usec) * 1e-3;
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

/// The job failure for a path that cannot be resolved below its root.
JobError beneath_failure(const BeneathError& e, const std::string& label,
                         const std::string& relative, const char* root_name, bool output) {
  const std::string shown = label + " '" + relative + "'";
  switch (e.problem()) {
    case BeneathProblem::Missing:
      if (output) break;
      return {FailureKind::InputMissing, shown + " does not exist under the " + root_name};
    case BeneathProblem::Symlink:
      return {FailureKind::BadJob, shown + " goes through a symbolic link ('" + e.component() +
                                       "'); job paths may not leave the " + root_name +
                                       " through links"};
    case BeneathProblem::Escape:
      return {FailureKind::BadJob, shown + ": empty, '.' and '..' components are not allowed"};
    case BeneathProblem::NotDirectory:
      if (output)
        return {FailureKind::CannotCreateOutput, label + ": cannot create '" + relative + "': '" +
                                                     e.component() + "' is not a directory"};
      break;
    case BeneathProblem::NotRegular:
      if (output)
        return {FailureKind::CannotCreateOutput, shown + " exists and is not a regular file"};
      break;
  }
  return {output ? FailureKind::CannotCreateOutput : FailureKind::BadMesh,
          shown + " is not a regular file"};
}

std::vector<std::string> output_paths(const JobSpec& job) {
  std::vector<std::string> paths{job.samples_out};
  if (!job.mesh_out.empty()) paths.push_back(job.mesh_out);
  return paths;
}

/// Refuses, before any work, an output that is the job's input (the same file: both roots at
/// ".", or a hard link), so that a job can never overwrite what it reads.
void check_outputs(FileSystem& fs, const ServiceConfig& config, const JobSpec& job,
                   const std::string& file_name, const FileIdentity& input) {
  for (const std::string& relative : output_paths(job)) {
    std::optional<FileIdentity> existing;
    try {
      existing = fs.identity_beneath(config.output_root, relative);
    } catch (const BeneathError& e) {
      throw beneath_failure(e, file_name + ": output", relative, "output root", true);
    }
    if (existing && *existing == input)
      throw JobError(FailureKind::BadJob, file_name + ": output '" + relative +
                                              "' is the job's input mesh ('" + job.input_mesh +
                                              "'); a job may not overwrite its input");
  }
}

void write_output(FileSystem& fs, const ServiceConfig& config, const std::string& relative,
                  const std::string& label, std::string_view bytes) {
  try {
    fs.write_beneath(config.output_root, relative, bytes);
  } catch (const BeneathError& e) {
    throw beneath_failure(e, label, relative, "output root", true);
  }
}

void remove_outputs(FileSystem& fs, const ServiceConfig& config,
                    const std::vector<std::string>& written) {
  for (const std::string& relative : written) {
    try {
      fs.remove_beneath(config.output_root, relative);
    } catch (const std::exception&) {
      // Best effort: the failed result lists no outputs either way.
    }
  }
}

/// The job file's bytes; a file that is no job (binary, too big) or changed while being read is
/// a job failure.
std::string read_job_file(FileSystem& fs, const ServiceConfig& config,
                          const std::string& job_path) {
  try {
    return fs.read(job_path, config.job.json.max_bytes);
  } catch (const Error& e) {
    if (e.code() == ErrorCode::InvalidInput) throw JobError(FailureKind::NotAJob, e.what());
    if (e.code() == ErrorCode::Temporary) throw JobError(FailureKind::InputChanged, e.what());
    throw;
  }
}

/// The input mesh's bytes, read beneath the input root; `identity` receives the file's.
std::string read_input_mesh(FileSystem& fs, const ServiceConfig& config, const JobSpec& job,
                            const std::string& file_name, FileIdentity& identity) {
  try {
    return fs.read_beneath(config.input_root, job.input_mesh, config.max_input_bytes, &identity);
  } catch (const BeneathError& e) {
    throw beneath_failure(e, file_name + ": input.mesh", job.input_mesh, "input root", false);
  } catch (const Error& e) {
    if (e.code() == ErrorCode::InvalidInput)
      throw JobError(FailureKind::BadMesh, file_name + ": input.mesh: " + e.what());
    if (e.code() == ErrorCode::Temporary)  // FileSystem::read: changed while being read
      throw JobError(FailureKind::InputChanged, file_name + ": input.mesh: " + e.what());
    throw;
  }
}

nlohmann::json output_json(const char* role, const std::string& path, std::string_view bytes) {
  return {{"role", role}, {"path", path}, {"bytes", bytes.size()}, {"sha256", sha256_hex(bytes)}};
}

/// Writes the samples (and the remesh, when asked for) beneath the output root, appending each
/// path to `written` once it is in place; returns the result's "outputs".
nlohmann::json write_job_outputs(FileSystem& fs, const ServiceConfig& config, const JobSpec& job,
                                 const std::string& file_name, const PipelineResult& sampled,
                                 std::vector<std::string>& written) {
  nlohmann::json outputs = nlohmann::json::array();
  const PlyEncoding encoding = job.ascii ? PlyEncoding::Ascii : PlyEncoding::BinaryLittleEndian;
  const std::string ply = samples_ply_bytes(sampled.samples, encoding);
  {
    const CrashPointsInWrite crash_in_write("mid_output", "", file_name);
    write_output(fs, config, job.samples_out, file_name + ": outputs.samples", ply);
    written.push_back(job.samples_out);
  }
  crash_point("after_output_rename", file_name);
  outputs.push_back(output_json("samples", job.samples_out, ply));
  if (sampled.remesh) {
    const std::string mesh =
        mesh_file_bytes(job.mesh_out, *sampled.remesh, &sampled.remesh_vertices, encoding);
    write_output(fs, config, job.mesh_out, file_name + ": outputs.mesh", mesh);
    written.push_back(job.mesh_out);
    outputs.push_back(output_json("mesh", job.mesh_out, mesh));
  }
  return outputs;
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

namespace {

std::uint64_t memory_limit_of_cgroup() {
  std::FILE* f = std::fopen("/sys/fs/cgroup/memory.max", "r");
  if (f == nullptr) return 0;
  unsigned long long value = 0;
  const bool number = std::fscanf(f, "%llu", &value) == 1;  // "max" means no limit
  std::fclose(f);
  return number ? value : 0;
}

std::string gib_text(double bytes) {
  char text[64];
  std::snprintf(text, sizeof text, "%.0f bytes (%.2f GiB)", bytes, bytes / double(1ull << 30));
  return text;
}

}  // namespace

double estimate_memory_bytes(const TriangleMesh& mesh, const PipelineOptions& options) {
  const auto input_vertices = static_cast<double>(mesh.positions.size());
  double sub_vertices = input_vertices;
  if (options.subdivision == SubdivisionMode::Auto) {
    double alpha = options.sampling.alpha;
    if (!(alpha > 0.0))
      alpha = options.features == FeatureMode::Uniform ? kDefaultUniformAlpha : kDefaultAlpha;
    const double area = surface_area(mesh);
    const double r_min =
        minimum_radius(area, std::max<std::size_t>(options.sampling.target_samples, 1), alpha);
    const double h_sub = options.auto_edge_fraction * r_min;
    if (h_sub > 0.0 && std::isfinite(area))
      sub_vertices = std::max(sub_vertices, kSubVerticesPerArea * area / (h_sub * h_sub));
  } else {
    sub_vertices *= std::pow(4.0, std::max(0, options.subdivision_levels));
  }
  const auto samples = static_cast<double>(options.sampling.target_samples);
  // The samples themselves (position, normal, radius, class) are small beside M_sub.
  return sub_vertices * kBytesPerSubVertex + samples * 64.0 +
         static_cast<double>(mesh.triangles.size()) * 64.0;
}

std::uint64_t default_max_memory_bytes() {
  const long pages = ::sysconf(_SC_PHYS_PAGES);
  const long page = ::sysconf(_SC_PAGESIZE);
  std::uint64_t total = pages > 0 && page > 0
                            ? static_cast<std::uint64_t>(pages) * static_cast<std::uint64_t>(page)
                            : std::uint64_t{8} << 30;
  if (const std::uint64_t cgroup = memory_limit_of_cgroup(); cgroup > 0 && cgroup < total)
    total = cgroup;
  return total / 2;
}

void check_memory_limit(const TriangleMesh& mesh, const PipelineOptions& options,
                        std::uint64_t limit, const std::string& label) {
  if (limit == 0) limit = default_max_memory_bytes();
  const double estimate = estimate_memory_bytes(mesh, options);
  if (estimate > static_cast<double>(limit))
    throw Error(ErrorCode::Usage,
                label + ": needs an estimated " + gib_text(estimate) + " of memory for " +
                    std::to_string(options.sampling.target_samples) +
                    " samples, above max_memory_bytes = " + gib_text(static_cast<double>(limit)) +
                    "; ask for fewer samples or raise max_memory_bytes");
}

nlohmann::json failure_result(const std::string& job_id, const JobFailure& failure, int attempt,
                              const WorkerInfo& worker, const JobTimes& times, double now) {
  nlohmann::json result =
      result_skeleton(job_id, disposition(failure.kind), failure, attempt, worker, times, now, now);
  return result;
}

JobRun run_job(const JobContext& context, const std::string& job_path, const std::string& file_name,
               int attempt, const JobTimes& times) {
  // Timestamps (and the total) come from the service's Clock; the stages are timed with a
  // monotonic Stopwatch, as the pipeline times its own stages.
  const double started = context.clock.now();
  const double cpu_start = thread_cpu_ms();
  Stopwatch clock;
  JobRun run;
  run.job_id = job_id_from_file_name(file_name).value_or(file_name);
  nlohmann::json timings = base_timings(times);
  nlohmann::json report = nullptr;
  nlohmann::json outputs = nlohmann::json::array();
  const ServiceConfig& config = context.config;
  FileSystem& fs = context.fs;
  std::vector<std::string> written;  // outputs already renamed into place

  try {
    const JobSpec job = parse_job(read_job_file(fs, config, job_path), file_name, config.job);
    run.job_id = job.job_id;
    timings["parse"] = clock.lap();

    // The output root is created like the folders below it, so a fresh deployment works and
    // the free-space check below measures the right file system.
    fs.make_dirs(config.output_root);
    check_free_space(fs, config.output_root, "output", config.min_free_bytes);
    if (!context.spool_root.empty())
      check_free_space(fs, context.spool_root, "spool", config.min_free_bytes);

    PipelineOptions options = pipeline_options(job, context.cancel);
    options.hooks.on_stage = [&](std::string_view stage, double ms) {
      timings[std::string(stage)] = ms;
      if (context.on_stage) context.on_stage(stage, ms);
    };
    options.hooks.on_progress = context.on_progress;
    FileIdentity input_identity;
    std::string mesh_bytes = read_input_mesh(fs, config, job, file_name, input_identity);
    check_outputs(fs, config, job, file_name, input_identity);
    if (context.reserve_outputs) context.reserve_outputs(file_name, output_paths(job));
    Stopwatch load_clock;
    const LoadedMesh loaded = read_mesh_from_memory(mesh_bytes, job.input_mesh);
    mesh_bytes = std::string();
    check_memory_limit(loaded.mesh, options, config.max_memory_bytes, file_name);
    crash_point("run_job", file_name);
    PipelineResult sampled = sample_loaded(loaded, job.input_mesh, load_clock.lap(), options);
    run.run_ms = clock.lap();
    timings["run"] = run.run_ms;

    outputs = write_job_outputs(fs, config, job, file_name, sampled, written);
    sampled.report.timings.write = clock.lap();
    timings["write"] = sampled.report.timings.write;
    timings["commit"] = sampled.report.timings.write;
    sampled.report.peak_rss_bytes = peak_rss_bytes();
    report = report_to_json(sampled.report);
    run.samples = sampled.samples.size();
    run.disposition = Disposition::Done;
  } catch (const Cancelled&) {
    remove_outputs(fs, config, written);
    run.cancelled = true;
    return run;
  } catch (...) {
    run.failure = failure_from_current_exception();
    run.disposition = disposition(run.failure->kind);
    // A job that did not succeed leaves no outputs (a half set would look like a result).
    remove_outputs(fs, config, written);
    outputs = nlohmann::json::array();
  }

  const double finished = context.clock.now();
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
