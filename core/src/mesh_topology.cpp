// SPDX-License-Identifier: MIT
#include "bluenoise/mesh_topology.h"

#include <algorithm>

namespace bluenoise {

VertexAdjacency::VertexAdjacency(const TriangleMesh& mesh) {
  const std::size_t n = mesh.positions.size();
  triangle_offsets_.assign(n + 1, 0);
  for (const Triangle& t : mesh.triangles)
    for (Index v : t) ++triangle_offsets_[v + 1];
  for (std::size_t v = 0; v < n; ++v) triangle_offsets_[v + 1] += triangle_offsets_[v];

  triangles_.resize(triangle_offsets_[n]);
  opposite_.resize(triangle_offsets_[n]);
  std::vector<std::uint32_t> fill(triangle_offsets_.begin(), triangle_offsets_.end() - 1);
  for (std::size_t t = 0; t < mesh.triangles.size(); ++t) {
    const Triangle& tri = mesh.triangles[t];
    for (int i = 0; i < 3; ++i) {
      const Index v = tri[i];
      triangles_[fill[v]] = static_cast<Index>(t);
      opposite_[fill[v]] = {tri[(i + 1) % 3], tri[(i + 2) % 3]};
      ++fill[v];
    }
  }

  // Neighbours: the corners of the incident triangles, sorted and unique per vertex.
  vertex_offsets_.assign(n + 1, 0);
  neighbors_.reserve(triangle_offsets_[n] + n);
  std::vector<Index> ring;
  for (std::size_t v = 0; v < n; ++v) {
    ring.clear();
    for (std::uint32_t i = triangle_offsets_[v]; i < triangle_offsets_[v + 1]; ++i) {
      ring.push_back(opposite_[i][0]);
      ring.push_back(opposite_[i][1]);
    }
    std::sort(ring.begin(), ring.end());
    ring.erase(std::unique(ring.begin(), ring.end()), ring.end());
    neighbors_.insert(neighbors_.end(), ring.begin(), ring.end());
    vertex_offsets_[v + 1] = static_cast<std::uint32_t>(neighbors_.size());
  }
}

}  // namespace bluenoise
