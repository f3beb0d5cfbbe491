// SPDX-License-Identifier: MIT
// Quality measures of a point set on a mesh: relative radius (Euclidean and geodesic), nearest-
// neighbour statistics, coverage, corners hit and gaps along the sharp creases. They work on any
// point set that lies on the surface (ours, or a peer tool's points that are not mesh vertices).
#pragma once

#include <cstddef>
#include <filesystem>
#include <optional>
#include <vector>

#include "bluenoise/geodesic.h"
#include "bluenoise/mesh.h"
#include "bluenoise/subdivision.h"

namespace bluenoise {

/// Points read from a PLY file, with the optional per-point properties our samples carry.
struct PointCloud {
  std::vector<Vec3> positions;
  std::optional<std::vector<VertexClass>> classes;  ///< when a `class` property is present
  std::optional<std::vector<double>> radii;         ///< when a `radius` property is present
};

/// Reads the `vertex` element of a PLY file (ASCII, binary little- or big-endian): x, y, z and,
/// when present, `class` and `radius`; other properties and elements are skipped (list
/// properties included). Throws Error(InputMissing) when the file cannot be opened and
/// Error(InvalidInput) naming the file when it is not such a PLY. Thread-safe.
[[nodiscard]] PointCloud read_point_cloud_ply(const std::filesystem::path& path);

/// Just the positions of read_point_cloud_ply().
[[nodiscard]] std::vector<Vec3> read_points_ply(const std::filesystem::path& path);

struct QualityOptions {
  /// An interior edge is a feature edge when the angle between its two face normals exceeds
  /// this (degrees, in (0, 180)).
  double feature_angle_deg = 30.0;
  /// Boundary edges of an open mesh count as feature edges too (they are lines a
  /// feature-preserving sampler should follow).
  bool boundary_edges_are_features = true;
  /// M_ref, the mesh geodesics are measured on, is the input auto-subdivided at edge midpoints
  /// until every edge is at most this fraction of the spacing (in (0, 1]).
  double geodesic_edge_fraction = 0.1;
  Geodesic geodesic = Geodesic::Fmm;
  /// A pair counts in QualityReport::radius_violations when d / max(R(s), R(t)) < 1 - this.
  /// The default absorbs the disagreement between M_ref's metric and the sampler's own M_sub.
  double radius_tolerance = 0.01;
  /// Refuse (Error(Usage)) to build an M_ref with more vertices than this.
  std::size_t max_reference_vertices = 40'000'000;
};

/// Quality of a point set. Lengths called "ratio" are in units of `spacing`; distances are
/// +infinity where undefined (fewer than two samples, a sample alone in its component).
struct QualityReport {
  std::size_t count = 0;       ///< n, number of points
  double area = 0.0;           ///< |M|, mesh units squared
  double bbox_diagonal = 0.0;  ///< of the mesh, mesh units
  /// Hexagonal-packing spacing 2 sqrt(|M| / (2 sqrt(3) n)): the distance between neighbours of
  /// n points in a perfect hexagonal arrangement of area |M|. Mesh units.
  double spacing = 0.0;

  // Euclidean (exact, hash grid).
  double d_min_euclidean = 0.0;    ///< smallest distance between two points, mesh units
  double rho_euclidean = 0.0;      ///< d_min_euclidean / spacing
  double mean_nn_euclidean = 0.0;  ///< mean over points of (nearest-neighbour distance / spacing)

  // Geodesic (on M_ref, points snapped to their nearest M_ref vertex). Where the snapped
  // distance is below the Euclidean one, the Euclidean one is used (a geodesic is never shorter).
  double d_min_geodesic = 0.0;      ///< mesh units
  double rho_geodesic = 0.0;        ///< d_min_geodesic / spacing
  double mean_nn_geodesic = 0.0;    ///< mean over points with a finite nearest neighbour
  std::size_t isolated_points = 0;  ///< points with no other point in their component
  /// Largest geodesic distance from an M_ref vertex to its nearest point, / spacing
  /// (a maximal Poisson-disk set with radius r has coverage <= r / spacing).
  double coverage = 0.0;
  /// Smallest over pairs of d_geodesic(s, t) / max(R(s), R(t)) when radii were given (>= 1 for
  /// a valid Poisson-disk set). Searched up to 1.2: a value of 1.2 means "at least 1.2".
  std::optional<double> radius_ratio_min;
  /// Pairs with d_geodesic < (1 - radius_tolerance) max(R(s), R(t)), when radii were given.
  std::size_t radius_violations = 0;

