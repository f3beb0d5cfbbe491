// SPDX-License-Identifier: MIT
// The bilateral normal filter of the scale-aware classifier (classification_internal.h).
#include <oneapi/tbb/blocked_range.h>
#include <oneapi/tbb/enumerable_thread_specific.h>
#include <oneapi/tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <numbers>

#include "classification_internal.h"

namespace bluenoise::detail {

/// The faces are renumbered in Z order (cells of size `cell`) and their neighbour lists built
/// once, so each iteration streams through memory; the sums run in the same order as over the
/// mesh's own numbering, so the result does not depend on it.
void denoise_normals(const TriangleMesh& mesh, const VertexAdjacency& adjacency, FaceData& faces,
                     int iterations, double angle_deg, double cell, const CancelFlag& cancel) {
  if (iterations <= 0) return;
  const double scale = 1.0 - std::cos(angle_deg * std::numbers::pi / 180.0);
  const std::size_t nf = faces.normals.size();
  const std::vector<Index> order = z_order(faces.centroids, cell);
  std::vector<Index> rank(nf);
  for (std::size_t i = 0; i < nf; ++i) rank[order[i]] = static_cast<Index>(i);
  // The faces sharing a vertex with face order[i], each once (first meeting, corner by corner),
  // in rank numbering: CSR. A per-thread stamp per face marks the ones already listed.
  struct Seen {
    std::vector<std::uint32_t> stamp;
    std::uint32_t current = 0;
  };
  tbb::enumerable_thread_specific<Seen> seen_local;
  auto for_each_neighbour = [&](Index f, Seen& seen, auto&& visit) {
    if (seen.stamp.empty()) seen.stamp.assign(nf, 0);
    if (++seen.current == 0) {  // wrapped: reset
      std::fill(seen.stamp.begin(), seen.stamp.end(), 0);
      seen.current = 1;
    }
    for (Index corner : mesh.triangles[f])
      for (Index g : adjacency.triangles(corner))
        if (seen.stamp[g] != seen.current) {
          seen.stamp[g] = seen.current;
          visit(rank[g]);
        }
  };
  // One pass: face i's list starts where the sum of its corners' valences (each neighbour
  // counted at least once, so never fewer) would put it, and `size` says how long it is.
  std::vector<std::size_t> start(nf + 1, 0);
  for (std::size_t i = 0; i < nf; ++i) {
    std::size_t bound = 0;
    for (Index corner : mesh.triangles[order[i]]) bound += adjacency.triangles(corner).size();
    start[i + 1] = start[i] + bound;
  }
  std::vector<Index> ring(start[nf]);
  std::vector<std::uint32_t> size(nf, 0);
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, nf, 4096), [&](const auto& r) {
    Seen& seen = seen_local.local();
    for (std::size_t i = r.begin(); i != r.end(); ++i) {
      std::size_t k = start[i];
      for_each_neighbour(order[i], seen, [&](Index g) { ring[k++] = g; });
      size[i] = static_cast<std::uint32_t>(k - start[i]);
    }
  });
  seen_local.clear();
  std::vector<Vec3> normals(nf), next(nf);
  std::vector<double> areas(nf);
  for (std::size_t i = 0; i < nf; ++i) {
    normals[i] = faces.normals[order[i]];
    areas[i] = faces.areas[order[i]];
  }
  for (int it = 0; it < iterations; ++it) {
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, nf, 2048), [&](const auto& r) {
      cancel.check();
      for (std::size_t i = r.begin(); i != r.end(); ++i) {
        const Vec3& n = normals[i];
        Vec3 sum = Vec3::Zero();
        for (std::size_t k = start[i]; k != start[i] + size[i]; ++k) {
          const Vec3& m = normals[ring[k]];
          sum += areas[ring[k]] * std::exp(-(1.0 - n.dot(m)) / scale) * m;
        }
        const double norm = sum.norm();
        next[i] = norm > 0.0 ? Vec3(sum / norm) : n;
      }
    });
    normals.swap(next);
  }
  for (std::size_t i = 0; i < nf; ++i) faces.normals[order[i]] = normals[i];
}

}  // namespace bluenoise::detail
