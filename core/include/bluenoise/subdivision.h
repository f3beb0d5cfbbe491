// SPDX-License-Identifier: MIT
// Midpoint subdivision of the input (paper step 1, docs/design.md §2.2). New vertices are edge
// midpoints, so they lie exactly on the input's edges and faces: feature geometry is preserved.
#pragma once

#include <array>
#include <cstddef>
#include <vector>

#include "bluenoise/errors.h"
#include "bluenoise/mesh.h"

namespace bluenoise {

enum class SubdivisionMode {
  /// Split edges at their midpoints until every edge <= max_edge_length = h: longest first down
  /// to 2h, then, when that mesh was mostly made by the bisection (see from_bisection) and >= 83%
  /// of its edges are still longer than h, one uniform 1-to-4 split; else longest first down to h.
  Auto,
  Uniform,  ///< `levels` uniform 1-to-4 midpoint splits (levels = 1 is the paper)
};

struct SubdivisionOptions {
  SubdivisionMode mode = SubdivisionMode::Auto;
  int levels = 1;                         ///< Uniform only, >= 0
  double max_edge_length = 0.0;           ///< Auto only, > 0 (h_sub, mesh units)
  std::size_t max_vertices = 40'000'000;  ///< refuse to build a larger M_sub (Error Usage)
  CancelFlag cancel{};                    ///< polled every few thousand splits
  /// Auto: the input is itself the from_bisection result of an Auto subdivision (the vote mesh
  /// refined into M_sub), so its triangles already have the bisection's shapes.
  bool source_from_bisection = false;
};

struct SubdividedMesh {
  TriangleMesh mesh;  ///< M_sub; its first vertices are the input's, in the same order
  /// For each new vertex (index input_vertices + i): the edge (a, b) whose midpoint it is.
  std::vector<std::array<Index, 2>> parents;
  std::size_t input_vertices = 0;
  double longest_edge = 0.0;  ///< the longest edge of M_sub
  int levels = 0;             ///< uniform levels applied (0 for Auto)
  /// Auto: at least 3/4 of the vertices were made by splitting (or the source was such a mesh).
  /// A uniform split of such a mesh makes about as many vertices as more bisection would; of a
  /// raw near-equilateral input it makes ~1/3 fewer (the bisection then also splits the cross
  /// edges, 0.87 of an edge long), a coarser M_sub than the bisection's.
  bool from_bisection = false;
};

/// Builds M_sub. Preconditions: `mesh` is edge-manifold (after repair_mesh()).
/// Throws Error(Usage) when the result would exceed max_vertices. Thread-safe.
[[nodiscard]] SubdividedMesh subdivide_midpoint(const TriangleMesh& mesh,
                                                const SubdivisionOptions& options);

}  // namespace bluenoise
