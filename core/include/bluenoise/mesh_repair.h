// SPDX-License-Identifier: MIT
// Validation and repair of input meshes. Every repair is counted.
#pragma once

#include <cstddef>
#include <string>

#include "bluenoise/mesh.h"

namespace bluenoise {

struct RepairOptions {
  /// Vertices closer than this fraction of the bounding-box diagonal are welded (0: exact only).
  double weld_tolerance = 0.0;
  /// Triangles with area below (this * diagonal)^2 are degenerate and dropped.
  double degenerate_area_tolerance = 1e-12;
};

/// What repair_mesh() did. Every count is a number of elements removed or changed.
struct RepairReport {
  std::size_t input_vertices = 0;
  std::size_t input_triangles = 0;
  std::size_t welded_vertices = 0;             ///< merged into another vertex at the same position
  std::size_t degenerate_triangles = 0;        ///< repeated index or (near) zero area: dropped
  std::size_t duplicate_triangles = 0;         ///< same vertex set as an earlier triangle: dropped
  std::size_t nonmanifold_edge_triangles = 0;  ///< dropped so that every edge has <= 2 faces
  std::size_t nonmanifold_vertices_split = 0;  ///< extra copies made for vertices with several fans
  std::size_t flipped_triangles = 0;           ///< re-oriented to agree with their neighbours
  std::size_t unreferenced_vertices = 0;       ///< dropped
  std::size_t components = 0;                  ///< connected components kept (all are sampled)
  std::size_t output_vertices = 0;
  std::size_t output_triangles = 0;
};

struct RepairResult {
  TriangleMesh mesh;
  RepairReport report;
};

/// Welds, drops degenerate/duplicate triangles, makes the mesh edge- and vertex-manifold, orients
/// each component consistently and drops unreferenced vertices.
/// Precondition: indices in range and coordinates finite (read_mesh guarantees both).
/// Throws Error(InvalidInput) naming `name` when nothing is left to sample. Thread-safe.
[[nodiscard]] RepairResult repair_mesh(const TriangleMesh& mesh, const std::string& name,
                                       const RepairOptions& options = {});

}  // namespace bluenoise
