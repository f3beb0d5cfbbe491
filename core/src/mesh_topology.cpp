// SPDX-License-Identifier: MIT
#include "bluenoise/mesh_topology.h"

#include <oneapi/tbb/blocked_range.h>
#include <oneapi/tbb/enumerable_thread_specific.h>
#include <oneapi/tbb/parallel_for.h>

#include <algorithm>
#include <array>
#include <atomic>

namespace bluenoise {

namespace {

/// Incident triangles in CSR form, in parallel: atomic counts, an atomic scatter, then each
/// vertex's list sorted, so the result (increasing triangle numbers) does not depend on the
/// thread count.
void incident_triangles(const TriangleMesh& mesh, std::vector<std::uint32_t>& offsets,
                        std::vector<Index>& triangles) {
  const std::size_t n = mesh.positions.size(), nt = mesh.triangles.size();
  std::vector<std::uint32_t> count(n, 0);
  const tbb::blocked_range<std::size_t> all_triangles(0, nt, 16384);
  tbb::parallel_for(all_triangles, [&](const auto& r) {
    for (std::size_t t = r.begin(); t != r.end(); ++t)
      for (Index v : mesh.triangles[t])
        std::atomic_ref<std::uint32_t>(count[v]).fetch_add(1, std::memory_order_relaxed);
  });
  offsets.resize(n + 1);
  offsets[0] = 0;
  for (std::size_t v = 0; v < n; ++v) offsets[v + 1] = offsets[v] + count[v];
  std::copy(offsets.begin(), offsets.end() - 1, count.begin());  // fill
  triangles.resize(offsets[n]);
  tbb::parallel_for(all_triangles, [&](const auto& r) {
    for (std::size_t t = r.begin(); t != r.end(); ++t)
      for (Index v : mesh.triangles[t])
        triangles[std::atomic_ref<std::uint32_t>(count[v]).fetch_add(
            1, std::memory_order_relaxed)] = static_cast<Index>(t);
  });
  std::vector<std::uint32_t>().swap(count);
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n, 8192), [&](const auto& r) {
    for (std::size_t v = r.begin(); v != r.end(); ++v)
      std::sort(triangles.begin() + offsets[v], triangles.begin() + offsets[v + 1]);
  });
}

/// The one-ring of v from its incident triangles (CSR `offsets`, `triangles`): the corners of
/// those triangles other than v, sorted and unique.
struct Rings {
  const TriangleMesh& mesh;
  const std::vector<std::uint32_t>& offsets;
  const std::vector<Index>& triangles;

  void ring_of(std::size_t v, std::vector<Index>& ring) const {
    ring.clear();
    for (std::uint32_t i = offsets[v]; i < offsets[v + 1]; ++i) {
      const auto [j, k] = opposite_edge(mesh, static_cast<Index>(v), triangles[i]);
      ring.push_back(j);
      ring.push_back(k);
    }
    std::sort(ring.begin(), ring.end());
    ring.erase(std::unique(ring.begin(), ring.end()), ring.end());
  }

  /// The ring's size only: the distinct corners among the j's and k's of (v, j, k), counted by
  /// comparing them pairwise (a handful each) instead of sorting.
  [[nodiscard]] std::uint32_t ring_size(std::size_t v, std::vector<Index>& ring) const {
    constexpr std::uint32_t kPairwise = 16;
    const std::uint32_t first = offsets[v], degree = offsets[v + 1] - first;
    if (degree > kPairwise) {
      ring_of(v, ring);
      return static_cast<std::uint32_t>(ring.size());
    }
    std::array<Index, kPairwise> j{}, k{};
    for (std::uint32_t i = 0; i < degree; ++i) {
      const auto [a, b] = opposite_edge(mesh, static_cast<Index>(v), triangles[first + i]);
      j[i] = a;
      k[i] = b;
    }
    std::uint32_t size = 0;
    for (std::uint32_t i = 0; i < degree; ++i) {
      bool j_seen = false, k_seen = false;
      for (std::uint32_t m = 0; m < i; ++m) j_seen |= j[m] == j[i];
      for (std::uint32_t m = 0; m < degree; ++m) k_seen |= j[m] == k[i];
      for (std::uint32_t m = 0; m < i; ++m) k_seen |= k[m] == k[i];
      size += static_cast<std::uint32_t>(!j_seen) + static_cast<std::uint32_t>(!k_seen);
    }
    return size;
  }
};

}  // namespace

VertexAdjacency::VertexAdjacency(const TriangleMesh& mesh) {
  incident_triangles(mesh, triangle_offsets_, triangles_);
  // Neighbours: the rings in CSR form. Two parallel passes over the rings (count, then fill) so
  // the array is allocated once, exactly.
  const std::size_t n = mesh.positions.size();
  const Rings rings{mesh, triangle_offsets_, triangles_};
  vertex_offsets_.assign(n + 1, 0);
  const tbb::blocked_range<std::size_t> all(0, n, 8192);
  tbb::enumerable_thread_specific<std::vector<Index>> scratch;
  tbb::parallel_for(all, [&](const auto& r) {
    std::vector<Index>& ring = scratch.local();
    for (std::size_t v = r.begin(); v != r.end(); ++v)
      vertex_offsets_[v + 1] = rings.ring_size(v, ring);
  });
  for (std::size_t v = 0; v < n; ++v) vertex_offsets_[v + 1] += vertex_offsets_[v];
  neighbors_.resize(vertex_offsets_[n]);
  tbb::parallel_for(all, [&](const auto& r) {
    std::vector<Index>& ring = scratch.local();
    for (std::size_t v = r.begin(); v != r.end(); ++v) {
      rings.ring_of(v, ring);
      std::copy(ring.begin(), ring.end(), neighbors_.begin() + vertex_offsets_[v]);
    }
  });
}

}  // namespace bluenoise
