// SPDX-License-Identifier: MIT
// Quality mode: feature samples moved onto the crease line of M_sub before labelling.
#include "remesh_internal.h"

namespace bluenoise::remesh {

std::size_t snap_to_feature_graph(const TriangleMesh& sub, const VertexAdjacency& adjacency,
                                  const FeatureGraph& graph,
                                  const std::vector<std::uint8_t>& feature_vertex, int rings,
                                  std::vector<Index>& samples,
                                  std::vector<std::uint8_t>& is_sample) {
  const auto& p = sub.positions;
  std::size_t moved = 0;
  std::vector<Index> ring, next, seen;
  std::vector<std::uint8_t> visited(p.size(), 0);
  for (Index& s : samples) {
    if (!feature_vertex[s] || graph.degree(s) > 0) continue;
    // Breadth-first over `rings` rings of M_sub: the nearest (chord) feature-graph vertex that
    // is not already a sample; ties go to the smaller index (deterministic).
    Index best = kNoLabel;
    double best_d2 = kInf;
    ring.assign(1, s);
    seen.assign(1, s);
    visited[s] = 1;
    for (int r = 0; r < rings && !ring.empty(); ++r) {
      next.clear();
      for (Index v : ring)
        for (Index t : adjacency.triangles(v))
          for (Index w : sub.triangles[t]) {
            if (visited[w]) continue;
            visited[w] = 1;
            seen.push_back(w);
            next.push_back(w);
            if (graph.degree(w) == 0 || is_sample[w]) continue;
            const double d2 = (p[w] - p[s]).squaredNorm();
            if (d2 < best_d2 || (d2 == best_d2 && w < best)) {
              best_d2 = d2;
              best = w;
            }
          }
      ring.swap(next);
    }
    for (Index v : seen) visited[v] = 0;
    if (best == kNoLabel) continue;
    is_sample[s] = 0;
    is_sample[best] = 1;
    s = best;
    ++moved;
  }
  return moved;
}

}  // namespace bluenoise::remesh