  // Sharp features of the input (feature edges per QualityOptions).
  std::size_t feature_edges = 0;
  std::size_t crease_chains = 0;  ///< chains of feature edges between nodes, and closed loops
  double crease_length = 0.0;     ///< total length of the feature edges, mesh units
  std::size_t crease_points = 0;  ///< points within 1e-6 * diagonal of a feature edge
  std::size_t corners = 0;        ///< input vertices with >= 3 incident feature edges
  std::size_t corners_hit = 0;    ///< corners with a point within 1e-6 * diagonal
  /// Gaps along the creases, / spacing. Each chain is cut at the arc-length positions of the
  /// points on it and at its two ends (a chain end is a corner or an endpoint of a crease and
  /// counts as needing a point; a closed loop has no ends). The pieces of non-zero length are
  /// the gaps: the largest one, and their mean (total crease length / number of gaps). A chain
  /// with no point on it is one gap of its full length; a loop with one point, too. 0 when the
  /// mesh has no feature edge.
  double feature_gap_max = 0.0;
  double feature_gap_mean = 0.0;

  // M_ref, so a reader can judge the error of the geodesic numbers.
  std::size_t reference_vertices = 0;
  double reference_edge = 0.0;  ///< longest edge of M_ref, mesh units
  double snap_max = 0.0;        ///< largest point-to-snapped-vertex distance / spacing
  double snap_mean = 0.0;       ///< mean of the same

  /// Per point: geodesic nearest-neighbour distance / spacing (+infinity when isolated); the
  /// data behind mean_nn_geodesic, for histograms.
  std::vector<double> nn_geodesic;
};

/// M_ref, the reference mesh geodesics are measured on, and the points snapped to it.
struct ReferenceMesh {
  SubdividedMesh refined;             ///< the input split at edge midpoints, Z-order renumbered
  std::vector<Index> snapped;         ///< per point: its nearest M_ref vertex
  std::vector<double> snap_distance;  ///< per point: distance to that vertex, mesh units
};

/// Builds M_ref: `mesh` midpoint-subdivided until every edge is at most `max_edge` (mesh units,
/// > 0), vertices renumbered along a Z-order curve (memory locality of geodesic searches), and
/// every point snapped to its nearest M_ref vertex (exact, hash grid). Shared by
/// analyze_samples() and the surface spectrum. Throws Error(Usage) when M_ref would have more
/// than `max_vertices` vertices. Thread-safe (parallel with oneTBB).
[[nodiscard]] ReferenceMesh build_reference_mesh(const TriangleMesh& mesh,
                                                 const std::vector<Vec3>& points, double max_edge,
                                                 std::size_t max_vertices);

/// Measures `points` on `mesh` (a repaired mesh: edge-manifold; the points should lie on it).
/// `radii`, when given, has one Poisson-disk radius per point (mesh units). Euclidean measures
/// use a uniform hash grid; geodesic ones run one early-stopping GeodesicSearch per point on
/// M_ref (in parallel with oneTBB) and one multi-source sweep for the coverage.
/// Throws Error(Usage) for an empty point set, radii of the wrong length, options out of range
/// or an M_ref over max_reference_vertices. Pure function of its arguments; thread-safe.
[[nodiscard]] QualityReport analyze_samples(const TriangleMesh& mesh,
                                            const std::vector<Vec3>& points,
                                            const std::vector<double>* radii,
                                            const QualityOptions& options = {});

}  // namespace bluenoise
