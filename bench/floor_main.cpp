// SPDX-License-Identifier: MIT
// bluenoise-floor INPUT -n N [--subdivision auto|K] [--uniform] [--repeat R] [--threads T]: the
// hardware floor
// of one pass over M_sub. Builds M_sub exactly as `bluenoise sample` does (build_sampling_meshes),
// then times one full Dijkstra sweep (from vertex 0, Euclidean edge lengths, every vertex
// settled) with a binary heap and with a bucket queue; the faster is the *sweep*, the unit in
// which bench/run_stage_times.sh reports every stage (docs/performance.md). Prints one JSON line.
#include <oneapi/tbb/global_control.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <iostream>
#include <limits>
#include <optional>
#include <queue>
#include <string>
#include <vector>

#include "bench_main.h"
#include "bluenoise/errors.h"
#include "bluenoise/mesh_io.h"
#include "bluenoise/mesh_repair.h"
#include "bluenoise/mesh_topology.h"
#include "bluenoise/pipeline.h"

namespace {

using bluenoise::Index;
using bluenoise::Vec3;
using bluenoise::VertexAdjacency;
constexpr double kInf = std::numeric_limits<double>::infinity();

/// Dijkstra with std::priority_queue and lazy deletion (the textbook binary heap).
void sweep_heap(const VertexAdjacency& adj, const std::vector<Vec3>& p, std::vector<double>& d) {
  std::fill(d.begin(), d.end(), kInf);
  using Item = std::pair<double, Index>;
  std::priority_queue<Item, std::vector<Item>, std::greater<>> heap;
  d[0] = 0.0;
  heap.push({0.0, 0});
  while (!heap.empty()) {
    const auto [du, u] = heap.top();
    heap.pop();
    if (du > d[u]) continue;
    for (Index w : adj.neighbors(u)) {
      const double dw = du + (p[w] - p[u]).norm();
      if (dw < d[w]) {
        d[w] = dw;
        heap.push({dw, w});
      }
    }
  }
}

/// Dial's bucket queue, buckets of width `width` in a circular array. With width <= the
/// shortest edge every vertex of the current bucket is final, so it is exact Dijkstra.
void sweep_buckets(const VertexAdjacency& adj, const std::vector<Vec3>& p, double width,
                   std::size_t bucket_count, std::vector<double>& d,
                   std::vector<std::uint8_t>& done, std::vector<std::vector<Index>>& buckets) {
  std::fill(d.begin(), d.end(), kInf);
  std::fill(done.begin(), done.end(), 0);
  for (auto& b : buckets) b.clear();
  const double inv = 1.0 / width;
  d[0] = 0.0;
  buckets[0].push_back(0);
  std::size_t pending = 1, cursor = 0;
  while (pending > 0) {
    auto& bucket = buckets[cursor % bucket_count];
    while (!bucket.empty()) {
      const Index u = bucket.back();
      bucket.pop_back();
      --pending;
      if (done[u]) continue;
      done[u] = 1;
      const double du = d[u];
      for (Index w : adj.neighbors(u)) {
        if (done[w]) continue;
        const double dw = du + (p[w] - p[u]).norm();
        if (dw < d[w]) {
          d[w] = dw;
          buckets[static_cast<std::size_t>(dw * inv) % bucket_count].push_back(w);
          ++pending;
        }
      }
    }
    ++cursor;
  }
}

double ms_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
}

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v.empty() ? 0.0 : v[v.size() / 2];
}

[[noreturn]] void usage(const std::string& why) {
  throw bluenoise::Error(bluenoise::ErrorCode::Usage,
                         why +
                             "\nusage: bluenoise-floor INPUT -n N [--subdivision auto|K] "
                             "[--uniform] [--repeat R] [--threads T]");
}

