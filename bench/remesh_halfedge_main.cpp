// SPDX-License-Identifier: MIT
// bluenoise-remesh-halfedge [-n N]... [--runs R] MESH...: the remesh's Delaunay flips
// (remesh::flip_edges, on OpenMesh's halfedge mesh) against the same algorithm on a directed-edge
// hash map (how the library did it before), on the meshes flip_edges receives inside the
// pipeline; also the defect check (remesh::find_defects) against building the OpenMesh mesh
// alone. One markdown table on stdout; see bench/results/openmesh_remesh.md.
//
// The inputs are the real ones: the program is linked with --wrap on flip_edges (see
// bench/CMakeLists.txt), so sample_file's calls go through capture_flip_input(), which keeps a
// copy of the arguments of the last call and calls the original.
#include <oneapi/tbb/global_control.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <numbers>
#include <optional>
#include <string>
#include <tuple>
#include <unordered_map>
#include <unordered_set>
#include <utility>
#include <vector>

#include "bench_main.h"
#include "bluenoise/errors.h"
#include "bluenoise/pipeline.h"
#include "bluenoise/stopwatch.h"
#include "halfedge_mesh.h"
#include "remesh_internal.h"

namespace bluenoise::remesh {

// flip_edges under --wrap: BLUENOISE_FLIP_EDGES_SYMBOL is its mangled name (bench/CMakeLists.txt).
FlipResult real_flip_edges(TriangleMesh& mesh, std::unordered_set<std::uint64_t> feature_edges,
                           double cos_max_dihedral,
                           const CancelFlag& cancel) __asm__("__real_" BLUENOISE_FLIP_EDGES_SYMBOL);
FlipResult capture_flip_input(
    TriangleMesh& mesh, std::unordered_set<std::uint64_t> feature_edges, double cos_max_dihedral,
    const CancelFlag& cancel) __asm__("__wrap_" BLUENOISE_FLIP_EDGES_SYMBOL);

namespace {

struct FlipInput {
  TriangleMesh mesh;
  std::unordered_set<std::uint64_t> feature_edges;
  double cos_max_dihedral = 1.0;
  std::size_t calls = 0;  // flip passes in the pipeline run (one per round that got that far)
};
FlipInput g_last_input;

}  // namespace

FlipResult capture_flip_input(TriangleMesh& mesh, std::unordered_set<std::uint64_t> feature_edges,
                              double cos_max_dihedral, const CancelFlag& cancel) {
  g_last_input.mesh = mesh;
  g_last_input.feature_edges = feature_edges;
  g_last_input.cos_max_dihedral = cos_max_dihedral;
  ++g_last_input.calls;
  return real_flip_edges(mesh, std::move(feature_edges), cos_max_dihedral, cancel);
}

namespace {

/// The flips as the library ran them before it used OpenMesh: each edge's two faces found in a
/// hash map from directed edge to face (the reference of this benchmark).
class HashMapFlipper {
 public:
  HashMapFlipper(TriangleMesh& mesh, std::unordered_set<std::uint64_t> protected_edges,
                 double cos_max_dihedral)
      : mesh_(mesh),
        protected_(std::move(protected_edges)),
        rule_{mesh.positions, protected_, cos_max_dihedral} {
    const auto& tris = mesh_.triangles;
    face_count_.assign(mesh_.positions.size(), 0);
    for (std::size_t f = 0; f < tris.size(); ++f)
      for (int i = 0; i < 3; ++i) {
        half_[directed_key(tris[f][i], tris[f][(i + 1) % 3])] = static_cast<std::uint32_t>(f);
        ++face_count_[tris[f][i]];
      }
  }

  std::size_t run(const CancelFlag& cancel) {
    std::vector<std::uint64_t> stack;
    for (const auto& [key, f] : half_)
      if ((key >> 32) < (key & 0xffffffffu)) stack.push_back(key);
    return run_flip_stack(stack, mesh_.triangles.size(), cancel,
                          [&](Index a, Index b, std::vector<std::uint64_t>& pushed) {
                            return try_flip(a, b, pushed);
                          });
  }

  /// The feature edges after run(): a flipped feature edge is replaced by its two halves.
  [[nodiscard]] const std::unordered_set<std::uint64_t>& protected_edges() const {
    return protected_;
  }

 private:
  [[nodiscard]] Index third(std::uint32_t f, Index a, Index b) const {
    for (Index v : mesh_.triangles[f])
      if (v != a && v != b) return v;
    return a;
  }

  bool try_flip(Index a, Index b, std::vector<std::uint64_t>& stack) {
    const auto i1 = half_.find(directed_key(a, b));
    const auto i2 = half_.find(directed_key(b, a));
    if (i1 == half_.end() || i2 == half_.end()) return false;
    if (face_count_[a] <= 3 || face_count_[b] <= 3) return false;
    const std::uint32_t f1 = i1->second, f2 = i2->second;  // f1 = (a, b, c), f2 = (b, a, d)
    const Index c = third(f1, a, b), d = third(f2, a, b);
    if (c == d || half_.count(directed_key(c, d)) != 0 || half_.count(directed_key(d, c)) != 0)
      return false;
    Index on_feature = kNoLabel;
    if (!rule_.allows(a, b, c, d, on_feature)) return false;
    // (a, b, c) + (b, a, d) -> (d, b, c) + (c, a, d).
    for (auto [u, v] : {std::pair{a, b}, {b, c}, {c, a}, {b, a}, {a, d}, {d, b}})
      half_.erase(directed_key(u, v));
    mesh_.triangles[f1] = {d, b, c};
    mesh_.triangles[f2] = {c, a, d};
    for (auto [u, v, f] :
         {std::tuple{d, b, f1}, {b, c, f1}, {c, d, f1}, {c, a, f2}, {a, d, f2}, {d, c, f2}})
      half_[directed_key(u, v)] = f;
    record_flip(a, b, c, d, on_feature, protected_, face_count_, stack);
    return true;
  }

