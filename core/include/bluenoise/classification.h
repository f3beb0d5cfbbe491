// SPDX-License-Identifier: MIT
// Vertex classification by normal tensor voting (paper step 2, SPEC 2.3; Kim, Choi & Lee 2009).
#pragma once

#include <array>
#include <cstddef>
#include <vector>

#include "bluenoise/errors.h"
#include "bluenoise/mesh.h"
#include "bluenoise/mesh_topology.h"

namespace bluenoise {

/// Defaults were calibrated on generated shapes with known answers (cube, cylinder, sphere,
/// torus, plates, bracket) and checked on the CAD meshes; see README "Classification".
struct ClassificationOptions {
  /// Neighbourhood radius sigma in mesh units; 0 means sigma_fraction * bounding-box diagonal.
  double sigma = 0.0;
  double sigma_fraction = 0.01;
  /// Sharp feature when lambda2 >= sharp_threshold (0.05 ~ a 26 degree crease).
  double sharp_threshold = 0.05;
  /// Corner when lambda3 >= corner_threshold.
  double corner_threshold = 0.02;
  /// A feature vertex must lie on a bend of M_sub: its own one-ring tensor must have
  /// lambda2 >= ring_fraction * sharp_threshold (corners: lambda3 >= ring_fraction *
  /// corner_threshold). This keeps feature classes one vertex thin, on the input's creases.
  double ring_fraction = 0.25;
  CancelFlag cancel{};  ///< polled once per block of vertices in the parallel loops
};

struct Classification {
  std::vector<VertexClass> classes;
  /// Normalised eigenvalues (lambda1 >= lambda2 >= lambda3, sum 1) of each vertex's tensor.
  std::vector<std::array<double, 3>> eigenvalues;
  double sigma = 0.0;                   ///< the sigma actually used
  std::array<std::size_t, 3> counts{};  ///< vertices per class (corner, sharp, smooth)
  std::size_t vote_vertices = 0;        ///< size of the vote mesh the tensors were integrated on
};

/// sigma for a mesh with this bounding-box diagonal.
[[nodiscard]] double resolve_sigma(const ClassificationOptions& options, double bbox_diagonal);

/// Tensors are integrated over the faces of a "vote mesh": the surface refined so every edge is
/// at most kVoteEdgeFraction * sigma. The quadrature then has the same resolution whatever
/// M_sub's density (SPEC 2.3: sigma is a length, not a ring count).
inline constexpr double kVoteEdgeFraction = 1.0;

/// Normal voting tensors T_v = sum_f A_f exp(-|v - c_f| / (sigma / 3)) n_f n_f^T over the faces
/// f of `vote_mesh` whose centroid is within sigma of v (and the faces around v), normalised to
/// trace 1, for the vertices [0, count) of `vote_mesh`. (The paper's 1/A_max factor is a
/// constant per vertex and vanishes in the normalisation.) Parallel (oneTBB).
[[nodiscard]] std::vector<Eigen::Matrix3d> vote_tensors(const TriangleMesh& vote_mesh,
                                                        const VertexAdjacency& adjacency,
                                                        std::size_t count, double sigma,
                                                        const CancelFlag& cancel = {});

/// Extends per-vertex tensors to midpoint-subdivision vertices: vertex first + i gets the mean
/// of its parents' tensors (linear interpolation along the edges of the coarser mesh).
void interpolate_tensors(std::vector<Eigen::Matrix3d>& tensors,
                         const std::vector<std::array<Index, 2>>& parents);

/// Classifies the vertices of `mesh` (M_sub) from their tensors. A sharp vertex has
/// lambda2 >= sharp_threshold, a corner lambda3 >= corner_threshold, and each must also lie on a
/// bend of M_sub (ring_fraction); a corner must be the strongest candidate within sigma.
[[nodiscard]] Classification classify_vertices(const TriangleMesh& mesh,
                                               const VertexAdjacency& adjacency,
                                               const std::vector<Eigen::Matrix3d>& tensors,
                                               double sigma, const ClassificationOptions& options);

/// The one-call form: tensors integrated on `mesh` refined to the vote resolution (or on `mesh`
/// itself when it is already that fine), then classify_vertices(). Thread-safe.
[[nodiscard]] Classification classify_vertices(const TriangleMesh& mesh,
                                               const VertexAdjacency& adjacency,
                                               const ClassificationOptions& options);

/// "Without classification": every vertex smooth with lambda = (1, 0, 0).
[[nodiscard]] Classification uniform_classification(std::size_t vertex_count);

}  // namespace bluenoise
