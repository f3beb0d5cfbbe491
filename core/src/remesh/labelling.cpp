// SPDX-License-Identifier: MIT
// The nearest-sample labels of M_sub's vertices: the feature graph (creases and boundaries),
// a 1D Voronoi diagram along it, then a 2D one on M_sub, both label-correcting Dijkstra sweeps.
#include <numeric>
#include <utility>

#include "remesh_internal.h"

namespace bluenoise::remesh {

namespace {

/// Dial's bucket queue for a label-correcting shortest-path sweep: vertices are filed by
/// floor(distance / width) and buckets are emptied in order; a vertex improved inside its own
/// bucket is expanded again, so the final distances are exact. O(1) per operation and far
/// kinder to the cache than a binary heap over the whole front.
class BucketQueue {
 public:
  explicit BucketQueue(double width) : inverse_width_(1.0 / width) {}
  void push(double distance, Index v) {
    const auto b = static_cast<std::size_t>(distance * inverse_width_);
    if (b >= buckets_.size()) buckets_.resize(b + 1);
    buckets_[b].push_back(v);
  }
  /// Next vertex, or false when empty.
  bool pop(Index& v) {
    while (cursor_ < buckets_.size() && buckets_[cursor_].empty()) ++cursor_;
    if (cursor_ == buckets_.size()) return false;
    v = buckets_[cursor_].back();
    buckets_[cursor_].pop_back();
    return true;
  }

