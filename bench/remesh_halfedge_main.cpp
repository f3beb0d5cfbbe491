// SPDX-License-Identifier: MIT
// bluenoise-remesh-halfedge [-n N]... [--runs R] MESH...: the remesh's Delaunay flips
// (remesh::flip_edges, a directed-edge hash map) against the same algorithm on OpenMesh's
// halfedge mesh, on the meshes flip_edges receives inside the pipeline; also the defect check
// (remesh::find_defects) against building the OpenMesh mesh alone. One markdown table on stdout;
// see bench/results/openmesh_remesh.md.
//
// The inputs are the real ones: the program is linked with --wrap on flip_edges (see
// bench/CMakeLists.txt), so sample_file's calls go through capture_flip_input(), which keeps a
// copy of the arguments of the last call and calls the original.
#include <oneapi/tbb/global_control.h>

#include <CLI/CLI.hpp>
#include <OpenMesh/Core/Mesh/DefaultTriMesh.hh>
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <numbers>
#include <optional>
#include <string>
#include <unordered_set>
#include <utility>
#include <vector>

#include "bench_main.h"
#include "bluenoise/errors.h"
#include "bluenoise/pipeline.h"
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

using OpenMesh::TriMesh;
using VH = OpenMesh::VertexHandle;

/// TriMesh of `mesh` (vertex i and face f keep their indices); nullopt when add_face refuses
/// a triangle (a non-manifold or inconsistently oriented configuration).
std::optional<TriMesh> build_openmesh(const TriangleMesh& mesh) {
  TriMesh om;
  om.reserve(mesh.positions.size(), 3 * mesh.triangles.size() / 2 + 3, mesh.triangles.size());
  for (const Vec3& p : mesh.positions) om.add_vertex(TriMesh::Point(p.x(), p.y(), p.z()));
  for (const Triangle& t : mesh.triangles)
    if (!om.add_face(VH(static_cast<int>(t[0])), VH(static_cast<int>(t[1])),
                     VH(static_cast<int>(t[2])))
             .is_valid())
      return std::nullopt;
  return om;
}

/// flips.cpp's Flipper on OpenMesh's halfedge mesh: the same criterion, feature rule, order and
/// limit. Geometry is read from `mesh.positions` (the same doubles as the hash-map version).
class OpenMeshFlipper {
 public:
  OpenMeshFlipper(TriangleMesh& mesh, TriMesh om, std::unordered_set<std::uint64_t> protected_edges,
                  double cos_max_dihedral)
      : mesh_(mesh),
        om_(std::move(om)),
        protected_(std::move(protected_edges)),
        cos_max_(cos_max_dihedral) {
    face_count_.assign(mesh_.positions.size(), 0);
    for (const Triangle& t : mesh_.triangles)
      for (Index v : t) ++face_count_[v];
    slot_.resize(mesh_.triangles.size());
    for (std::size_t f = 0; f < slot_.size(); ++f) slot_[f] = static_cast<std::uint32_t>(f);
  }

  std::size_t run(const CancelFlag& cancel) {
    std::vector<std::uint64_t> stack;
    stack.reserve(om_.n_edges());
    for (const auto e : om_.edges())
      if (!e.is_boundary())
        stack.push_back(
            edge_key(static_cast<Index>(e.v0().idx()), static_cast<Index>(e.v1().idx())));
    std::sort(stack.begin(), stack.end());
    std::size_t flips = 0;
    const std::size_t limit = 20 * mesh_.triangles.size() + 100;
    while (!stack.empty() && flips < limit) {
      const std::uint64_t key = stack.back();
      stack.pop_back();
      const auto a = static_cast<Index>(key >> 32), b = static_cast<Index>(key & 0xffffffffu);
      if (try_flip(a, b, stack)) {
        if ((++flips & 1023u) == 0) cancel.check();
      }
    }
    return flips;
  }

  /// Writes the faces back into mesh_.triangles, each in the slot and rotation flips.cpp gives.
  void write_back() {
    for (const auto f : om_.faces()) {
      const auto h = om_.halfedge_handle(f);
      const auto h1 = om_.next_halfedge_handle(h);
      mesh_.triangles[slot_[static_cast<std::size_t>(f.idx())]] = {
          static_cast<Index>(om_.to_vertex_handle(h).idx()),
          static_cast<Index>(om_.to_vertex_handle(h1).idx()),
          static_cast<Index>(om_.to_vertex_handle(om_.next_halfedge_handle(h1)).idx())};
    }
  }

