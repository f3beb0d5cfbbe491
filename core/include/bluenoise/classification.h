// SPDX-License-Identifier: MIT
// Vertex classification by normal tensor voting (paper step 2; Kim, Choi & Lee 2009), at the
// scale of the sample spacing. The decision, its formulas and its limits: docs/classification.md.
#pragma once

#include <array>
#include <cstddef>
#include <vector>

#include "bluenoise/errors.h"
#include "bluenoise/mesh.h"
#include "bluenoise/mesh_topology.h"

namespace bluenoise {

enum class Classifier {
  /// Default. Two voting scales tied to R_min (the smallest sample radius, so they change with
  /// N): sigma = sigma_per_r_min * R_min and sigma_s = small_fraction * sigma. With the
  /// normalised eigenvalues l1 >= l2 >= l3 of a tensor, the crease saliency is l2 - l3 (isotropic
  /// noise raises l2 and l3 alike) and the corner saliency l3. A vertex is
  ///  - sharp when, at the small scale, l2 - l3 >= sharp_threshold (a crease of dihedral
  ///    >= ~26 degrees runs within sigma_s) AND that saliency is concentrated:
  ///    (l2 - l3)_small >= concentration * (l2 - l3)_large. On a crease both scales see the same
  ///    two normal clusters (ratio ~1); on a surface of curvature radius rho >> sigma the
  ///    saliency grows like (scale / rho)^2, so the ratio is ~(sigma_s / sigma)^2 = 1/16. A
  ///    fillet of radius r is a crease for r << sigma_s and smooth for r >~ sigma (R_min units:
  ///    crease at r = 0.5, smooth at r = 2), and thinned across the crease (a sharp vertex is
  ///    the saliency maximum among its M_sub neighbours across the crease direction);
  ///  - a corner when l3_small >= corner_threshold_small, concentrated the same way
  ///    (l3_small >= concentration * l3_large), and the strongest such candidate within sigma.
  /// Normals are denoised before voting (denoise_iterations of a bilateral filter over the
  /// faces sharing a vertex, angle scale denoise_angle_deg), so surface noise of ~0.1-0.3% of
  /// the diagonal on a fine tessellation does not make corners (an isotropic spread) or creases.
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
  double concentration = 0.5;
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
  /// (large-scale) tensor; they set the adaptive radius (sampling.h).
  std::vector<std::array<double, 3>> eigenvalues;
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

/// Normal voting tensors at two scales for the vertices [0, count) of a vote mesh.
struct VoteTensors {
  std::vector<Eigen::Matrix3d> large;  ///< radius sigma
  std::vector<Eigen::Matrix3d> small;  ///< radius sigma_s (Paper: equal to `large`)
};

/// T_v = sum_f A_f exp(-|v - c_f| / (sigma / 3)) n_f n_f^T over the faces f of `vote_mesh`
/// whose centroid is within sigma of v and connected to v through vertices within sigma (plus
/// v's own faces), normalised to trace 1; the small tensor sums the faces within sigma_s. (The
/// paper's 1/A_max factor is a constant per vertex and vanishes in the normalisation.) Normals
/// are denoised first for ScaleAware. Parallel (oneTBB), deterministic for any thread count.
[[nodiscard]] VoteTensors vote_tensors(const TriangleMesh& vote_mesh,
                                       const VertexAdjacency& adjacency, std::size_t count,
                                       double sigma, const ClassificationOptions& options);

/// Extends per-vertex tensors to midpoint-subdivision vertices: vertex first + i gets the mean
/// of its parents' tensors (linear interpolation along the edges of the coarser mesh).
void interpolate_tensors(VoteTensors& tensors, const std::vector<std::array<Index, 2>>& parents);

/// Classifies the vertices of `mesh` (M_sub) from their tensors (see Classifier).
[[nodiscard]] Classification classify_vertices(const TriangleMesh& mesh,
                                               const VertexAdjacency& adjacency,
                                               const VoteTensors& tensors, double sigma,
                                               const ClassificationOptions& options);

/// The one-call form: tensors integrated on `mesh` refined to the vote resolution (or on `mesh`
/// itself when it is already that fine), then classify_vertices(). Thread-safe.
[[nodiscard]] Classification classify_vertices(const TriangleMesh& mesh,
                                               const VertexAdjacency& adjacency,
                                               const ClassificationOptions& options);

/// "Without classification": every vertex smooth with lambda = (1, 0, 0).
[[nodiscard]] Classification uniform_classification(std::size_t vertex_count);

}  // namespace bluenoise