  TriangleMesh& mesh_;
  std::unordered_set<std::uint64_t> protected_;
  FlipRule rule_;
  std::unordered_map<std::uint64_t, std::uint32_t> half_;
  std::vector<std::uint32_t> face_count_;
};

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  const std::size_t m = v.size() / 2;
  return v.size() % 2 == 1 ? v[m] : 0.5 * (v[m - 1] + v[m]);
}

struct Row {
  std::size_t triangles = 0, flips = 0, hash_flips = 0, differing = 0;
  bool same_features = false;
  double om_ms = 0, hash_ms = 0, defects_ms = 0, om_check_ms = 0;
};

Row measure(const FlipInput& in, int runs) {
  Row row;
  row.triangles = in.mesh.triangles.size();
  std::vector<double> om, hash, defects, check;
  TriangleMesh om_out, hash_out;
  std::unordered_set<std::uint64_t> om_features, hash_features;
  const CancelFlag cancel{};
  for (int r = 0; r < runs; ++r) {
    // The copies are the caller's in both versions (flip_if_valid copies the mesh and the set).
    TriangleMesh m1 = in.mesh;
    std::unordered_set<std::uint64_t> e1 = in.feature_edges;
    Stopwatch timer;
    FlipResult done = real_flip_edges(m1, std::move(e1), in.cos_max_dihedral, cancel);
    om.push_back(timer.lap());  // the library's: halfedge mesh built, flipped, written back
    row.flips = done.flips;

    TriangleMesh m2 = in.mesh;
    std::unordered_set<std::uint64_t> e2 = in.feature_edges;
    timer.lap();  // the copies above are not timed
    HashMapFlipper flipper(m2, std::move(e2), in.cos_max_dihedral);
    row.hash_flips = flipper.run(cancel);
    hash.push_back(timer.lap());
    hash_features = flipper.protected_edges();

    // The defect check on what verify() then receives (the flipped mesh).
    timer.lap();
    const Defects d = find_defects(m1);
    defects.push_back(timer.lap());
    static_cast<void>(d);
    const bool built = to_halfedge_mesh(m1).has_value();
    check.push_back(timer.lap());
    if (!built) throw Error(ErrorCode::Internal, "OpenMesh refused a triangle of the flipped mesh");

    om_out = std::move(m1);
    om_features = std::move(done.feature_edges);
    hash_out = std::move(m2);
  }
  for (std::size_t f = 0; f < om_out.triangles.size(); ++f)
    row.differing += om_out.triangles[f] != hash_out.triangles[f] ? 1 : 0;
  row.same_features = om_features == hash_features;
  row.om_ms = median(om);
  row.hash_ms = median(hash);
  row.defects_ms = median(defects);
  row.om_check_ms = median(check);
  return row;
}

int run(int argc, char** argv) {
  CLI::App app{"remesh flips: directed-edge hash map vs OpenMesh halfedge mesh",
               "bluenoise-remesh-halfedge"};
  std::vector<std::string> inputs;
  std::vector<std::size_t> counts{1000, 20000};
  int runs = 7;
  int threads = 2;
  app.add_option("inputs", inputs)->required();
  app.add_option("-n", counts, "target sample counts");
  app.add_option("--runs", runs, "timed runs per case (the median is reported)");
  app.add_option("--threads", threads, "threads for the pipeline (the flips are serial)");
  CLI11_PARSE(app, argc, argv);
  tbb::global_control control(tbb::global_control::max_allowed_parallelism,
                              static_cast<std::size_t>(std::max(1, threads)));
  std::printf(
      "| mesh | N | triangles | flips | hash-map ms | OpenMesh ms (build+flip+write-back) | "
      "ratio | same triangles | find_defects ms | OpenMesh build of flipped mesh ms |\n");
  std::printf("|---|---|---|---|---|---|---|---|---|---|\n");
  for (const std::string& input : inputs)
    for (std::size_t n : counts) {
      PipelineOptions options;
      options.sampling.target_samples = n;
      options.triangulate = true;
      g_last_input = {};
      static_cast<void>(sample_file(input, options));
      if (g_last_input.calls == 0) throw Error(ErrorCode::Internal, input + ": no flip pass ran");
      const Row row = measure(g_last_input, runs);
      const bool same = row.differing == 0 && row.same_features && row.flips == row.hash_flips;
      std::printf("| %s | %zu | %zu | %zu | %.2f | %.2f | %.2f | %s | %.2f | %.2f |\n",
                  std::filesystem::path(input).filename().string().c_str(), n, row.triangles,
                  row.flips, row.hash_ms, row.om_ms, row.om_ms / row.hash_ms,
                  same ? "yes"
                       : ("no (" + std::to_string(row.differing) + " differ, flips " +
                          std::to_string(row.hash_flips) + ")")
                             .c_str(),
                  row.defects_ms, row.om_check_ms);
      std::fflush(stdout);
      if (g_last_input.calls > 1)
        std::cerr << input << " N=" << n << ": " << g_last_input.calls
                  << " flip passes, the last one measured\n";
    }
  return 0;
}

}  // namespace

}  // namespace bluenoise::remesh

int main(int argc, char** argv) {
  return bluenoise::bench::guarded_main("bluenoise-remesh-halfedge", bluenoise::remesh::run, argc,
                                        argv);
}