  [[nodiscard]] const std::unordered_set<std::uint64_t>& protected_edges() const {
    return protected_;
  }

 private:
  [[nodiscard]] bool apex_on_edge(Index m, Index a, Index b) const {
    const auto& p = mesh_.positions;
    return triangle_quality(p[a], p[b], p[m]) < kDegenerateQuality &&
           corner_angle(p[m], p[a], p[b]) > 2.0 * std::numbers::pi / 3.0;
  }

  bool try_flip(Index a, Index b, std::vector<std::uint64_t>& stack) {
    const auto h = om_.find_halfedge(VH(static_cast<int>(a)), VH(static_cast<int>(b)));
    if (!h.is_valid()) return false;
    const auto o = om_.opposite_halfedge_handle(h);
    if (om_.is_boundary(h) || om_.is_boundary(o)) return false;
    if (face_count_[a] <= 3 || face_count_[b] <= 3) return false;
    // f1 = (a, b, c) on h, f2 = (b, a, d) on o.
    const auto c = static_cast<Index>(om_.to_vertex_handle(om_.next_halfedge_handle(h)).idx());
    const auto d = static_cast<Index>(om_.to_vertex_handle(om_.next_halfedge_handle(o)).idx());
    Index on_feature = kNoLabel;
    if (protected_.count(edge_key(a, b)) != 0) {
      if (apex_on_edge(c, a, b)) {
        on_feature = c;
      } else if (apex_on_edge(d, a, b)) {
        on_feature = d;
      } else {
        return false;
      }
    }
    if (c == d || om_.find_halfedge(VH(static_cast<int>(c)), VH(static_cast<int>(d))).is_valid())
      return false;
    const auto& p = mesh_.positions;
    const double old_min =
        std::min(smallest_angle(p[a], p[b], p[c]), smallest_angle(p[b], p[a], p[d]));
    const double new_min =
        std::min(smallest_angle(p[d], p[b], p[c]), smallest_angle(p[c], p[a], p[d]));
    if (!(new_min > old_min + 1e-9)) return false;
    const Vec3 n1 = unit_normal(p[a], p[b], p[c]), n2 = unit_normal(p[b], p[a], p[d]);
    const Vec3 n3 = unit_normal(p[d], p[b], p[c]), n4 = unit_normal(p[c], p[a], p[d]);
    const double q1 = triangle_quality(p[a], p[b], p[c]), q2 = triangle_quality(p[b], p[a], p[d]);
    const bool degenerate = q1 < 0.05 || q2 < 0.05;
    if (!degenerate && n1.dot(n2) < cos_max_) return false;
    if (n3.dot(n4) < cos_max_) return false;
    const Vec3 mean = (q1 < kDegenerateQuality ? Vec3::Zero() : n1) +
                      (q2 < kDegenerateQuality ? Vec3::Zero() : n2);
    if (!(n3.dot(mean) > 0.0) || !(n4.dot(mean) > 0.0)) return false;
    if (!degenerate && (n3.dot(n1) < cos_max_ || n4.dot(n2) < cos_max_)) return false;
    // OpenMesh turns f1 into (c, a, d) and f2 into (d, b, c), each starting at its new vertex;
    // flips.cpp puts (d, b, c) in f1's slot: swap the slots.
    const auto f1 = static_cast<std::size_t>(om_.face_handle(h).idx());
    const auto f2 = static_cast<std::size_t>(om_.face_handle(o).idx());
    om_.flip(om_.edge_handle(h));
    std::swap(slot_[f1], slot_[f2]);
    if (on_feature != kNoLabel) {
      protected_.erase(edge_key(a, b));
      protected_.insert(edge_key(a, on_feature));
      protected_.insert(edge_key(on_feature, b));
    }
    --face_count_[a];
    --face_count_[b];
    ++face_count_[c];
    ++face_count_[d];
    for (auto [u, v] : {std::pair{a, c}, {c, b}, {b, d}, {d, a}}) stack.push_back(edge_key(u, v));
    return true;
  }

  TriangleMesh& mesh_;
  TriMesh om_;
  std::unordered_set<std::uint64_t> protected_;
  double cos_max_;
  std::vector<std::uint32_t> face_count_;
  std::vector<std::uint32_t> slot_;  // face index -> index in mesh_.triangles
};

using Clock = std::chrono::steady_clock;

double ms_since(Clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
}

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  const std::size_t m = v.size() / 2;
  return v.size() % 2 == 1 ? v[m] : 0.5 * (v[m - 1] + v[m]);
}