 private:
  double inverse_width_;
  std::vector<std::vector<Index>> buckets_;
  std::size_t cursor_ = 0;
};

/// Shortest-path labelling from the vertices already given a distance in `dist` (and a label),
/// through the neighbours `next(u, visit)` lists; vertices with blocked[v] keep their values.
template <typename Neighbours>
void sweep(const std::vector<Vec3>& p, std::vector<double>& dist, std::vector<Index>& label,
           const std::vector<std::uint8_t>& blocked, double width, Neighbours&& next) {
  BucketQueue queue(width);
  std::vector<double> expanded(dist.size(), -1.0);
  for (std::size_t v = 0; v < dist.size(); ++v)
    if (dist[v] < kInf) queue.push(dist[v], static_cast<Index>(v));
  Index u = 0;
  while (queue.pop(u)) {
    if (expanded[u] == dist[u]) continue;
    expanded[u] = dist[u];
    const double d = dist[u];
    next(u, [&](Index w) {
      if (blocked[w]) return;
      const double nd = d + (p[w] - p[u]).norm();
      if (nd < dist[w]) {
        dist[w] = nd;
        label[w] = label[u];
        queue.push(nd, w);
      }
    });
  }
}

/// Mean edge length of M_sub (the bucket width of the sweeps is a fraction of it).
double mean_edge_length(const TriangleMesh& sub) {
  double sum = 0.0;
  for (const Triangle& t : sub.triangles)
    for (int i = 0; i < 3; ++i) sum += (sub.positions[t[i]] - sub.positions[t[(i + 1) % 3]]).norm();
  return sub.triangles.empty() ? 1.0 : sum / (3.0 * static_cast<double>(sub.triangles.size()));
}

}  // namespace

void FeatureGraph::index_edges(std::size_t n) {
  offsets.assign(n + 1, 0);
  for (const auto& [a, b] : edges) {
    ++offsets[a + 1];
    ++offsets[b + 1];
  }
  std::partial_sum(offsets.begin(), offsets.end(), offsets.begin());
  neighbors.resize(offsets[n]);
  std::vector<std::uint32_t> fill(offsets.begin(), offsets.end() - 1);
  for (const auto& [a, b] : edges) {
    neighbors[fill[a]++] = b;
    neighbors[fill[b]++] = a;
  }
}

FeatureGraph build_feature_graph(const TriangleMesh& sub, const VertexAdjacency& adjacency,
                                 const std::vector<std::uint8_t>& feature_vertex,
                                 double cos_feature_angle) {
  FeatureGraph graph;
  const std::size_t n = sub.positions.size();
  for (Index v = 0; v < n; ++v) {
    const auto tris = adjacency.triangles(v);
    for (Index w : adjacency.neighbors(v)) {
      if (w < v) continue;
      std::array<Index, 2> faces{};
      int count = 0;
      for (std::size_t i = 0; i < tris.size(); ++i)
        if (const auto [j, k] = opposite_edge(sub, v, tris[i]); j == w || k == w) {
          if (count < 2) faces[static_cast<std::size_t>(count)] = tris[i];
          ++count;
        }
      if (count == 1) graph.boundary.push_back({v, w});
      bool feature = count == 1;
      if (count == 2 && feature_vertex[v] && feature_vertex[w])
        feature =
            triangle_normal(sub, faces[0]).dot(triangle_normal(sub, faces[1])) <= cos_feature_angle;
      if (feature) graph.edges.push_back({v, w});
    }
  }
  graph.index_edges(n);
  return graph;
}

Index find_root(std::vector<Index>& parent, Index x) {
  while (parent[x] != x) x = parent[x] = parent[parent[x]];
  return x;
}

TopologyStats reference_topology(const TriangleMesh& sub, const VertexAdjacency& adjacency,
                                 const FeatureGraph& graph) {
  TopologyStats s;
  const std::size_t n = sub.positions.size();
  std::vector<Index> parent(n);
  std::iota(parent.begin(), parent.end(), Index{0});
  std::size_t half_edges = 0;
  for (Index v = 0; v < n; ++v) {
    if (!adjacency.triangles(v).empty()) ++s.vertices;
    half_edges += adjacency.neighbors(v).size();
  }
  s.edges = half_edges / 2;
  s.faces = sub.triangles.size();
  for (const Triangle& t : sub.triangles) {
    parent[find_root(parent, t[1])] = find_root(parent, t[0]);
    parent[find_root(parent, t[2])] = find_root(parent, t[0]);
  }
  for (Index v = 0; v < n; ++v)
    if (!adjacency.triangles(v).empty() && find_root(parent, v) == v) ++s.components;
  std::iota(parent.begin(), parent.end(), Index{0});
  std::vector<std::uint8_t> on_boundary(n, 0);
  for (const auto& [a, b] : graph.boundary) {
    on_boundary[a] = on_boundary[b] = 1;
    parent[find_root(parent, b)] = find_root(parent, a);
  }
  for (Index v = 0; v < n; ++v)
    if (on_boundary[v] && find_root(parent, v) == v) ++s.boundary_loops;
  s.euler_characteristic =
      static_cast<long>(s.vertices) - static_cast<long>(s.edges) + static_cast<long>(s.faces);
  s.genus = (2 * static_cast<long>(s.components) - static_cast<long>(s.boundary_loops) -
             s.euler_characteristic) /
            2;
  return s;
}

std::vector<Index> label_vertices(const TriangleMesh& sub, const VertexAdjacency& adjacency,
                                  const FeatureGraph& graph, const std::vector<Index>& samples,
                                  std::vector<double>* distance) {
  const std::size_t n = sub.positions.size();
  const double width = 0.5 * mean_edge_length(sub);
  std::vector<double> dist(n, kInf);
  std::vector<Index> label(n, kNoLabel);
  for (std::size_t i = 0; i < samples.size(); ++i) {
    const Index v = samples[i];
    if (graph.degree(v) == 0) continue;
    dist[v] = 0.0;
    label[v] = static_cast<Index>(i);
  }
  const std::vector<std::uint8_t> none(n, 0);
  sweep(sub.positions, dist, label, none, width, [&](Index u, auto&& visit) {
    for (std::uint32_t i = graph.offsets[u]; i < graph.offsets[u + 1]; ++i)
      visit(graph.neighbors[i]);
  });
  // 2D: the vertices labelled along the graph are sources at their 1D distance, and frozen.
  std::vector<std::uint8_t> frozen(n, 0);
  for (std::size_t v = 0; v < n; ++v) frozen[v] = label[v] != kNoLabel;
  for (std::size_t i = 0; i < samples.size(); ++i) {
    const Index v = samples[i];
    if (frozen[v]) continue;
    dist[v] = 0.0;
    label[v] = static_cast<Index>(i);
  }
  sweep(sub.positions, dist, label, frozen, width, [&](Index u, auto&& visit) {
    for (Index w : adjacency.neighbors(u)) visit(w);
  });
  if (distance != nullptr) *distance = std::move(dist);
  return label;
}

}  // namespace bluenoise::remesh
