// SPDX-License-Identifier: MIT
// triangulate_samples(): rounds of "label, dual, repair, flip, check" on M_sub, adding vertices
// where the dual cannot close, then refinements of M_sub while it still fails.
#include <algorithm>
#include <cmath>
#include <numbers>
#include <string>
#include <unordered_set>
#include <utility>

#include "bluenoise/subdivision.h"
#include "remesh_internal.h"

namespace bluenoise {

namespace remesh {

namespace {

struct Attempt {
  TriangulationResult result;
  std::string failure;  // empty on success
  TopologyStats reference;
  std::size_t offenders = 0;  // cells at a defect or not disks in the last failed round
};

/// What every round on one M_sub shares.
struct Context {
  const TriangleMesh& sub;
  const VertexAdjacency& adjacency;
  const FeatureGraph& full_graph;
  const TopologyStats& reference;
  const std::vector<Index>& piece;  ///< connected piece of each vertex (vertex_pieces)
  std::size_t pieces;
  const TriangulationOptions& options;
  bool add_vertices;
};

/// The dual of `label`. When a crease sample is in no dual triangle (enclosed by one or two
/// cells), the vertices are labelled again with the crease cut there (stats.crease_cuts).
Dual labelled_dual(const Context& c, const std::vector<Index>& samples, std::vector<Index>& label,
                   std::vector<double>& dist, TriangulationStats& stats) {
  Dual dual = build_dual(c.sub, label, c.full_graph);
  stats.crease_cuts = 0;
  if (const auto cut =
          without_orphan_features(c.sub, c.adjacency, c.full_graph, label, dual, samples.size());
      cut.edges.size() < c.full_graph.edges.size()) {
    label = label_vertices(c.sub, c.adjacency, cut, samples, &dist);
    dual = build_dual(c.sub, label, cut);
    stats.crease_cuts = 1;
  }
  stats.merged_duplicates = dual.merged;
  return dual;
}

/// r.mesh: the samples' positions and the dual's triangles after the local repairs.
void repair_dual(const TriangleMesh& sub, const std::vector<Index>& label,
                 const std::vector<Index>& samples, Dual& dual, TriangulationResult& r) {
  r.mesh.positions.clear();
  for (Index v : samples) r.mesh.positions.push_back(sub.positions[v]);
  r.stats.flap_splits = split_flaps(dual.triangles, samples.size());
  r.stats.pillows_removed = remove_pillows(dual.triangles);
  r.stats.edges_unzipped = unzip_doubled_edges(dual.triangles, r.mesh.positions);
  r.stats.orphans_inserted = insert_orphans(dual.triangles, r.mesh.positions, sub, label);
  r.mesh.triangles = std::move(dual.triangles);
}

/// The Delaunay flips on r.mesh; a flip pass that broke a check other than degeneracy is
/// dropped.
void flip_if_valid(TriangulationResult& r, std::unordered_set<std::uint64_t>& feature_edges,
                   const TopologyStats& reference, const TriangulationOptions& options) {
  TriangleMesh flipped = r.mesh;
  FlipResult done = flip_edges(flipped, feature_edges,
                               std::cos(options.max_flip_dihedral_deg * std::numbers::pi / 180.0),
                               options.cancel);
  if (verify(flipped, reference, /*allow_degenerate=*/true).empty()) {
    r.mesh = std::move(flipped);
    r.stats.flips = done.flips;
    feature_edges = std::move(done.feature_edges);
  }
}

/// The corners of the flat triangles left (collinear samples the flips could not separate).
std::vector<std::uint8_t> flat_triangle_corners(const TriangleMesh& mesh) {
  std::vector<std::uint8_t> at(mesh.positions.size(), 0);
  const auto& p = mesh.positions;
  for (const Triangle& t : mesh.triangles)
    if (triangle_quality(p[t[0]], p[t[1]], p[t[2]]) < kDegenerateQuality)
      for (Index v : t) at[v] = 1;
  return at;
}

/// The vertices to add: the farthest vertex of each cell at a defect (`at`) and of each cell
/// that is not a disk. `offenders` receives the number of those cells.
std::vector<Index> vertices_for_bad_cells(const Context& c, const std::vector<Index>& label,
                                          const std::vector<std::uint8_t>& at,
                                          const std::vector<double>& dist, std::size_t samples,
                                          std::size_t& offenders) {
  std::vector<Index> cells = cells_not_disks(c.sub, c.adjacency, label, samples);
  for (Index v = 0; v < at.size(); ++v)
    if (at[v]) cells.push_back(v);
  std::sort(cells.begin(), cells.end());
  cells.erase(std::unique(cells.begin(), cells.end()), cells.end());
  offenders = cells.size();
  return farthest_in_cells(cells, label, dist, samples);
}

void progress(const TriangulationOptions& options, const std::string& line) {
  if (options.on_progress) options.on_progress(line);
}

/// One round on the current samples: label, dual, repairs, flips, checks. True when
/// attempt.result.mesh meets every check; otherwise attempt.failure says why and `extra`
/// receives the vertices to add (none when c.add_vertices is off).
bool run_round(const Context& c, const std::vector<Index>& samples, Attempt& attempt, Dual& dual,
               std::vector<double>& dist, std::vector<Index>& extra) {
  TriangulationResult& r = attempt.result;
  std::vector<Index> label = label_vertices(c.sub, c.adjacency, c.full_graph, samples, &dist);
  extra = unsampled_pieces(c.adjacency, label, c.piece, c.pieces);
  attempt.failure = extra.empty() ? "" : "a connected component of the mesh has no sample";
  if (!extra.empty()) return false;
  dual = labelled_dual(c, samples, label, dist, r.stats);
  repair_dual(c.sub, label, samples, dual, r);
  // Degenerate triangles are checked after the flips, which remove most of them.
  attempt.failure = verify(r.mesh, c.reference, /*allow_degenerate=*/true);
  std::vector<std::uint8_t> at;
  if (attempt.failure.empty()) {
    if (c.options.improve) flip_if_valid(r, dual.feature_edges, c.reference, c.options);
    attempt.failure = verify(r.mesh, c.reference);  // always, on what is returned
    if (attempt.failure.empty()) return true;
    if (!c.add_vertices) return false;
    at = flat_triangle_corners(r.mesh);
  } else {
    if (!c.add_vertices) return false;
    static_cast<void>(find_defects(r.mesh, &at));
  }
  extra = vertices_for_bad_cells(c, label, at, dist, samples.size(), attempt.offenders);
  return false;
}

/// With options.relax_iterations: relaxes r.mesh, kept only when it still meets every check
/// (else stats.relax_dropped).
void relax_if_asked(const TriangleMesh& sub, const std::vector<Index>& samples,
                    const std::vector<std::uint8_t>& feature_vertex, const TopologyStats& reference,
                    const TriangulationOptions& options, TriangulationResult& r,
                    std::unordered_set<std::uint64_t>& feature_edges) {
  if (options.relax_iterations <= 0) return;
  TriangleMesh relaxed = r.mesh;
  TriangulationStats relaxed_stats = r.stats;
  std::unordered_set<std::uint64_t> relaxed_features = feature_edges;
  relax(relaxed, sub, samples, feature_vertex, relaxed_features, options, relaxed_stats);
  if (verify(relaxed, reference).empty()) {
    r.mesh = std::move(relaxed);
    r.stats = relaxed_stats;
    feature_edges = std::move(relaxed_features);
  } else {
    r.stats.relax_dropped = true;
  }
}

/// How many of `feature_edges` are edges of `mesh`.
std::size_t count_feature_edges(const TriangleMesh& mesh,
                                const std::unordered_set<std::uint64_t>& feature_edges) {
  std::unordered_set<std::uint64_t> edges;
  for (const Triangle& t : mesh.triangles)
    for (int i = 0; i < 3; ++i) edges.insert(edge_key(t[i], t[(i + 1) % 3]));
  std::size_t count = 0;
  for (std::uint64_t e : feature_edges) count += edges.count(e);
  return count;
}

/// build_feature_graph() of `sub` at options.feature_angle_deg.
FeatureGraph feature_graph(const TriangleMesh& sub, const VertexAdjacency& adjacency,
                           const std::vector<std::uint8_t>& feature_vertex,
                           const TriangulationOptions& options) {
  const double cos_feature = std::cos(options.feature_angle_deg * std::numbers::pi / 180.0);
  return build_feature_graph(sub, adjacency, feature_vertex, cos_feature);
}

/// The dual of `samples` on `sub` with the local repairs. When it fails a check and
/// options.add_vertices is set, vertices are added (see triangulation.h) and the vertices
/// labelled again, up to options.max_insertion_rounds times and `max_added` vertices in all;
/// `samples` and `is_sample` grow by the vertices added (after the first `user_samples`).
/// `full_graph`: feature_graph() of `sub`.
Attempt triangulate_once(const TriangleMesh& sub, const VertexAdjacency& adjacency,
                         const FeatureGraph& full_graph, std::vector<Index>& samples,
                         std::vector<std::uint8_t>& is_sample,
                         const std::vector<std::uint8_t>& feature_vertex,
                         const TriangulationOptions& options, bool add_vertices,
                         std::size_t user_samples, std::size_t max_added) {
  Attempt attempt;
  TriangulationResult& r = attempt.result;
  attempt.reference = reference_topology(sub, adjacency, full_graph);
  if (add_vertices)
    r.stats.boundary_vertices_added = add_boundary_loop_vertices(
        full_graph, sub.positions, options.max_boundary_gap, samples, is_sample);
  std::size_t pieces = 0;
  const std::vector<Index> piece = vertex_pieces(sub, pieces);
  const Context c{sub,   adjacency, full_graph, attempt.reference,
                  piece, pieces,    options,    add_vertices};
  Dual dual;
  std::vector<double> dist;
  for (int round = 0;; ++round) {
    options.cancel.check();
    std::vector<Index> extra;
    if (run_round(c, samples, attempt, dual, dist, extra)) break;
    if (!add_vertices || extra.empty() || round >= options.max_insertion_rounds ||
        samples.size() + extra.size() > user_samples + max_added)
      return attempt;
    for (Index v : extra) add_vertex(v, samples, is_sample);
    ++r.stats.insertion_rounds;
    progress(options, "remesh round " + std::to_string(round + 1) + ": " + attempt.failure + "; " +
                          std::to_string(extra.size()) + " vertices added (" +
                          std::to_string(samples.size() - user_samples) + " in all)");
  }
  relax_if_asked(sub, samples, feature_vertex, attempt.reference, options, r, dual.feature_edges);
  r.stats.feature_edges += count_feature_edges(r.mesh, dual.feature_edges);
  return attempt;
}

}  // namespace

}  // namespace remesh

using remesh::Attempt;
using remesh::triangulate_once;

namespace {

/// The samples as flags per M_sub vertex, after checking the inputs.
std::vector<std::uint8_t> sample_flags(const TriangleMesh& sub, const VertexAdjacency& adjacency,
                                       const std::vector<Index>& samples,
                                       const Classification& classification,
                                       const TriangulationOptions& options) {
  const std::size_t n = sub.positions.size();
  if (classification.classes.size() != n || adjacency.vertex_count() != n)
    throw Error(ErrorCode::Usage,
                "triangulate_samples: classification or adjacency does not "
                "match M_sub");
  if (samples.size() < 3 && !options.add_vertices)
    throw TriangulationError("the triangulation needs at least 3 samples, got " +
                             std::to_string(samples.size()));
  std::vector<std::uint8_t> is_sample(n, 0);
  for (Index v : samples) {
    if (v >= n || is_sample[v])
      throw Error(ErrorCode::Usage,
                  "triangulate_samples: sample vertices out of range or repeated");
    is_sample[v] = 1;
  }
  return is_sample;
}

/// Refines M_sub (1-to-4) while the dual fails, at most options.max_refinements times: the
/// vertices keep their indices. Returns the number of refinements.
int refine_while_failing(const TriangleMesh& sub, std::vector<Index>& vertices,
                         std::vector<std::uint8_t>& is_sample,
                         std::vector<std::uint8_t>& feature_vertex, std::size_t sample_count,
                         const TriangulationOptions& options, Attempt& attempt) {
  TriangleMesh finer;
  int level = 0;
  while (!attempt.failure.empty() && level < options.max_refinements) {
    const TriangleMesh& source = level == 0 ? sub : finer;
    remesh::progress(options, "remesh: " + attempt.failure + "; refining M_sub 1-to-4 (" +
                                  std::to_string(source.positions.size()) + " vertices)");
    SubdividedMesh refined =
        subdivide_midpoint(source, {.mode = SubdivisionMode::Uniform,
                                    .levels = 1,
                                    .max_vertices = 8 * source.positions.size(),
                                    .cancel = options.cancel});
    const std::size_t old = feature_vertex.size();
    feature_vertex.resize(refined.mesh.positions.size());
    is_sample.resize(refined.mesh.positions.size(), 0);
    for (std::size_t i = 0; i < refined.parents.size(); ++i) {
      const auto [a, b] = refined.parents[i];
      feature_vertex[old + i] = feature_vertex[a] && feature_vertex[b];
    }
    const VertexAdjacency refined_adjacency(refined.mesh);
    const TriangulationStats kept = attempt.result.stats;
    attempt = triangulate_once(
        refined.mesh, refined_adjacency,
        remesh::feature_graph(refined.mesh, refined_adjacency, feature_vertex, options), vertices,
        is_sample, feature_vertex, options, false, sample_count, 0);
    attempt.result.stats.boundary_vertices_added = kept.boundary_vertices_added;
    attempt.result.stats.insertion_rounds = kept.insertion_rounds;
    finer = std::move(refined.mesh);
    ++level;
  }
  return level;
}

/// Why the dual did not close, and an estimate of the samples that would close it. An
/// estimate, not a search: the cells that could not be closed are about the size of those split
/// so far, so twice the density of samples the remesh reached usually closes.
std::string failure_message(const Attempt& attempt, std::size_t sample_count,
                            std::size_t vertex_count, std::size_t added, int refinements) {
  const TopologyStats& t = attempt.reference;
  const std::size_t estimate = (2 * (vertex_count + attempt.offenders) + 99) / 100 * 100;
  return "the triangulation of the " + std::to_string(sample_count) +
         " samples fails: " + attempt.failure + " (after adding " + std::to_string(added) +
         " vertices in " + std::to_string(attempt.result.stats.insertion_rounds) + " rounds and " +
         std::to_string(refinements) + " refinements of M_sub); the mesh (genus " +
         std::to_string(t.genus) + ", " + std::to_string(t.boundary_loops) + " boundary loops, " +
         std::to_string(t.components) + " components) needs an estimated ~" +
         std::to_string(estimate) + " samples, got " + std::to_string(sample_count) + ": raise -n";
}

}  // namespace

TriangulationResult triangulate_samples(const TriangleMesh& sub, const VertexAdjacency& adjacency,
                                        const std::vector<Index>& samples,
                                        const Classification& classification,
                                        const TriangulationOptions& options) {
  std::vector<std::uint8_t> is_sample =
      sample_flags(sub, adjacency, samples, classification, options);
  const std::size_t n = sub.positions.size();
  std::vector<std::uint8_t> feature_vertex(n);
  for (std::size_t v = 0; v < n; ++v)
    feature_vertex[v] = classification.classes[v] != VertexClass::Smooth;
  remesh::progress(options, "remesh: the dual of " + std::to_string(samples.size()) +
                                " samples on " + std::to_string(n) + " M_sub vertices");
  std::vector<Index> vertices = samples;  // the samples, then the vertices the remesh adds
  std::size_t snapped = 0;
  const std::size_t max_added = std::max<std::size_t>(kMinAddedVertices, samples.size() / 2);
  Attempt attempt;
  {
    const remesh::FeatureGraph graph =
        remesh::feature_graph(sub, adjacency, feature_vertex, options);
    if (options.snap_to_features)
      snapped = remesh::snap_to_feature_graph(sub, adjacency, graph, feature_vertex, kSnapRings,
                                              vertices, is_sample);
    attempt = triangulate_once(sub, adjacency, graph, vertices, is_sample, feature_vertex, options,
                               options.add_vertices, samples.size(), max_added);
  }
  const std::size_t added = vertices.size() - samples.size();
  const int level = refine_while_failing(sub, vertices, is_sample, feature_vertex, samples.size(),
                                         options, attempt);
  if (!attempt.failure.empty())
    throw TriangulationError(
        failure_message(attempt, samples.size(), vertices.size(), added, level));
  attempt.result.stats.refinements = level;
  attempt.result.added_vertices.assign(
      vertices.begin() + static_cast<std::ptrdiff_t>(samples.size()), vertices.end());
  attempt.result.stats.added_vertices = added;
  attempt.result.stats.snapped_samples = snapped;
  return std::move(attempt.result);
}

}  // namespace bluenoise
