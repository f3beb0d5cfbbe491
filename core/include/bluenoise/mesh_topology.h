// SPDX-License-Identifier: MIT
// Compressed (CSR) vertex adjacency of a triangle mesh, shared by classification and geodesics.
#pragma once

#include <array>
#include <cstdint>
#include <span>
#include <vector>

#include "bluenoise/mesh.h"

namespace bluenoise {

/// Per-vertex neighbour vertices, incident triangles and, for each incident triangle (v, j, k)
/// in counter-clockwise order, its opposite edge (j, k). Immutable after construction.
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
  /// Opposite edges (j, k) of the triangles around v, parallel to triangles(v).
  [[nodiscard]] std::span<const std::array<Index, 2>> opposite_edges(Index v) const {
    return {opposite_.data() + triangle_offsets_[v], opposite_.data() + triangle_offsets_[v + 1]};
  }

 private:
  std::vector<std::uint32_t> vertex_offsets_;
  std::vector<Index> neighbors_;
  std::vector<std::uint32_t> triangle_offsets_;
  std::vector<Index> triangles_;
  std::vector<std::array<Index, 2>> opposite_;
};

}  // namespace bluenoise