struct Row {
  std::size_t triangles = 0, flips = 0, om_flips = 0, differing = 0;
  bool same_features = false;
  double hash_ms = 0, om_ms = 0, om_build_ms = 0, om_flip_ms = 0, om_write_ms = 0;
  double defects_ms = 0, om_check_ms = 0;
};

Row measure(const FlipInput& in, int runs) {
  Row row;
  row.triangles = in.mesh.triangles.size();
  std::vector<double> hash, om, build, flip, write, defects, check;
  TriangleMesh hash_out, om_out;
  std::unordered_set<std::uint64_t> hash_features, om_features;
  const CancelFlag cancel{};
  for (int r = 0; r < runs; ++r) {
    // The copies are the caller's in both versions (flip_if_valid copies the mesh and the set).
    TriangleMesh m1 = in.mesh;
    std::unordered_set<std::uint64_t> e1 = in.feature_edges;
    auto t0 = Clock::now();
    FlipResult done = real_flip_edges(m1, std::move(e1), in.cos_max_dihedral, cancel);
    hash.push_back(ms_since(t0));
    row.flips = done.flips;

    TriangleMesh m2 = in.mesh;
    std::unordered_set<std::uint64_t> e2 = in.feature_edges;
    t0 = Clock::now();
    std::optional<TriMesh> om_mesh = build_openmesh(m2);
    if (!om_mesh) throw Error(ErrorCode::Internal, "OpenMesh refused a triangle of the flip input");
    const double t_build = ms_since(t0);
    auto t1 = Clock::now();
    OpenMeshFlipper flipper(m2, std::move(*om_mesh), std::move(e2), in.cos_max_dihedral);
    row.om_flips = flipper.run(cancel);
    const double t_flip = ms_since(t1);
    t1 = Clock::now();
    flipper.write_back();
    const double t_write = ms_since(t1);
    om.push_back(ms_since(t0));
    build.push_back(t_build);
    flip.push_back(t_flip);
    write.push_back(t_write);
    om_features = flipper.protected_edges();

    // The defect check on what verify() then receives (the flipped mesh).
    t0 = Clock::now();
    const Defects d = find_defects(m1);
    defects.push_back(ms_since(t0));
    static_cast<void>(d);
    t0 = Clock::now();
    const bool built = build_openmesh(m1).has_value();
    check.push_back(ms_since(t0));
    if (!built) throw Error(ErrorCode::Internal, "OpenMesh refused a triangle of the flipped mesh");

    hash_out = std::move(m1);
    hash_features = std::move(done.feature_edges);
    om_out = std::move(m2);
  }
  for (std::size_t f = 0; f < hash_out.triangles.size(); ++f)
    row.differing += hash_out.triangles[f] != om_out.triangles[f] ? 1 : 0;
  row.same_features = hash_features == om_features;
  row.hash_ms = median(hash);
  row.om_ms = median(om);
  row.om_build_ms = median(build);
  row.om_flip_ms = median(flip);
  row.om_write_ms = median(write);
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
      "ratio | same triangles | OpenMesh build / flip / write-back ms | find_defects ms | "
      "OpenMesh build of flipped mesh ms |\n");
  std::printf("|---|---|---|---|---|---|---|---|---|---|---|\n");
  for (const std::string& input : inputs)
    for (std::size_t n : counts) {
      PipelineOptions options;
      options.sampling.target_samples = n;
      options.triangulate = true;
      g_last_input = {};
      static_cast<void>(sample_file(input, options));
      if (g_last_input.calls == 0) throw Error(ErrorCode::Internal, input + ": no flip pass ran");
      const Row row = measure(g_last_input, runs);
      const bool same = row.differing == 0 && row.same_features && row.flips == row.om_flips;
      std::printf(
          "| %s | %zu | %zu | %zu | %.2f | %.2f | %.2f | %s | %.2f / %.2f / %.2f | %.2f | %.2f "
          "|\n",
          std::filesystem::path(input).filename().string().c_str(), n, row.triangles, row.flips,
          row.hash_ms, row.om_ms, row.om_ms / row.hash_ms,
          same ? "yes"
               : ("no (" + std::to_string(row.differing) + " differ, flips " +
                  std::to_string(row.om_flips) + ")")
                     .c_str(),
          row.om_build_ms, row.om_flip_ms, row.om_write_ms, row.defects_ms, row.om_check_ms);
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
