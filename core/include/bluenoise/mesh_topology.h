// SPDX-License-Identifier: MIT
// Compressed (CSR) vertex adjacency of a triangle mesh, shared by classification and geodesics.
#pragma once

#include <array>
#include <cstdint>
#include <span>
#include <vector>

#include "bluenoise/mesh.h"

namespace bluenoise {

/// Per-vertex neighbour vertices and incident triangles (in increasing triangle order).
/// Immutable after construction. The edge opposite a vertex in one of its triangles is
/// opposite_edge() below, read from the mesh rather than stored (it would be 8 B per incidence,
/// ~48 B per M_sub vertex, at the classification's memory peak).
class VertexAdjacency {
 public:
  explicit VertexAdjacency(const TriangleMesh& mesh);

  [[nodiscard]] std::size_t vertex_count() const { return vertex_offsets_.size() - 1; }
  [[nodiscard]] std::span<const Index> neighbors(Index v) const {
    return {neighbors_.data() + vertex_offsets_[v], neighbors_.data() + vertex_offsets_[v + 1]};
  }
  [[nodiscard]] std::span<const Index> triangles(Index v) const {
    return {triangles_.data() + triangle_offsets_[v], triangles_.data() + triangle_offsets_[v + 1]};
  }

 private:
  std::vector<std::uint32_t> vertex_offsets_;
  std::vector<Index> neighbors_;
  std::vector<std::uint32_t> triangle_offsets_;
  std::vector<Index> triangles_;
};

/// The edge (j, k) opposite v in triangle t = (v, j, k), counter-clockwise (t must hold v).
[[nodiscard]] inline std::array<Index, 2> opposite_edge(const TriangleMesh& mesh, Index v,
                                                        Index t) {
  const Triangle& tri = mesh.triangles[t];
  const int i = tri[0] == v ? 0 : tri[1] == v ? 1 : 2;
  return {tri[(i + 1) % 3], tri[(i + 2) % 3]};
}

}  // namespace bluenoise
