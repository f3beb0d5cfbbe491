// SPDX-License-Identifier: MIT
// Vertex classification by normal tensor voting (paper step 2; Kim, Choi & Lee 2009), at the
// scale of the sample spacing. The decision, its formulas and its limits: docs/classification.md.
#pragma once

#include <array>
#include <cstddef>
#include <span>
#include <vector>

#include "bluenoise/errors.h"
#include "bluenoise/mesh.h"
#include "bluenoise/mesh_topology.h"
#include "bluenoise/subdivision.h"

namespace bluenoise {

enum class Classifier {
  /// Default. Two voting scales tied to R_min (the smallest sample radius, so they change with
  /// N): sigma = sigma_per_r_min * R_min and sigma_s = small_fraction * sigma. With the
  /// normalised eigenvalues l1 >= l2 >= l3 of a tensor, the crease saliency is l2 - l3 (isotropic
  /// noise raises l2 and l3 alike) and the corner saliency l3. A vertex is
  ///  - sharp when, at the small scale, l2 - l3 >= sharp_threshold (a crease of dihedral
  ///    >= ~26 degrees runs within sigma_s) AND that saliency is concentrated
  ///    ((l2 - l3)_small >= concentration * (l2 - l3)_large: on a crease both scales see the same
  ///    two normal clusters, ratio ~1; on a surface of curvature radius rho >> sigma the
  ///    saliency grows like (scale / rho)^2, so the ratio is ~(sigma_s / sigma)^2 = 1/16) AND
  ///    the large-scale normals form two separate groups, cluster_spread() <= max_cluster_spread
  ///    (a discontinuity, not a spread: a rounded rim, a valley or noise is no crease). A fillet
  ///    of radius r is a crease for r <~ R_min / 4 and smooth above (measured on
  ///    filleted-cube:R: 0.2 R_min crease, 0.3 smooth). Thinned across the crease (a sharp
  ///    vertex is the saliency maximum among its M_sub neighbours across the crease direction);
  ///  - a corner when l3_small >= corner_threshold_small, concentrated the same way, persistent
  ///    (l3_large >= persistence * l3_small: noise averages out in the larger disk), meeting at
  ///    a point (corner_spread() <= max_corner_spread: no rounded tip), and the strongest such
  ///    candidate within corner_separation * sigma.
  /// Normals are denoised before voting (denoise_iterations of a bilateral filter over the
  /// faces sharing a vertex, angle scale denoise_angle_deg), so surface noise of ~0.1% of the
  /// diagonal on a fine tessellation does not make creases (corners: the persistence test).
  ScaleAware,
  /// The reproduction configuration: one scale sigma = sigma_fraction * bounding-box diagonal
  /// whatever N, sharp when l2 >= sharp_threshold (0.05), corner when l3 >= corner_threshold
  /// (0.02), raw face normals, and the one-ring bend test (ring_fraction).
  Paper,
};

struct ClassificationOptions {
  Classifier classifier = Classifier::ScaleAware;
  /// Absolute voting radius sigma in mesh units; 0 means: by the classifier (below).
  double sigma = 0.0;
  /// ScaleAware: sigma = sigma_per_r_min * r_min. r_min = 0 (not given, e.g. a caller without a
  /// target count) falls back to sigma_fraction * bounding-box diagonal.
  double r_min = 0.0;
  double sigma_per_r_min = 2.0;
  /// Paper (and the fallback above): sigma = sigma_fraction * bounding-box diagonal.
  double sigma_fraction = 0.01;
  /// ScaleAware: sigma_s = small_fraction * sigma.
  double small_fraction = 0.25;
  /// Sharp feature when the crease saliency reaches this (0.05 ~ a 26 degree crease).
  double sharp_threshold = 0.05;
  /// Paper: corner when lambda3 >= corner_threshold.
  double corner_threshold = 0.02;
  /// ScaleAware: corner when the small-scale lambda3 >= this. Higher than the paper's value: a
  /// coarse icosphere vertex (five 19-degree facets) reaches lambda3 ~ 0.02, a noisy face
  /// ~0.05, a cone tip of half angle 27 degrees 0.2, a cube corner 0.33.
  double corner_threshold_small = 0.04;
  /// ScaleAware: small-scale saliency >= concentration * large-scale saliency.
  double concentration = 0.25;
  /// ScaleAware: a corner's large-scale lambda3 >= persistence * its small-scale lambda3.
  double persistence = 0.5;
  /// ScaleAware: a sharp vertex's large-scale normals form two separate clusters:
  /// cluster_spread() <= max_cluster_spread (see there: creases and fillets of r <~ R_min / 4
  /// pass; curvature, valleys, rounded rims and noise do not). 0.12 rather than the continuous
  /// model's 0.25: a coarse tessellation breaks a smooth rim into a few facets, each a tight
  /// group of its own (measured: bench/run_classification.sh).
  double max_cluster_spread = 0.12;
  /// ScaleAware: a corner's large-scale normals meet at a point: corner_spread() <= this.
  double max_corner_spread = 0.12;
  /// ScaleAware: corner candidates closer than corner_separation * sigma compete, the strongest
  /// stays (Paper: within sigma). One corner's candidates lie within about sigma_s of it, so
  /// sigma / 2 (= R_min) merges them and keeps distinct corners R_min apart: SOCKET's close
  /// corners, suppressed within sigma, are kept (bench/run_classification.sh).
  double corner_separation = 0.5;
  int denoise_iterations = 3;
  double denoise_angle_deg = 20.0;
  /// A feature vertex must lie on a bend of M_sub (two of its face normals differ); Paper also
  /// asks its own one-ring tensor for lambda2 >= ring_fraction * sharp_threshold (corners:
  /// lambda3 >= ring_fraction * corner_threshold). This keeps feature classes thin.
  double ring_fraction = 0.25;
  CancelFlag cancel{};  ///< polled once per block of vertices in the parallel loops
};

/// The paper's configuration, for reproduction (`bluenoise sample --classifier paper`).
[[nodiscard]] ClassificationOptions paper_classification();

struct Classification {
  std::vector<VertexClass> classes;
  /// Normalised eigenvalues (lambda1 >= lambda2 >= lambda3, sum 1) of each vertex's
  /// (large-scale) tensor; they set the adaptive radius (sampling.h). Single precision, like
  /// the tensors they come from (SymmetricTensor): 12 B per M_sub vertex instead of 24, at the
  /// classification's memory peak.
  std::vector<std::array<float, 3>> eigenvalues;
  double sigma = 0.0;                   ///< the sigma actually used
  double sigma_small = 0.0;             ///< ScaleAware: the small scale used (Paper: 0)
  std::array<std::size_t, 3> counts{};  ///< vertices per class (corner, sharp, smooth)
  std::size_t vote_vertices = 0;        ///< size of the vote mesh the tensors were integrated on
};

/// sigma for a mesh with this bounding-box diagonal (see ClassificationOptions).
[[nodiscard]] double resolve_sigma(const ClassificationOptions& options, double bbox_diagonal);

/// The longest vote-mesh edge for this sigma: sigma for Paper, sigma / 2 for ScaleAware (the
/// small scale, sigma / 4, then still sees a one-ring). The quadrature thus has the same
/// resolution whatever M_sub's density: sigma is a length, not a ring count.
[[nodiscard]] double vote_edge_length(const ClassificationOptions& options, double sigma);

/// The mesh the tensors are integrated on: the input refined to vote_edge_length(). For
/// ScaleAware in two steps, to twice that length and then to it; the second step's vertices
/// (about 3/4 of them) are listed in `interpolated` as (vertex, a, b), the edge they split, in
/// the order they were made. vote_tensors() integrates only the small disk at them and takes
/// their large scale from a and b (the large kernel, sigma / 3 wide, varies little over one
/// edge of sigma), except where the parents' cluster values straddle a threshold: those are
/// integrated in full. Why, and what it was measured against: docs/classification.md,
/// "Scales". `renumber`: the vertices in Z order (reorder_along_z_curve), `interpolated`
/// numbered so.
struct VoteMesh {
  SubdividedMesh refined;
  std::vector<std::array<Index, 3>> interpolated;
};
[[nodiscard]] VoteMesh build_vote_mesh(const TriangleMesh& mesh, double sigma,
                                       const ClassificationOptions& options,
                                       std::size_t max_vertices, bool renumber);

/// A symmetric 3x3 tensor kept as its six distinct entries in single precision: 24 bytes
/// instead of a Matrix3d's 72, and M_sub holds two per vertex. The tensors are summed in double
/// precision and stored once normalised to trace 1, where float's 1e-7 is far below any
/// threshold applied to their eigenvalues.
struct SymmetricTensor {
  std::array<float, 6> entries{};  ///< xx, yy, zz, xy, xz, yz
  [[nodiscard]] static SymmetricTensor of(const Eigen::Matrix3d& m);
  [[nodiscard]] Eigen::Matrix3d matrix() const;
  /// The entry-wise mean of a and b (interpolation along an edge).
  [[nodiscard]] static SymmetricTensor mean(const SymmetricTensor& a, const SymmetricTensor& b);
};

/// Normal voting tensors at two scales for the vertices [0, count) of a vote mesh.
struct VoteTensors {
  std::vector<SymmetricTensor> large;  ///< radius sigma
  std::vector<SymmetricTensor> small;  ///< radius sigma_s (Paper: equal to `large`)
  /// ScaleAware: the two-cluster spread of the large-scale normals (cluster_spread below);
  /// 1 where the neighbourhood is planar. Paper: empty.
  std::vector<float> spread;
  /// ScaleAware: corner_spread() of the large-scale normals where the small tensor shows a
  /// corner; 1 elsewhere. Paper: empty.
  std::vector<float> corner_spread;
};

/// Two normal clusters or a spread? The weighted normals of a neighbourhood, oriented to the
/// tensor's principal axis e1 and expressed as angles phi = atan2(n.e2, n.e1) in the plane of
/// its two main axes, are split into two groups by the optimal 1D two-means cut; the result is
/// the pooled within-group standard deviation divided by the angle between the group means
/// (1 when there is no spread at all). A crease or a fillet of radius << sigma gives two tight
/// groups (ratio ~0.01 sharp, 0.09 at r = 0.05 sigma, 0.20 at r = sigma / 4); any smooth
/// spread of normals, a cylinder of any radius, a valley or isotropic noise, gives ~0.37-0.38
/// (a continuous or unimodal distribution); fillets of r = sigma / 2 give 0.28.
/// The spread out of that plane (`off_plane`: the weighted sum of squared angles to it) counts
/// as within-group spread: a ring of normals around a vertex of a coarse polyhedron projects
/// onto e2 as two groups but is no crease. `phi_weight` holds (phi, weight) pairs and is
/// reordered.
[[nodiscard]] double cluster_spread(std::vector<std::pair<double, double>>& phi_weight,
                                    double off_plane = 0.0);

/// Normals meeting at a point, or a cap? The weighted (normal, weight) pairs, in azimuthal
/// equidistant coordinates around their mean, are either concentrated at one angle from the
/// mean (a cone tip or a symmetric corner: all facets equally inclined; ratio of the standard
/// deviation of that angle to its mean) or in three or four tight groups (any corner of three
/// faces, or four where a chamfer meets it or the disk spans both sides of a thin plate: Lloyd
/// k-means for k = 3 and 4, pooled standard deviation over the distance of the closest two
/// means).
/// Returns the smaller ratio; 1 when the normals cancel. A rounded tip, a saddle, a vertex of
/// a coarse polyhedron seen over several rings of facets, or isotropic noise spread their
/// normals over a disk and give >~ 0.3.
[[nodiscard]] double corner_spread(const std::vector<std::pair<Vec3, double>>& normals);

/// T_v = sum_f A_f exp(-|v - c_f| / (sigma / 3)) n_f n_f^T over the faces f of `vote_mesh`
/// whose centroid is within sigma of v and connected to v through vertices within sigma (plus
/// v's own faces), normalised to trace 1; the small tensor sums the faces within sigma_s. (The
/// paper's 1/A_max factor is a constant per vertex and vanishes in the normalisation.) Normals
/// are denoised first for ScaleAware. Parallel (oneTBB), deterministic for any thread count.
/// `interpolated` (ScaleAware, from build_vote_mesh; every index below count): those vertices
/// get the large tensor and the cluster values as the mean of their parents', the cluster
/// values kept only where their own tensors would have run the test (1 elsewhere). ScaleAware,
/// where the mesh is far finer than sigma: in each cell of side sigma / 4 holding 4 or more
/// vertices to integrate, one representative sums the large disk and the others take its values
/// (docs/classification.md, "Scales").
[[nodiscard]] VoteTensors vote_tensors(const TriangleMesh& vote_mesh,
                                       const VertexAdjacency& adjacency, std::size_t count,
                                       double sigma, const ClassificationOptions& options,
                                       std::span<const std::array<Index, 3>> interpolated = {});

/// M_sub's tensors without a copy per M_sub vertex: vertex v takes the entry-wise mean of the
/// vote tensors at sources[v] = (a, b), a == b for a vote vertex itself (linear interpolation
/// along the vote mesh's edges). 8 bytes per M_sub vertex instead of 56, at the
/// classification's memory peak (docs/performance.md).
struct TensorField {
  VoteTensors vote;
  std::vector<std::array<Index, 2>> sources;  ///< empty: `vote` holds one tensor per vertex
};

/// The field over a midpoint subdivision of the vote mesh: vertex vote_count + i split the edge
/// parents[i]. When a parent is itself a midpoint (more than one level), the tensors are
/// interpolated level by level into `vote` instead and `sources` stays empty.
[[nodiscard]] TensorField extend_to_midpoints(VoteTensors vote, std::size_t vote_count,
                                              const std::vector<std::array<Index, 2>>& parents);

/// Follows a renumbering of the vertices (reorder_along_z_curve): vertex i gets the tensors of
/// old vertex order[i].
void permute(TensorField& field, const std::vector<Index>& order);

/// Classifies the vertices of `mesh` (M_sub) from their tensors (see Classifier). Takes the
/// tensors by value, so a caller that moves them in has each field freed once it is read.
[[nodiscard]] Classification classify_vertices(const TriangleMesh& mesh,
                                               const VertexAdjacency& adjacency,
                                               TensorField tensors, double sigma,
                                               const ClassificationOptions& options);

/// The one-call form: tensors integrated on `mesh` refined to the vote resolution (or on `mesh`
/// itself when it is already that fine), then classify_vertices(). Thread-safe.
[[nodiscard]] Classification classify_vertices(const TriangleMesh& mesh,
                                               const VertexAdjacency& adjacency,
                                               const ClassificationOptions& options);

/// "Without classification": every vertex smooth with lambda = (1, 0, 0).
[[nodiscard]] Classification uniform_classification(std::size_t vertex_count);

}  // namespace bluenoise
