// SPDX-License-Identifier: MIT
// Triangulation of the samples (paper step 4, docs/design.md §2.7) and the measurements of a
// remesh against its input (topology, triangle quality, Hausdorff distance).
//
// Decisions:
// - Connectivity: the dual of the samples' geodesic Voronoi diagram on M_sub. Every M_sub
//   vertex is labelled with its nearest sample (multi-source Dijkstra on the edges of M_sub);
//   every M_sub triangle whose three corners carry three distinct labels gives one output
//   triangle, oriented like that M_sub triangle, so the output is oriented like the input.
//   Dijkstra rather than fast marching: the labels only need connected cells (each vertex takes
//   its label from a neighbour on its shortest path), and the metrication error only bends the
//   Voronoi edges slightly; the edge flips below remove the effect on the triangles.
// - Creases and boundaries: the "feature graph" of M_sub is its boundary edges and the edges
//   whose two endpoints are classified sharp or corner and whose dihedral angle is at least
//   feature_angle_deg. Its vertices are labelled first by a 1D Voronoi diagram along the graph
//   (sources: the samples on it) and keep that label; the 2D labelling then grows from the
//   samples and from those vertices. Consecutive samples along a crease or boundary thus own
//   adjacent cells across a feature edge, and their dual edge is an output edge (a boundary
//   edge of the output on an open boundary).
// - Ambiguities are resolved locally, in this order: triangles repeated with the same
//   orientation (a Voronoi vertex split over adjacent M_sub triangles) are merged; a crease
//   sample whose cell is in no dual triangle (enclosed by its neighbours along a short crease
//   loop) gets the crease cut around its cell and the labelling is redone; a sample whose cell
//   touches only two others (a degree-2 "flap" (c, a, b) + (c, b, a)) is inserted into the edge
//   (a, b) (an edge split); three cells meeting at two Voronoi vertices and nowhere else give a
//   "pillow" (a, b, c) + (a, c, b) attached only at its corners, which is removed; two cells
//   touching in two places give an edge with four triangles, and one pair of them is flipped
//   (best smallest angle, no fold); a sample still in no triangle is inserted into the
//   neighbouring output triangle that contains its projection (1-to-3 split) or, on an open
//   boundary, into the nearest boundary edge. When the result still fails a check, the
//   labelling is redone on M_sub refined by one 1-to-4 midpoint split (discretisation
//   artefacts vanish), up to max_refinements times.
// - Quality: an interior edge that is not a feature edge is flipped when that raises the
//   smaller of the two triangles' smallest angles (the Delaunay criterion in the plane) and the
//   two triangles, before and after, are within max_flip_dihedral_deg of each other (any
//   dihedral when one triangle is degenerate, but never a fold); a flip never creates an
//   existing edge nor a vertex with fewer than three triangles. A feature edge is flipped only
//   when a sample lies on it: three samples on one straight crease segment, the outer two
//   joined by a feature edge, make a flat triangle; the flip removes it and the crease then
//   runs through the middle sample (its two edges become the feature edges). By default
//   vertices never move: vertex i of the output is sample i, at the sample. The dihedral bound
//   is kept small: the poor triangles come from the sampling itself, not from the bound
//   (docs/remesh.md, "Measured").
// - Relaxation (opt-in, relax_iterations > 0, `--relax K`): for users who want the remesh more
//   than the exact samples. K Gauss-Seidel passes of tangential Lloyd relaxation, each followed
//   by the flips: a smooth vertex on no crease or boundary edge moves to the area-weighted
//   centroid of its triangles within its tangent plane and then onto the nearest point of
//   M_sub (the input surface: midpoint subdivision does not move it). A move that turns one of
//   its triangles by more than 30 degrees, lowers their smallest angle below min(old, 20
//   degrees), or leaves the old position (on the surface) further than 5% of the mean edge
//   length from the new triangles (tips and ridges would be pulled in), is undone. Crease,
//   boundary, corner and sharp samples stay where they are, so the features are kept exactly
//   (in quality mode after the snap below); the relaxed mesh is verified like the unrelaxed
//   one, and dropped (relax_dropped) if it fails a check.
// - Quality mode (snap_to_features, set by PipelineOptions::remesh_mode = Quality): a subdivided
//   crease is classified as a band two or three M_sub vertices wide and dart throwing may take
//   any vertex of it, but the remesh's creases follow the feature graph; a feature sample beside
//   the graph is then joined to the chain by a flat triangle. Before labelling, each such sample
//   moves to the nearest graph vertex within kSnapRings rings that is not a sample
//   (docs/remesh.md, "Modes").
// - Cost: the two labelling sweeps are label-correcting Dijkstra with a bucket queue, linear in
//   practice; M_sub's topology is counted from its adjacency, not with topology_stats().
// - Verification, always, at the end: every sample is a vertex; edge- and vertex-manifold;
//   consistently oriented; no duplicate triangle (same three vertices) and no degenerate one
//   (Q below kDegenerateQuality); the same components, boundary loops and genus as M_sub.
//   A result that fails is never returned: triangulate_samples() throws TriangulationError.
// - Topology-aware vertices (add_vertices, on by default; docs/remesh.md): the remesh may add
//   M_sub vertices to the samples, appended after them (vertex i < N is still sample i).
//   Before labelling, every boundary loop gets a vertex at least every max_boundary_gap along
//   it and at least three vertices whatever its length (sampled like a crease: consecutive ones
//   are joined by a boundary edge). Then, in rounds: a connected component with no sample gets
//   its smallest vertex; when the dual fails a check, each cell at a local defect (a vertex in
//   no triangle, an edge with more than two triangles, a vertex with two fans, a corner of a
//   flat triangle left after the flips) and each cell that is not a disk (not connected, or
//   Euler characteristic V - E + F of its vertices, edges and triangles other than 1: an
//   annulus around a handle, a thin part or a hole, a whole closed piece) gets the vertex of
//   the cell farthest from its sample, and the vertices are labelled again. At most
//   max_insertion_rounds rounds and max(kMinAddedVertices, N / 2) vertices; the pipeline is
//   never re-run.
// - Too few samples even so: TriangulationError (ErrorCode::Usage, exit 64) saying which check
//   failed, how many vertices were added, the mesh's genus, boundary loops and components, and
//   an estimated count ("needs an estimated ~K samples, got N: raise -n"), K = twice the vertex
//   count reached plus the cells still bad, rounded up to 100: an estimate, not a search. We
//   fail rather than return a remesh flagged as invalid, because a caller that writes the mesh
//   would otherwise ship a broken file; the error names the fix.
#pragma once

