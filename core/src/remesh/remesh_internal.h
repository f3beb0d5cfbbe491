// SPDX-License-Identifier: MIT
// Internal: the pieces of triangulate_samples() (bluenoise/triangulation.h explains the method),
// one file each: labelling.cpp (the feature graph and the nearest-sample labels), dual.cpp (dual
// triangles), repair.cpp (local repairs of the dual), verify.cpp (the checks), flips.cpp (the
// Delaunay edge flips), relax.cpp (tangential relaxation), add_vertices.cpp (topology-aware
// vertices), triangulate.cpp (the rounds and refinements) and hausdorff.cpp (measure_remesh).
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <string>
#include <unordered_set>
#include <vector>

#include "bluenoise/mesh.h"
#include "bluenoise/mesh_topology.h"
#include "bluenoise/triangulation.h"

namespace bluenoise::remesh {

inline constexpr Index kNoLabel = std::numeric_limits<Index>::max();
inline constexpr double kInf = std::numeric_limits<double>::infinity();

inline std::uint64_t edge_key(Index a, Index b) {
  return (std::uint64_t{std::min(a, b)} << 32) | std::max(a, b);
}
inline std::uint64_t directed_key(Index a, Index b) { return (std::uint64_t{a} << 32) | b; }

// Triangle geometry

inline double corner_angle(const Vec3& at, const Vec3& p, const Vec3& q) {
  const Vec3 u = p - at, v = q - at;
  return std::atan2(u.cross(v).norm(), u.dot(v));
}

/// Q = 2 sqrt(3) S / (p h_max): 1 for an equilateral triangle, 0 for a degenerate one.
inline double triangle_quality(const Vec3& a, const Vec3& b, const Vec3& c) {
  const double la = (b - c).norm(), lb = (c - a).norm(), lc = (a - b).norm();
  const double h = std::max({la, lb, lc});
  const double p = 0.5 * (la + lb + lc);
  if (!(h > 0.0)) return 0.0;
  const double s = 0.5 * (b - a).cross(c - a).norm();
  return 2.0 * std::sqrt(3.0) * s / (p * h);
}

/// The smallest angle of a triangle is the one opposite its shortest edge (law of sines), so
/// one atan2 instead of three (this is in the flips' and the relaxation's inner loops).
inline double smallest_angle(const Vec3& a, const Vec3& b, const Vec3& c) {
  const double la = (b - c).squaredNorm(), lb = (c - a).squaredNorm(), lc = (a - b).squaredNorm();
  if (la <= lb && la <= lc) return corner_angle(a, b, c);
  return lb <= lc ? corner_angle(b, c, a) : corner_angle(c, a, b);
}

inline Vec3 unit_normal(const Vec3& a, const Vec3& b, const Vec3& c) {
  const Vec3 n = (b - a).cross(c - a);
  const double len = n.norm();
  return len > 0.0 ? Vec3(n / len) : Vec3::Zero();
}

// Labelling (labelling.cpp): 1D Voronoi along the feature graph, then 2D Voronoi on M_sub

struct FeatureGraph {
  std::vector<std::array<Index, 2>> edges;
  std::vector<std::array<Index, 2>> boundary;  // the boundary edges (also in `edges`)
  std::vector<std::uint32_t> offsets;          // CSR over vertices
  std::vector<Index> neighbors;
  /// Fills offsets and neighbors from `edges` (n: the vertex count).
  void index_edges(std::size_t n);
  [[nodiscard]] std::size_t degree(Index v) const { return offsets[v + 1] - offsets[v]; }
};

/// Boundary edges, and edges between two feature-class vertices with a dihedral angle of at
/// least the feature angle.
FeatureGraph build_feature_graph(const TriangleMesh& sub, const VertexAdjacency& adjacency,
                                 const std::vector<std::uint8_t>& feature_vertex,
                                 double cos_feature_angle);

/// Quality mode (TriangulationOptions::snap_to_features): each feature-class sample that is not
/// on `graph` (a subdivided crease is classified as a band two or three vertices wide, and the
/// sampler may take any of them) moves to the nearest graph vertex within `rings` rings of M_sub
/// that is not a sample. Updates `samples` and `is_sample`; returns how many moved.
std::size_t snap_to_feature_graph(const TriangleMesh& sub, const VertexAdjacency& adjacency,
                                  const FeatureGraph& graph,
                                  const std::vector<std::uint8_t>& feature_vertex, int rings,
                                  std::vector<Index>& samples,
                                  std::vector<std::uint8_t>& is_sample);

/// Smallest index of x's set (path halving).
Index find_root(std::vector<Index>& parent, Index x);

/// topology_stats() of M_sub, from its adjacency in linear time (M_sub is edge- and
/// vertex-manifold, so a boundary loop is a connected component of the boundary edges).
TopologyStats reference_topology(const TriangleMesh& sub, const VertexAdjacency& adjacency,
                                 const FeatureGraph& graph);

/// Nearest-sample label of every vertex (kNoLabel where no sample is reachable). Feature-graph
/// vertices are labelled along the graph first and keep that label.
std::vector<Index> label_vertices(const TriangleMesh& sub, const VertexAdjacency& adjacency,
                                  const FeatureGraph& graph, const std::vector<Index>& samples,
                                  std::vector<double>* distance = nullptr);

// Dual triangles (dual.cpp)

/// Rotates an oriented triangle so its smallest index comes first (keeps the orientation).
Triangle canonical(Triangle t);

struct Dual {
  std::vector<Triangle> triangles;
  std::unordered_set<std::uint64_t> feature_edges;  // undirected label pairs across features
  std::size_t merged = 0;
};

Dual build_dual(const TriangleMesh& sub, const std::vector<Index>& label,
                const FeatureGraph& graph);

/// The feature graph without the edges that touch the cell of a sample in no dual triangle, or a
/// vertex next to it: such a cell (a crease sample whose neighbours along a short crease loop
/// enclose it) then grows in 2D like a smooth sample's. Returns `graph` unchanged (same edge
/// count) when every sample is in a triangle.
FeatureGraph without_orphan_features(const TriangleMesh& sub, const VertexAdjacency& adjacency,
                                     const FeatureGraph& graph, const std::vector<Index>& label,
                                     const Dual& dual, std::size_t samples);

/// Faces around each vertex.
std::vector<std::vector<std::uint32_t>> vertex_faces(const std::vector<Triangle>& tris,
                                                     std::size_t n);

/// Rotates t so that v comes first; t must contain v (checked: a logic error, never a hang).
Triangle starting_at(Triangle t, Index v);

// Local repairs of the dual (repair.cpp)

/// A sample c whose cell touches only a and b gives the flap (c, a, b) + (c, b, a) over the edge
/// (a, b), which also carries (a, b, x) and (b, a, y). Inserts c into that edge:
/// (a, c, x), (c, b, x), (b, c, y), (c, a, y). Returns the number of flaps resolved.
std::size_t split_flaps(std::vector<Triangle>& tris, std::size_t n);

/// Three cells that meet at two Voronoi vertices of opposite orientation and nowhere else give
/// the "pillow" (a, b, c) + (a, c, b), glued to nothing along its edges and pinching a, b and c.
/// Removes such pairs (a corner left with no triangle is an orphan for insert_orphans()).
/// Returns the number removed.
std::size_t remove_pillows(std::vector<Triangle>& tris);

/// Cells a and b that touch in two separate places give the edge (a, b) four triangles, two in
/// each direction. One of the two pairs (a, b, x) + (b, a, y) is flipped to (y, b, x) +
/// (x, a, y), the pairing chosen for the best smallest angle without a fold; the other pair
/// keeps the edge. Returns the number of edges resolved.
std::size_t unzip_doubled_edges(std::vector<Triangle>& tris, const std::vector<Vec3>& p);

/// Samples in no triangle (a cell touching fewer than three others, or a pillow corner) are
/// inserted into the triangle around a neighbouring cell's sample that contains their
/// projection best (a 1-to-3 split). Returns the number inserted; the rest stay orphans.
std::size_t insert_orphans(std::vector<Triangle>& tris, const std::vector<Vec3>& p,
                           const TriangleMesh& sub, const std::vector<Index>& label);

// Checks (verify.cpp; shared by the verification and measure_remesh)

struct Defects {
  std::size_t unreferenced = 0;
  std::size_t degenerate = 0;
  std::size_t duplicate = 0;
  std::size_t inconsistent_edges = 0;  // an edge run the same way by two faces
  std::size_t nonmanifold_vertices = 0;
};

/// Counts the defects of `mesh`; with `at`, also marks the vertices at a local defect (in no
/// triangle, on an edge run twice the same way, or with faces that are not one fan).
Defects find_defects(const TriangleMesh& mesh, std::vector<std::uint8_t>* at = nullptr);

/// Empty when `mesh` meets every guarantee against `reference` (M_sub's topology); otherwise
/// what failed.
std::string verify(const TriangleMesh& mesh, const TopologyStats& reference,
                   bool allow_degenerate = false);

// Edge flips towards the Delaunay criterion (flips.cpp)

/// The flip rule of flip_edges(), apart from its connectivity: may the edge (a, b) between the
/// triangles (a, b, c) and (b, a, d) become (d, b, c) + (c, a, d)? Yes when that raises their
/// smallest angle and folds nothing (dihedral angles within cos_max_dihedral). A feature edge
/// flips only where a sample lies on it (a flat triangle whose apex is between a and b):
/// `on_feature` then gets that apex (kNoLabel otherwise), and the feature runs through it.
struct FlipRule {
  const std::vector<Vec3>& p;
  const std::unordered_set<std::uint64_t>& features;
  double cos_max_dihedral;
  [[nodiscard]] bool allows(Index a, Index b, Index c, Index d, Index& on_feature) const;
};
/// After the edge (a, b) flipped to (c, d): a feature edge (on_feature != kNoLabel) replaced by
/// (a, on_feature) and (on_feature, b), the four vertices' face counts updated, and the four
/// edges around pushed on `stack` to be tried again.
void record_flip(Index a, Index b, Index c, Index d, Index on_feature,
                 std::unordered_set<std::uint64_t>& features,
                 std::vector<std::uint32_t>& face_count, std::vector<std::uint64_t>& stack);

/// The flip loop of flip_edges(): sorts the edge keys in `stack`, then pops them (largest
/// first) and calls try_flip(a, b, stack) on each, which pushes the edges a flip changes; at
/// most 20 flips per triangle. Returns the number of flips.
template <class TryFlip>
std::size_t run_flip_stack(std::vector<std::uint64_t>& stack, std::size_t triangles,
                           const CancelFlag& cancel, TryFlip&& try_flip) {
  std::sort(stack.begin(), stack.end());  // deterministic order
  std::size_t flips = 0;
  const std::size_t limit = 20 * triangles + 100;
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

struct FlipResult {
  std::size_t flips = 0;
  /// The feature edges after the flips: a flipped feature edge is replaced by its two halves.
  std::unordered_set<std::uint64_t> feature_edges;
};

/// Flips the edges of `mesh` (TriangulationOptions::improve): an edge not in `feature_edges`
/// when that raises the smaller smallest angle of its two triangles and both pairs of
/// triangles are within the dihedral bound (cos_max_dihedral); a feature edge only when a
/// sample lies on it. Deterministic.
FlipResult flip_edges(TriangleMesh& mesh, std::unordered_set<std::uint64_t> feature_edges,
                      double cos_max_dihedral, const CancelFlag& cancel);

// Tangential relaxation (relax.cpp)

/// Relaxes the remesh `mesh` on the surface of M_sub (options.relax_surface, else `sub`):
/// options.relax_iterations passes, each followed by the Delaunay flips, which keep
/// `feature_edges` up to date. Fixed: the vertices on feature edges (creases, boundaries) and
/// the samples classified corner or sharp, so the features stay where the samples put them.
void relax(TriangleMesh& mesh, const TriangleMesh& sub, const std::vector<Index>& samples,
           const std::vector<std::uint8_t>& feature_vertex,
           std::unordered_set<std::uint64_t>& feature_edges, const TriangulationOptions& options,
           TriangulationStats& stats);

// Topology-aware vertices (add_vertices.cpp): where the samples' dual cannot close, the remesh
// adds vertices

/// Connected piece of every M_sub vertex, numbered in order of their smallest vertex.
std::vector<Index> vertex_pieces(const TriangleMesh& sub, std::size_t& count);

/// Adds `v` to the samples unless it is one already; returns whether it was added.
bool add_vertex(Index v, std::vector<Index>& samples, std::vector<std::uint8_t>& is_sample);

/// Every boundary loop of M_sub gets a vertex at least every `max_gap` along it (0: no bound)
/// and at least three vertices, whatever its length: a loop with
/// fewer gets, one at a time, the loop vertex farthest along the loop from those on it (the
/// loop's smallest vertex first when it has none). Two cells cannot close a hole. Returns the
/// number added.
std::size_t add_boundary_loop_vertices(const FeatureGraph& graph, const std::vector<Vec3>& p,
                                       double max_gap, std::vector<Index>& samples,
                                       std::vector<std::uint8_t>& is_sample);

/// The samples whose cell (the M_sub vertices labelled with it, with the edges and triangles
/// among them) is not a disk: not connected, or of Euler characteristic V - E + F other than 1
/// (an annulus around a handle, a thin part or a hole; a whole closed piece).
std::vector<Index> cells_not_disks(const TriangleMesh& sub, const VertexAdjacency& adjacency,
                                   const std::vector<Index>& label, std::size_t samples);

/// For each cell in `cells` (sorted), the vertex of that cell farthest from its sample; a cell
/// of one vertex gives none. Ties go to the smaller vertex.
std::vector<Index> farthest_in_cells(const std::vector<Index>& cells,
                                     const std::vector<Index>& label,
                                     const std::vector<double>& dist, std::size_t samples);

/// Component of the mesh with no sample: the smallest vertex of each (with triangles) whose
/// vertices are unlabelled.
std::vector<Index> unsampled_pieces(const VertexAdjacency& adjacency,
                                    const std::vector<Index>& label,
                                    const std::vector<Index>& piece, std::size_t pieces);

}  // namespace bluenoise::remesh
