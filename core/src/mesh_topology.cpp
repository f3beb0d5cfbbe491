// SPDX-License-Identifier: MIT
#include "bluenoise/mesh_topology.h"

#include <oneapi/tbb/blocked_range.h>
#include <oneapi/tbb/enumerable_thread_specific.h>
#include <oneapi/tbb/parallel_for.h>

#include <algorithm>
#include <atomic>
#include <tuple>
#include <utility>

namespace bluenoise {

VertexAdjacency::VertexAdjacency(const TriangleMesh& mesh) {
  const std::size_t n = mesh.positions.size(), nt = mesh.triangles.size();
  // Incident triangles in CSR form, in parallel: atomic counts, an atomic scatter, then each
  // vertex's list sorted by triangle, so the result is the sequential one (increasing
  // triangle numbers) whatever the thread count.
  std::vector<std::uint32_t> count(n, 0);
  const tbb::blocked_range<std::size_t> all_triangles(0, nt, 16384);
  tbb::parallel_for(all_triangles, [&](const auto& r) {
    for (std::size_t t = r.begin(); t != r.end(); ++t)
      for (Index v : mesh.triangles[t])
        std::atomic_ref<std::uint32_t>(count[v]).fetch_add(1, std::memory_order_relaxed);
  });
  triangle_offsets_.resize(n + 1);
  triangle_offsets_[0] = 0;
  for (std::size_t v = 0; v < n; ++v) triangle_offsets_[v + 1] = triangle_offsets_[v] + count[v];
  std::copy(triangle_offsets_.begin(), triangle_offsets_.end() - 1, count.begin());  // fill
  triangles_.resize(triangle_offsets_[n]);
  opposite_.resize(triangle_offsets_[n]);
  tbb::parallel_for(all_triangles, [&](const auto& r) {
    for (std::size_t t = r.begin(); t != r.end(); ++t) {
      const Triangle& tri = mesh.triangles[t];
      for (int i = 0; i < 3; ++i) {
        const std::uint32_t slot =
            std::atomic_ref<std::uint32_t>(count[tri[i]]).fetch_add(1, std::memory_order_relaxed);
        triangles_[slot] = static_cast<Index>(t);
        opposite_[slot] = {tri[(i + 1) % 3], tri[(i + 2) % 3]};
      }
    }
  });
  std::vector<std::uint32_t>().swap(count);
  const tbb::blocked_range<std::size_t> all(0, n, 8192);
  tbb::parallel_for(all, [&](const auto& r) {
    std::vector<std::pair<Index, std::array<Index, 2>>> list;
    for (std::size_t v = r.begin(); v != r.end(); ++v) {
      const std::uint32_t begin = triangle_offsets_[v], end = triangle_offsets_[v + 1];
      if (std::is_sorted(triangles_.begin() + begin, triangles_.begin() + end)) continue;
      list.clear();
      for (std::uint32_t i = begin; i < end; ++i) list.emplace_back(triangles_[i], opposite_[i]);
      std::sort(list.begin(), list.end(),
                [](const auto& a, const auto& b) { return a.first < b.first; });
      for (std::uint32_t i = begin; i < end; ++i)
        std::tie(triangles_[i], opposite_[i]) = list[i - begin];
    }
  });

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