#include <cstddef>
#include <functional>
#include <string>
#include <string_view>
#include <vector>

#include "bluenoise/classification.h"
#include "bluenoise/errors.h"
#include "bluenoise/mesh.h"
#include "bluenoise/mesh_topology.h"

namespace bluenoise {

/// A triangle with Q below this counts as degenerate (Q = 1 for an equilateral triangle;
/// 1e-3 is a triangle whose smallest angle is about 0.03 degrees).
inline constexpr double kDegenerateQuality = 1e-3;

/// The most relaxation passes a caller may ask for (`--relax`, outputs.mesh_relax); a bound on
/// the work, well past where the gain stops (docs/remesh.md, "Measured").
inline constexpr int kMaxRelaxIterations = 100;

/// The remesh adds at most max(kMinAddedVertices, N / 2) vertices to N samples; past that the
/// samples are too few and the triangulation fails with an estimate of the count that works.
inline constexpr std::size_t kMinAddedVertices = 64;

/// With snap_to_features: how many rings of M_sub around a feature sample are searched for the
/// crease line (a subdivided crease is classified as a band two or three vertices wide).
inline constexpr int kSnapRings = 2;

struct TriangulationOptions {
  /// Crease edges of M_sub: dihedral angle (between face normals) at least this, in degrees,
  /// with both endpoints classified sharp or corner. 25 is just under the classifier's sharp
  /// threshold (lambda2 >= 0.05, about a 26 degree crease).
  double feature_angle_deg = 25.0;
  /// Edge flips only between triangles whose normals differ by at most this (degrees).
  double max_flip_dihedral_deg = 12.0;
  bool improve = true;      ///< run the Delaunay edge flips
  int max_refinements = 1;  ///< 1-to-4 refinements of M_sub tried when the dual still fails
  /// Add remesh vertices where the samples' dual cannot close (see "Topology-aware vertices"
  /// above); false: fail at once, every vertex is a sample.
  bool add_vertices = true;
  /// With add_vertices: the longest arc along a boundary loop without a vertex (0: no bound).
  /// sample_mesh sets 4 R_min, twice the spacing of smooth samples (radius about 2 R_min).
  double max_boundary_gap = 0.0;
  /// Rounds of "split the bad cells, label again" before giving up (each is one labelling).
  int max_insertion_rounds = 8;
  /// Move each feature sample that is off the crease line onto it (see "Quality mode" above)
  /// before labelling: vertex i is then within kSnapRings M_sub edges of sample i.
  bool snap_to_features = false;
  /// Passes of tangential relaxation after the flips (0: off, vertex i stays at sample i).
  /// Moves the smooth vertices that are on no crease or boundary edge and lie on M_sub.
  int relax_iterations = 0;
  /// The surface relaxed vertices are projected onto: the mesh M_sub subdivides (the same
  /// surface with far fewer triangles, so its search tree is cheap; sample_mesh passes its
  /// input). nullptr: M_sub itself. Must outlive the call.
  const TriangleMesh* relax_surface = nullptr;
  CancelFlag cancel{};
  /// Called with one line of progress as the remesh works: the start, each round that adds
  /// vertices (why and how many), each refinement of M_sub. Empty: silent.
  std::function<void(std::string_view line)> on_progress;
};

/// What the triangulation had to do, for the report.
struct TriangulationStats {
  int refinements = 0;                ///< M_sub refinements that were needed
  std::size_t flap_splits = 0;        ///< degree-2 flaps resolved by an edge split
  std::size_t merged_duplicates = 0;  ///< same-orientation repeats of a dual triangle merged
  std::size_t pillows_removed = 0;    ///< isolated pairs (a, b, c) + (a, c, b) removed
  std::size_t crease_cuts = 0;        ///< relabellings with the crease cut at enclosed samples
  std::size_t edges_unzipped = 0;     ///< edges of cells touching twice, one side flipped
  std::size_t orphans_inserted = 0;   ///< samples in no dual triangle, inserted by a 1-to-3 split
  std::size_t added_vertices = 0;     ///< vertices added to the samples (all reasons)
  std::size_t boundary_vertices_added = 0;  ///< of which on boundary loops with < 3 samples
  int insertion_rounds = 0;                 ///< rounds of "split the bad cells, label again"
  std::size_t flips = 0;                    ///< edge flips done by the quality pass
  std::size_t feature_edges = 0;            ///< output edges that follow a crease or a boundary
  std::size_t snapped_samples = 0;          ///< feature samples moved onto the crease line
  std::size_t relaxed_vertices = 0;         ///< vertices the relaxation moved off their sample
  std::size_t relax_rejected = 0;           ///< relaxation moves undone (a fold or a worse angle)
  bool relax_dropped = false;  ///< the relaxed mesh failed a check; the unrelaxed one kept
};

struct TriangulationResult {
  /// Vertex i < N is sample i: at the sample's position, or moved along M_sub by the
  /// relaxation; vertex N + k is the M_sub vertex added_vertices[k].
  TriangleMesh mesh;
  std::vector<Index> added_vertices;  ///< M_sub vertices the remesh added, in vertex order
  TriangulationStats stats;
};

/// Thrown when the dual cannot be made to meet the guarantees (ErrorCode::Usage): almost always
/// too few samples for the mesh's topology. what() says which check failed.
class TriangulationError : public Error {
 public:
  explicit TriangulationError(const std::string& message) : Error(ErrorCode::Usage, message) {}
};

/// Triangulates the samples sitting on the vertices `samples` of `sub` (M_sub; edge- and
/// vertex-manifold, oriented, as subdivide_midpoint() makes it) using `classification` (of
/// sub's vertices) for the creases. Preconditions: the sample vertices are distinct and in
/// range, adjacency is VertexAdjacency(sub). Throws TriangulationError when a guarantee cannot
/// be met, Error(Usage) on bad arguments, Cancelled. Pure function; thread-safe.
[[nodiscard]] TriangulationResult triangulate_samples(const TriangleMesh& sub,
                                                      const VertexAdjacency& adjacency,
                                                      const std::vector<Index>& samples,
                                                      const Classification& classification,
                                                      const TriangulationOptions& options = {});

/// Everything reported about a remesh, measured against its input.
struct RemeshQuality {
  TopologyStats input;
  TopologyStats output;
  std::size_t nonmanifold_vertices = 0;  ///< output vertices whose faces are not one fan
  std::size_t inconsistent_edges = 0;    ///< output edges whose two faces run them the same way
  std::size_t duplicate_triangles = 0;   ///< output triangles repeating another's vertex set
  std::size_t degenerate_triangles = 0;  ///< output triangles with Q < kDegenerateQuality
  /// Area fraction of the output whose normal agrees (positive dot product) with the normal of
  /// the nearest input triangle; the output is oriented like the input when this is > 0.5.
  double orientation_agreement = 0.0;
  // Triangle quality Q = 2 sqrt(3) S / (p h_max) (S area, p semi-perimeter, h_max longest edge).
  double quality_min = 0.0;
  double quality_mean = 0.0;
  // Smallest angle of each triangle, degrees: its minimum and mean over the triangles, and the
  // percentage of triangles whose smallest angle is under 30 degrees.
  double angle_min_deg = 0.0;
  double angle_mean_deg = 0.0;
  double angle_below_30_percent = 0.0;
  // Hausdorff distance (sampled), in % of the input's bounding-box diagonal.
  double hausdorff_percent = 0.0;            ///< max of the two one-sided distances
  double hausdorff_to_input_percent = 0.0;   ///< max over output points of distance to input
  double hausdorff_to_remesh_percent = 0.0;  ///< max over input points of distance to output
  double mean_distance_percent = 0.0;        ///< mean over both point sets
  std::size_t hausdorff_points = 0;          ///< points sampled, both sides together

  /// Closed/open, manifold, oriented, no duplicate or degenerate triangle, and the same
  /// components, boundary loops and genus as the input.
  [[nodiscard]] bool meets_guarantees() const;
};

struct RemeshMeasureOptions {
  /// Points sampled on each surface for the Hausdorff distance (besides all the vertices),
  /// spread over the triangles in proportion to their area.
  std::size_t hausdorff_points = 100'000;
};

/// Measures `remesh` against `input` (both indexed triangle meshes; any vertex count). Nearest
/// points come from an AABB tree over each mesh's triangles, queried in parallel (oneTBB).
/// Deterministic; pure function; thread-safe. Independent of the sampler (bluenoise analyze
/// --mesh calls it on any pair of meshes).
[[nodiscard]] RemeshQuality measure_remesh(const TriangleMesh& input, const TriangleMesh& remesh,
                                           const RemeshMeasureOptions& options = {});

}  // namespace bluenoise