int run(int argc, char** argv) {
  std::string input;
  bluenoise::PipelineOptions options;
  options.sampling.target_samples = 1000;
  int repeat = 5;
  int threads = 0;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto value = [&]() -> std::string {
      if (i + 1 >= argc) usage(a + " needs a value");
      return argv[++i];
    };
    if (a == "-n") {
      options.sampling.target_samples = std::stoul(value());
    } else if (a == "--subdivision") {
      const std::string v = value();
      if (v != "auto") {
        options.subdivision = bluenoise::SubdivisionMode::Uniform;
        options.subdivision_levels = std::stoi(v);
      }
    } else if (a == "--uniform") {
      options.features = bluenoise::FeatureMode::Uniform;
    } else if (a == "--threads") {
      threads = std::stoi(value());
    } else if (a == "--repeat") {
      repeat = std::max(1, std::stoi(value()));
    } else if (input.empty() && a[0] != '-') {
      input = a;
    } else {
      usage("unknown argument '" + a + "'");
    }
  }
  if (input.empty()) usage("no INPUT");
  std::optional<tbb::global_control> limit;
  if (threads > 0) limit.emplace(tbb::global_control::max_allowed_parallelism, threads);

  const bluenoise::LoadedMesh loaded = bluenoise::read_mesh(input);
  const bluenoise::RepairResult repaired = bluenoise::repair_mesh(loaded.mesh, input);
  auto t0 = std::chrono::steady_clock::now();
  const bluenoise::SamplingMeshes meshes = bluenoise::build_sampling_meshes(repaired.mesh, options);
  const double subdivide_ms = ms_since(t0);
  const bluenoise::TriangleMesh& m = meshes.sub.mesh;
  t0 = std::chrono::steady_clock::now();
  const VertexAdjacency adj(m);
  const double adjacency_ms = ms_since(t0);

  const std::size_t n = m.positions.size();
  double shortest = kInf, longest = 0.0;
  std::size_t edges = 0;
  for (Index v = 0; v < n; ++v)
    for (Index w : adj.neighbors(v)) {
      const double len = (m.positions[w] - m.positions[v]).norm();
      if (len > 0.0) shortest = std::min(shortest, len);
      longest = std::max(longest, len);
      ++edges;
    }
  // Exact when the width is the shortest edge; capped at 2^16 buckets (then within one width).
  const double width = std::max(shortest, longest / 65536.0);
  const auto bucket_count = static_cast<std::size_t>(std::ceil(longest / width)) + 2;

  std::vector<double> d_heap(n), d_bucket(n);
  std::vector<std::uint8_t> done(n);
  std::vector<std::vector<Index>> buckets(bucket_count);
  std::vector<double> heap_ms, bucket_ms;
  for (int r = 0; r < repeat; ++r) {
    t0 = std::chrono::steady_clock::now();
    sweep_heap(adj, m.positions, d_heap);
    heap_ms.push_back(ms_since(t0));
    t0 = std::chrono::steady_clock::now();
    sweep_buckets(adj, m.positions, width, bucket_count, d_bucket, done, buckets);
    bucket_ms.push_back(ms_since(t0));
  }
  double max_diff = 0.0, reached = 0;
  for (std::size_t v = 0; v < n; ++v) {
    if (d_heap[v] == kInf) continue;
    ++reached;
    max_diff = std::max(max_diff, std::abs(d_heap[v] - d_bucket[v]));
  }
  const double heap = median(heap_ms), bucket = median(bucket_ms);
  const double sweep = std::min(heap, bucket);
  std::printf(
      "{\"input\":\"%s\",\"n\":%zu,\"msub_vertices\":%zu,\"msub_triangles\":%zu,"
      "\"directed_edges\":%zu,\"reached\":%.0f,\"subdivide_ms\":%.3f,\"adjacency_ms\":%.3f,"
      "\"heap_ms\":%.3f,\"bucket_ms\":%.3f,\"sweep_ms\":%.3f,\"sweep_us_per_vertex\":%.4f,"
      "\"bucket_width\":%.6g,\"buckets\":%zu,\"bucket_exact\":%s,\"max_distance_diff\":%.3g,"
      "\"repeat\":%d,\"threads\":%d}\n",
      input.c_str(), options.sampling.target_samples, n, m.triangles.size(), edges, reached,
      subdivide_ms, adjacency_ms, heap, bucket, sweep, 1000.0 * sweep / static_cast<double>(n),
      width, bucket_count, width == shortest ? "true" : "false", max_diff, repeat, threads);
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  return bluenoise::bench::guarded_main("bluenoise-floor", run, argc, argv);
}
