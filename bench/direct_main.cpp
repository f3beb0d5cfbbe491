// SPDX-License-Identifier: MIT
// bluenoise-direct JOBS_DIR --input-root IN --output-root OUT [--threads T] [--repeat R]
//                  [--fsync] [--tsv FILE]
//
// The service's work without the service: for every job file JOBS_DIR/*.json, in name order
// (the order in which `bluenoise serve` claims a pre-filled inbox), reads input.mesh,
// sampling.target_samples and sampling.seed, calls bluenoise::sample_file with the same options
// the service builds for such a job (defaults otherwise), encodes the samples with
// samples_ply_bytes (binary) and writes outputs.samples under OUT. Each job is timed with the
// steady clock from before sample_file to after the file is closed. Prints one TSV line per job
// (to --tsv or stdout) and one JSON summary line on stderr (jobs, wall_ms, ms_per_job).
//
// --fsync writes like the service's commit does (temp file, fsync, rename, fsync of the
// directory), to split the service overhead into "durable writes" and "the rest".
// Only the job fields the benchmark uses are read: this is not a job validator.
#include <fcntl.h>
#include <oneapi/tbb/global_control.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <exception>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <nlohmann/json.hpp>
#include <optional>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "bluenoise/mesh_io.h"
#include "bluenoise/pipeline.h"

namespace fs = std::filesystem;

namespace {

struct Job {
  std::string name;
  std::string mesh;
  std::string samples_out;
  std::size_t target = 1000;
  std::uint64_t seed = 0;
};

Job read_job(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::runtime_error("cannot open " + path.string());
  std::stringstream text;
  text << in.rdbuf();
  const nlohmann::json j = nlohmann::json::parse(text.str());
  Job job;
  job.name = path.filename().string();
  job.mesh = j.at("input").at("mesh").get<std::string>();
  job.samples_out = j.at("outputs").at("samples").get<std::string>();
  const nlohmann::json& s = j.at("sampling");
  job.target = s.at("target_samples").get<std::size_t>();
  job.seed = s.value("seed", std::uint64_t{0});
  return job;
}

void write_all(int fd, const std::string& bytes, const std::string& what) {
  std::size_t done = 0;
  while (done < bytes.size()) {
    const ssize_t n = ::write(fd, bytes.data() + done, bytes.size() - done);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) throw std::runtime_error("write " + what + ": " + std::strerror(errno));
    done += static_cast<std::size_t>(n);
  }
}

