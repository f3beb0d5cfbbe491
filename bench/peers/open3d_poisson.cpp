// SPDX-License-Identifier: MIT
// Peer benchmark: Open3D's Poisson-disk sampling (sample elimination, Yuksel 2015)
// of a triangle mesh.
//
//   open3d_poisson INPUT.(off|obj|ply) N OUT.ply [repeats=5] [seed]
//
// Only TriangleMesh::SamplePointsPoissonDisk(N) is timed (steady_clock), once per
// repeat.  Prints one JSON line on stdout and writes the points of the last run as
// an ASCII PLY (x y z float).  Exit codes: 0 ok, 64 usage, 65 input not readable
// by Open3D, 70 sampling failed, 73 cannot write output.
//
// Threads: Open3D 0.16's SamplePointsPoissonDisk has no OpenMP/TBB in it (uniform
// pre-sampling, KD-tree build, weight init and the elimination loop are all serial),
// although libOpen3D links libgomp.  We do not trust that statement blindly: each
// run's process CPU time is measured next to its wall time, and the JSON reports
// the ratio and the number of OS threads of the process after sampling.

#include <omp.h>
#include <open3d/geometry/PointCloud.h>
#include <open3d/geometry/TriangleMesh.h>
#include <open3d/io/TriangleMeshIO.h>
#include <open3d/utility/Logging.h>
#include <open3d/utility/Random.h>
#include <sys/resource.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <exception>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

namespace {

std::string json_escape(const std::string& s) {
  std::string out;
  for (char c : s) {
    switch (c) {
      case '"':
        out += "\\\"";
        break;
      case '\\':
        out += "\\\\";
        break;
      case '\n':
        out += "\\n";
        break;
      case '\t':
        out += "\\t";
        break;
      default:
        if (static_cast<unsigned char>(c) < 0x20) {
          char buf[8];
          std::snprintf(buf, sizeof buf, "\\u%04x", c);
          out += buf;
        } else {
          out += c;
        }
    }
  }
  return out;
}

double process_cpu_ms() {
  timespec ts{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) * 1e3 + static_cast<double>(ts.tv_nsec) * 1e-6;
}

int os_thread_count() {
  std::error_code ec;
  int n = 0;
  for (auto it = std::filesystem::directory_iterator("/proc/self/task", ec);
       !ec && it != std::filesystem::directory_iterator(); it.increment(ec)) {
    ++n;
  }
  return n;
}

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  const size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

// Open3D 0.16's OFF reader wants "OFF" alone on the first line; files such as
// socket.off put the counts on it too ("OFF 836 1696 0") and are rejected.
std::string off_header_hint(const std::string& path) {
  std::FILE* f = std::fopen(path.c_str(), "r");
  if (!f) return "";
  char line[256] = {0};
  const bool got = std::fgets(line, sizeof line, f) != nullptr;
  std::fclose(f);
  if (!got) return "";
  std::string l(line);
  while (!l.empty() && (l.back() == '\n' || l.back() == '\r' || l.back() == ' ')) l.pop_back();
  if (l.rfind("OFF", 0) == 0 && l.size() > 3) {
    return "; the OFF header line is '" + l +
           "' (counts on the OFF line), which Open3D 0.16's OFF reader rejects";
  }
  return "";
}

void print_error(const std::string& input, long n, const std::string& msg) {
  std::printf("{\"tool\":\"open3d\",\"input\":\"%s\",\"n\":%ld,\"error\":\"%s\"}\n",
              json_escape(input).c_str(), n, json_escape(msg).c_str());
  std::fflush(stdout);
  std::fprintf(stderr, "open3d_poisson: %s\n", msg.c_str());
}

/// Peak resident set size of this process (whole process: load, every repeat).
long peak_rss_bytes() {
  rusage usage{};
  getrusage(RUSAGE_SELF, &usage);
  return usage.ru_maxrss * 1024L;
}

bool write_ascii_ply(const std::string& path, const open3d::geometry::PointCloud& pc) {
  FILE* f = std::fopen(path.c_str(), "w");
  if (!f) return false;
  std::fprintf(f,
               "ply\nformat ascii 1.0\ncomment open3d SamplePointsPoissonDisk\n"
               "element vertex %zu\nproperty float x\nproperty float y\nproperty float z\n"
               "end_header\n",
               pc.points_.size());
  for (const auto& p : pc.points_) {
    std::fprintf(f, "%.9g %.9g %.9g\n", static_cast<float>(p.x()), static_cast<float>(p.y()),
                 static_cast<float>(p.z()));
  }
  return std::fclose(f) == 0;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 4 || argc > 6) {
    std::fprintf(stderr, "usage: %s INPUT.(off|obj|ply) N OUT.ply [repeats=5] [seed]\n", argv[0]);
    return 64;
  }
  const std::string input = argv[1];
  const long n = std::strtol(argv[2], nullptr, 10);
  const std::string out = argv[3];
  const int repeats = argc > 4 ? std::atoi(argv[4]) : 5;
  const bool seeded = argc > 5;
  if (n <= 0 || repeats <= 0) {
    std::fprintf(stderr, "N and repeats must be positive\n");
    return 64;
  }
  open3d::utility::SetVerbosityLevel(open3d::utility::VerbosityLevel::Error);

