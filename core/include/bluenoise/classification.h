// SPDX-License-Identifier: MIT
// Vertex classification by normal tensor voting (paper step 2, SPEC 2.3; Kim, Choi & Lee 2009).
#pragma once

#include "bluenoise/mesh.h"
#include "bluenoise/mesh_topology.h"

#include <array>
#include <cstddef>
#include <vector>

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
};

struct Classification {
  std::vector<VertexClass> classes;
  /// Normalised eigenvalues (lambda1 >= lambda2 >= lambda3, sum 1) of each vertex's tensor.
  std::vector<std::array<double, 3>> eigenvalues;
  double sigma = 0.0;  ///< the sigma actually used
  std::array<std::size_t, 3> counts{};  ///< vertices per class (corner, sharp, smooth)
};

/// Classifies every vertex of `mesh` (normally M_sub). The tensor of vertex v is
/// T_v = sum_f w_f n_f n_f^T over the faces f whose centroid is within sigma of v (and the
/// faces around v), w_f = (A_f / A_max) exp(-|v - c_f| / (sigma / 3)), normalised to trace 1.
/// A corner must also be the strongest corner candidate (largest lambda3) within sigma.
/// Runs in parallel with oneTBB (nests inside a caller's task arena). Thread-safe.
[[nodiscard]] Classification classify_vertices(const TriangleMesh& mesh,
                                               const VertexAdjacency& adjacency,
                                               const ClassificationOptions& options);

/// "Without classification": every vertex smooth with lambda = (1, 0, 0).
[[nodiscard]] Classification uniform_classification(std::size_t vertex_count);

}  // namespace bluenoise