void write_file(const fs::path& path, const std::string& bytes, bool durable) {
  fs::create_directories(path.parent_path());
  if (!durable) {
    const int fd = ::open(path.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
    if (fd < 0) throw std::runtime_error("open " + path.string() + ": " + std::strerror(errno));
    write_all(fd, bytes, path.string());
    if (::close(fd) != 0) throw std::runtime_error("close " + path.string());
    return;
  }
  std::string temp_name = ".";  // (not "." + string: GCC 12 -Wrestrict false positive)
  temp_name += path.filename().string();
  temp_name += ".tmp-direct";
  const fs::path temp = path.parent_path() / temp_name;
  const int fd = ::open(temp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) throw std::runtime_error("open " + temp.string() + ": " + std::strerror(errno));
  write_all(fd, bytes, temp.string());
  if (::fsync(fd) != 0 || ::close(fd) != 0) throw std::runtime_error("fsync " + temp.string());
  if (::rename(temp.c_str(), path.c_str()) != 0)
    throw std::runtime_error("rename " + path.string() + ": " + std::strerror(errno));
  const int dfd = ::open(path.parent_path().c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (dfd < 0 || ::fsync(dfd) != 0) throw std::runtime_error("fsync dir of " + path.string());
  ::close(dfd);
}

double ms_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
}

int usage() {
  std::cerr << "usage: bluenoise-direct JOBS_DIR --input-root IN --output-root OUT [--threads T]"
               " [--repeat R] [--fsync] [--tsv FILE]\n";
  return 64;
}

int run(int argc, char** argv) {
  std::string jobs_dir, input_root = ".", output_root = ".", tsv_path;
  int threads = 0, repeat = 1;
  bool durable = false;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto value = [&]() -> std::string {
      if (i + 1 >= argc) throw std::invalid_argument(a + " needs a value");
      return argv[++i];
    };
    if (a == "--input-root")
      input_root = value();
    else if (a == "--output-root")
      output_root = value();
    else if (a == "--threads")
      threads = std::stoi(value());
    else if (a == "--repeat")
      repeat = std::stoi(value());
    else if (a == "--tsv")
      tsv_path = value();
    else if (a == "--fsync")
      durable = true;
    else if (a == "-h" || a == "--help")
      return usage(), 0;
    else if (!a.empty() && a[0] == '-')
      return usage();
    else if (jobs_dir.empty())
      jobs_dir = a;
    else
      return usage();
  }
  if (jobs_dir.empty() || repeat < 1) return usage();

  std::vector<fs::path> files;
  for (const fs::directory_entry& e : fs::directory_iterator(jobs_dir))
    if (e.is_regular_file() && e.path().extension() == ".json" &&
        e.path().filename().string()[0] != '.')
      files.push_back(e.path());
  std::sort(files.begin(), files.end(),
            [](const fs::path& a, const fs::path& b) { return a.filename() < b.filename(); });
  std::vector<Job> jobs;
  jobs.reserve(files.size());
  for (const fs::path& f : files) jobs.push_back(read_job(f));
  if (jobs.empty()) throw std::runtime_error("no *.json job files in " + jobs_dir);

  std::optional<tbb::global_control> limit;
  if (threads > 0)
    limit.emplace(tbb::global_control::max_allowed_parallelism, static_cast<std::size_t>(threads));

  std::ofstream tsv_file;
  if (!tsv_path.empty()) {
    tsv_file.open(tsv_path);
    if (!tsv_file) throw std::runtime_error("cannot create " + tsv_path);
  }
  std::ostream& out = tsv_path.empty() ? std::cout : tsv_file;
  out << "round\tjob\tsamples\tjob_ms\tsample_file_ms\tencode_write_ms\tload\trepair\tsubdivide"
         "\tclassify\tsample\n";

  const auto wall0 = std::chrono::steady_clock::now();
  std::size_t ok = 0;
  for (int round = 1; round <= repeat; ++round) {
    for (const Job& job : jobs) {
      bluenoise::PipelineOptions options;  // as the service's pipeline_options() for this job
      options.sampling.target_samples = job.target;
      options.sampling.seed = job.seed;
      const auto t0 = std::chrono::steady_clock::now();
      const bluenoise::PipelineResult r =
          bluenoise::sample_file(fs::path(input_root) / job.mesh, options);
      const double sample_ms = ms_since(t0);
      const auto t1 = std::chrono::steady_clock::now();
      const std::string ply =
          bluenoise::samples_ply_bytes(r.samples, bluenoise::PlyEncoding::BinaryLittleEndian);
      write_file(fs::path(output_root) / job.samples_out, ply, durable);
      const double write_ms = ms_since(t1);
      const double job_ms = ms_since(t0);
      const bluenoise::StageTimings& t = r.report.timings;
      char line[512];
      std::snprintf(line, sizeof line,
                    "%d\t%s\t%zu\t%.3f\t%.3f\t%.3f\t%.3f\t%.3f\t%.3f\t%.3f\t%.3f\n", round,
                    job.name.c_str(), r.samples.size(), job_ms, sample_ms, write_ms, t.load,
                    t.repair, t.subdivide, t.classify, t.sample);
      out << line;
      ++ok;
    }
  }
  out.flush();
  const double wall_ms = ms_since(wall0);
  // One JSON line on stderr: the aggregate (loop wall time, excluding start-up and job parsing).
  std::fprintf(stderr, "{\"jobs\": %zu, \"wall_ms\": %.3f, \"ms_per_job\": %.3f, \"fsync\": %s}\n",
               ok, wall_ms, wall_ms / static_cast<double>(ok), durable ? "true" : "false");
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  try {
    return run(argc, argv);
  } catch (const std::exception& e) {
    std::cerr << "bluenoise-direct: " << e.what() << "\n";
    return 70;
  }
}
