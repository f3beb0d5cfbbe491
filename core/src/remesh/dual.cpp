// SPDX-License-Identifier: MIT
// The dual triangles of the labelled M_sub, and the face lists the repairs work on.
#include <algorithm>

#include "bluenoise/errors.h"
#include "remesh_internal.h"

namespace bluenoise::remesh {

Triangle canonical(Triangle t) {
  while (t[0] > t[1] || t[0] > t[2]) t = {t[1], t[2], t[0]};
  return t;
}

Dual build_dual(const TriangleMesh& sub, const std::vector<Index>& label,
                const FeatureGraph& graph) {
  Dual dual;
  for (const Triangle& t : sub.triangles) {
    const Index a = label[t[0]], b = label[t[1]], c = label[t[2]];
    if (a != b && b != c && a != c) dual.triangles.push_back(canonical({a, b, c}));
  }
  std::sort(dual.triangles.begin(), dual.triangles.end());
  const auto last = std::unique(dual.triangles.begin(), dual.triangles.end());
  dual.merged = static_cast<std::size_t>(dual.triangles.end() - last);
  dual.triangles.erase(last, dual.triangles.end());
  for (const auto& [u, w] : graph.edges)
    if (label[u] != label[w]) dual.feature_edges.insert(edge_key(label[u], label[w]));
  return dual;
}

FeatureGraph without_orphan_features(const TriangleMesh& sub, const VertexAdjacency& adjacency,
                                     const FeatureGraph& graph, const std::vector<Index>& label,
                                     const Dual& dual, std::size_t samples) {
  std::vector<std::uint8_t> referenced(samples, 0);
  for (const Triangle& t : dual.triangles)
    for (Index v : t) referenced[v] = 1;
  if (std::find(referenced.begin(), referenced.end(), 0) == referenced.end()) return graph;
  const std::size_t n = sub.positions.size();
  std::vector<std::uint8_t> cut(n, 0);
  for (Index v = 0; v < n; ++v)
    if (!referenced[label[v]]) {
      cut[v] = 1;
      for (Index w : adjacency.neighbors(v)) cut[w] = 1;
    }
  FeatureGraph kept;
  kept.boundary = graph.boundary;
  for (const auto& e : graph.edges)
    if (!cut[e[0]] && !cut[e[1]]) kept.edges.push_back(e);
  kept.index_edges(n);
  return kept;
}

std::vector<std::vector<std::uint32_t>> vertex_faces(const std::vector<Triangle>& tris,
                                                     std::size_t n) {
  std::vector<std::vector<std::uint32_t>> faces(n);
  for (std::size_t f = 0; f < tris.size(); ++f)
    for (Index v : tris[f]) faces[v].push_back(static_cast<std::uint32_t>(f));
  return faces;
}

Triangle starting_at(Triangle t, Index v) {
  for (int i = 0; i < 3; ++i, t = {t[1], t[2], t[0]})
    if (t[0] == v) return t;
  throw Error(ErrorCode::Internal, "triangulation: a triangle lost one of its vertices");
}

}  // namespace bluenoise::remesh