  open3d::geometry::TriangleMesh mesh;
  bool ok = false;
  try {
    ok = open3d::io::ReadTriangleMesh(input, mesh);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "open3d reader threw: %s\n", e.what());
    ok = false;
  }
  if (!ok || mesh.triangles_.empty() || mesh.vertices_.empty()) {
    print_error(input, n,
                "Open3D cannot read this mesh (ReadTriangleMesh " +
                    std::string(ok ? "returned an empty mesh" : "failed") + ")" +
                    off_header_hint(input));
    return 65;
  }

  std::vector<double> runs_ms, cpu_ms;
  std::shared_ptr<open3d::geometry::PointCloud> pcd;
  int threads_after = 0;
  try {
    for (int r = 0; r < repeats; ++r) {
      if (seeded) open3d::utility::random::Seed(std::atoi(argv[5]) + r);
      pcd.reset();
      const double c0 = process_cpu_ms();
      const auto t0 = std::chrono::steady_clock::now();
      pcd = mesh.SamplePointsPoissonDisk(static_cast<size_t>(n));
      const auto t1 = std::chrono::steady_clock::now();
      const double c1 = process_cpu_ms();
      runs_ms.push_back(std::chrono::duration<double, std::milli>(t1 - t0).count());
      cpu_ms.push_back(c1 - c0);
      threads_after = std::max(threads_after, os_thread_count());
    }
  } catch (const std::exception& e) {
    print_error(input, n, std::string("SamplePointsPoissonDisk failed: ") + e.what());
    return 70;
  }
  if (!write_ascii_ply(out, *pcd)) {
    print_error(input, n, "cannot write " + out);
    return 73;
  }

  double wall_sum = 0, cpu_sum = 0;
  for (size_t i = 0; i < runs_ms.size(); ++i) {
    wall_sum += runs_ms[i];
    cpu_sum += cpu_ms[i];
  }
  const double ratio = wall_sum > 0 ? cpu_sum / wall_sum : 0.0;
  // Effective number of busy threads during the timed call (CPU time / wall time).
  const int threads = std::max(1, static_cast<int>(ratio + 0.5));

  std::string runs;
  for (size_t i = 0; i < runs_ms.size(); ++i) {
    char buf[32];
    std::snprintf(buf, sizeof buf, "%s%.3f", i ? "," : "", runs_ms[i]);
    runs += buf;
  }
  std::printf(
      "{\"tool\":\"open3d\",\"version\":\"0.16.1\",\"input\":\"%s\",\"n\":%ld,\"runs_ms\":[%s],"
      "\"median_ms\":%.3f,\"count\":%zu,\"threads\":%d,\"cpu_wall_ratio\":%.3f,"
      "\"omp_max_threads\":%d,\"os_threads_after\":%d,\"init_factor\":5,\"seed\":%s,"
      "\"vertices\":%zu,\"faces\":%zu,\"peak_rss_bytes\":%ld}\n",
      json_escape(input).c_str(), n, runs.c_str(), median(runs_ms), pcd->points_.size(), threads,
      ratio, omp_get_max_threads(), threads_after, seeded ? argv[5] : "null", mesh.vertices_.size(),
      mesh.triangles_.size(), peak_rss_bytes());
  return 0;
}
