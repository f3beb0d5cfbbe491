// SPDX-License-Identifier: MIT
#include "bluenoise/mesh_topology.h"

#include <oneapi/tbb/blocked_range.h>
#include <oneapi/tbb/enumerable_thread_specific.h>
#include <oneapi/tbb/parallel_for.h>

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

  // Neighbours: the corners of the incident triangles, sorted and unique per vertex. Two
  // parallel passes over the rings (count, then fill) so the array is allocated once, exactly.
  vertex_offsets_.assign(n + 1, 0);
  auto ring_of = [&](std::size_t v, std::vector<Index>& ring) {
    ring.clear();
    for (std::uint32_t i = triangle_offsets_[v]; i < triangle_offsets_[v + 1]; ++i) {
      ring.push_back(opposite_[i][0]);
      ring.push_back(opposite_[i][1]);
    }
    std::sort(ring.begin(), ring.end());
    ring.erase(std::unique(ring.begin(), ring.end()), ring.end());
  };
  tbb::enumerable_thread_specific<std::vector<Index>> rings;
  const tbb::blocked_range<std::size_t> all(0, n, 8192);
  tbb::parallel_for(all, [&](const auto& r) {
    std::vector<Index>& ring = rings.local();
    for (std::size_t v = r.begin(); v != r.end(); ++v) {
      ring_of(v, ring);
      vertex_offsets_[v + 1] = static_cast<std::uint32_t>(ring.size());
    }
  });
  for (std::size_t v = 0; v < n; ++v) vertex_offsets_[v + 1] += vertex_offsets_[v];
  neighbors_.resize(vertex_offsets_[n]);
  tbb::parallel_for(all, [&](const auto& r) {
    std::vector<Index>& ring = rings.local();
    for (std::size_t v = r.begin(); v != r.end(); ++v) {
      ring_of(v, ring);
      std::copy(ring.begin(), ring.end(), neighbors_.begin() + vertex_offsets_[v]);
    }
  });
}

}  // namespace bluenoise
