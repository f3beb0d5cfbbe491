// SPDX-License-Identifier: MIT
#include "bluenoise/triangulation.h"

#include <oneapi/tbb/blocked_range.h>
#include <oneapi/tbb/parallel_for.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <numbers>
#include <numeric>
#include <string>
#include <unordered_map>
#include <unordered_set>
#include <utility>

#include "bluenoise/subdivision.h"
#include "triangle_tree.h"

namespace bluenoise {
namespace {

using detail::TriangleTree;

constexpr Index kNoLabel = std::numeric_limits<Index>::max();
constexpr double kInf = std::numeric_limits<double>::infinity();

std::uint64_t edge_key(Index a, Index b) {
  return (std::uint64_t{std::min(a, b)} << 32) | std::max(a, b);
}
std::uint64_t directed_key(Index a, Index b) { return (std::uint64_t{a} << 32) | b; }

// ---------------------------------------------------------------------------------------------
// Triangle geometry

double corner_angle(const Vec3& at, const Vec3& p, const Vec3& q) {
  const Vec3 u = p - at, v = q - at;
  return std::atan2(u.cross(v).norm(), u.dot(v));
}

double triangle_quality(const Vec3& a, const Vec3& b, const Vec3& c) {
  const double la = (b - c).norm(), lb = (c - a).norm(), lc = (a - b).norm();
  const double h = std::max({la, lb, lc});
  const double p = 0.5 * (la + lb + lc);
  if (!(h > 0.0)) return 0.0;
  const double s = 0.5 * (b - a).cross(c - a).norm();
  return 2.0 * std::sqrt(3.0) * s / (p * h);
}

double smallest_angle(const Vec3& a, const Vec3& b, const Vec3& c) {
  return std::min({corner_angle(a, b, c), corner_angle(b, c, a), corner_angle(c, a, b)});
}

Vec3 unit_normal(const Vec3& a, const Vec3& b, const Vec3& c) {
  const Vec3 n = (b - a).cross(c - a);
  const double len = n.norm();
  return len > 0.0 ? Vec3(n / len) : Vec3::Zero();
}

// ---------------------------------------------------------------------------------------------
// Labelling: 1D Voronoi along the feature graph, then 2D Voronoi on M_sub

struct FeatureGraph {
  std::vector<std::array<Index, 2>> edges;
  std::vector<std::array<Index, 2>> boundary;  // the boundary edges (also in `edges`)
  std::vector<std::uint32_t> offsets;          // CSR over vertices
  std::vector<Index> neighbors;
  [[nodiscard]] std::size_t degree(Index v) const { return offsets[v + 1] - offsets[v]; }
};

/// Boundary edges, and edges between two feature-class vertices with a dihedral angle of at
/// least the feature angle.
FeatureGraph build_feature_graph(const TriangleMesh& sub, const VertexAdjacency& adjacency,
                                 const std::vector<std::uint8_t>& feature_vertex,
                                 double cos_feature_angle) {
  FeatureGraph graph;
  const std::size_t n = sub.positions.size();
  for (Index v = 0; v < n; ++v) {
    const auto tris = adjacency.triangles(v);
    const auto opposite = adjacency.opposite_edges(v);
    for (Index w : adjacency.neighbors(v)) {
      if (w < v) continue;
      std::array<Index, 2> faces{};
      int count = 0;
      for (std::size_t i = 0; i < tris.size(); ++i)
        if (opposite[i][0] == w || opposite[i][1] == w) {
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
  graph.offsets.assign(n + 1, 0);
  for (const auto& [a, b] : graph.edges) {
    ++graph.offsets[a + 1];
    ++graph.offsets[b + 1];
  }
  std::partial_sum(graph.offsets.begin(), graph.offsets.end(), graph.offsets.begin());
  graph.neighbors.resize(graph.offsets[n]);
  std::vector<std::uint32_t> fill(graph.offsets.begin(), graph.offsets.end() - 1);
  for (const auto& [a, b] : graph.edges) {
    graph.neighbors[fill[a]++] = b;
    graph.neighbors[fill[b]++] = a;
  }
  return graph;
}

/// Smallest index of x's set (path halving).
Index find_root(std::vector<Index>& parent, Index x) {
  while (parent[x] != x) x = parent[x] = parent[parent[x]];
  return x;
}

/// topology_stats() of M_sub, from its adjacency in linear time (M_sub is edge- and
/// vertex-manifold, so a boundary loop is a connected component of the boundary edges).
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

/// Nearest-sample label of every vertex (kNoLabel where no sample is reachable). Feature-graph
/// vertices are labelled along the graph first and keep that label.
std::vector<Index> label_vertices(const TriangleMesh& sub, const VertexAdjacency& adjacency,
                                  const FeatureGraph& graph, const std::vector<Index>& samples,
                                  std::vector<double>* distance = nullptr) {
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

// ---------------------------------------------------------------------------------------------
// Dual triangles and local repairs

/// Rotates an oriented triangle so its smallest index comes first (keeps the orientation).
Triangle canonical(Triangle t) {
  while (t[0] > t[1] || t[0] > t[2]) t = {t[1], t[2], t[0]};
  return t;
}

struct Dual {
  std::vector<Triangle> triangles;
  std::unordered_set<std::uint64_t> feature_edges;  // undirected label pairs across features
  std::size_t merged = 0;
};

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

/// Faces around each vertex.
std::vector<std::vector<std::uint32_t>> vertex_faces(const std::vector<Triangle>& tris,
                                                     std::size_t n) {
  std::vector<std::vector<std::uint32_t>> faces(n);
  for (std::size_t f = 0; f < tris.size(); ++f)
    for (Index v : tris[f]) faces[v].push_back(static_cast<std::uint32_t>(f));
  return faces;
}

/// Rotates t so that v comes first; t must contain v (checked: a logic error, never a hang).
Triangle starting_at(Triangle t, Index v) {
  for (int i = 0; i < 3; ++i, t = {t[1], t[2], t[0]})
    if (t[0] == v) return t;
  throw Error(ErrorCode::Internal, "triangulation: a triangle lost one of its vertices");
}

/// A sample c whose cell touches only a and b gives the flap (c, a, b) + (c, b, a) over the edge
/// (a, b), which also carries (a, b, x) and (b, a, y). Inserts c into that edge:
/// (a, c, x), (c, b, x), (b, c, y), (c, a, y). Returns the number of flaps resolved.
std::size_t split_flaps(std::vector<Triangle>& tris, std::size_t n) {
  std::size_t splits = 0;
  for (int round = 0; round < 4; ++round) {
    const auto faces = vertex_faces(tris, n);
    std::vector<std::uint8_t> dead(tris.size(), 0);
    std::vector<Triangle> added;
    std::size_t before = splits;
    for (Index c = 0; c < n; ++c) {
      if (faces[c].size() != 2) continue;
      const auto f1 = faces[c][0], f2 = faces[c][1];
      if (dead[f1] || dead[f2]) continue;
      const Triangle t1 = starting_at(tris[f1], c), t2 = starting_at(tris[f2], c);
      const Index a = t1[1], b = t1[2];
      if (t2[1] != b || t2[2] != a) continue;
      std::uint32_t fx = 0, fy = 0;
      int nx = 0, ny = 0;
      for (std::uint32_t f : faces[a]) {
        if (f == f1 || f == f2 || dead[f]) continue;
        const Triangle t = starting_at(tris[f], a);
        if (t[1] == b) fx = f, ++nx;
        if (t[2] == b) fy = f, ++ny;
      }
      if (nx != 1 || ny != 1) continue;
      const Index x = starting_at(tris[fx], a)[2];
      const Index y = starting_at(tris[fy], b)[2];
      if (x == c || y == c || x == y) continue;
      for (auto f : {f1, f2, fx, fy}) dead[f] = 1;
      added.push_back(canonical({a, c, x}));
      added.push_back(canonical({c, b, x}));
      added.push_back(canonical({b, c, y}));
      added.push_back(canonical({c, a, y}));
      ++splits;
    }
    if (splits == before) break;
    std::vector<Triangle> kept;
    for (std::size_t f = 0; f < tris.size(); ++f)
      if (!dead[f]) kept.push_back(tris[f]);
    kept.insert(kept.end(), added.begin(), added.end());
    tris = std::move(kept);
  }
  return splits;
}

/// Three cells that meet at two Voronoi vertices of opposite orientation and nowhere else give
/// the "pillow" (a, b, c) + (a, c, b), glued to nothing along its edges and pinching a, b and c.
/// Removes such pairs (a corner left with no triangle is an orphan for insert_orphans()).
/// Returns the number removed.
std::size_t remove_pillows(std::vector<Triangle>& tris) {
  std::vector<std::pair<Triangle, std::uint32_t>> sorted;
  sorted.reserve(tris.size());
  for (std::size_t f = 0; f < tris.size(); ++f) {
    Triangle t = tris[f];
    std::sort(t.begin(), t.end());
    sorted.emplace_back(t, static_cast<std::uint32_t>(f));
  }
  std::sort(sorted.begin(), sorted.end());
  std::unordered_map<std::uint64_t, std::uint32_t> edge_use;
  for (const Triangle& t : tris)
    for (int i = 0; i < 3; ++i) ++edge_use[edge_key(t[i], t[(i + 1) % 3])];
  std::vector<std::uint8_t> dead(tris.size(), 0);
  std::size_t removed = 0;
  for (std::size_t i = 0; i + 1 < sorted.size(); ++i) {
    const Triangle& t = sorted[i].first;
    if (sorted[i + 1].first != t || (i + 2 < sorted.size() && sorted[i + 2].first == t)) continue;
    if (i > 0 && sorted[i - 1].first == t) continue;
    const Triangle& t1 = tris[sorted[i].second];
    if (canonical(t1) == canonical(tris[sorted[i + 1].second])) continue;  // same orientation
    bool isolated = true;
    for (int k = 0; k < 3; ++k)
      isolated = isolated && edge_use[edge_key(t1[k], t1[(k + 1) % 3])] == 2;
    if (!isolated) continue;
    dead[sorted[i].second] = dead[sorted[i + 1].second] = 1;
    ++removed;
  }
  if (removed > 0) {
    std::vector<Triangle> kept;
    for (std::size_t f = 0; f < tris.size(); ++f)
      if (!dead[f]) kept.push_back(tris[f]);
    tris = std::move(kept);
  }
  return removed;
}

/// Cells a and b that touch in two separate places give the edge (a, b) four triangles, two in
/// each direction. One of the two pairs (a, b, x) + (b, a, y) is flipped to (y, b, x) +
/// (x, a, y), the pairing chosen for the best smallest angle without a fold; the other pair
/// keeps the edge. Returns the number of edges resolved.
std::size_t unzip_doubled_edges(std::vector<Triangle>& tris, const std::vector<Vec3>& p) {
  std::unordered_map<std::uint64_t, std::vector<std::uint32_t>> use;
  for (std::size_t f = 0; f < tris.size(); ++f)
    for (int i = 0; i < 3; ++i)
      use[edge_key(tris[f][i], tris[f][(i + 1) % 3])].push_back(static_cast<std::uint32_t>(f));
  std::vector<std::uint64_t> doubled;
  for (const auto& [key, faces] : use)
    if (faces.size() == 4) doubled.push_back(key);
  std::sort(doubled.begin(), doubled.end());
  std::vector<std::uint8_t> touched(tris.size(), 0);
  std::size_t resolved = 0;
  for (std::uint64_t key : doubled) {
    const auto a = static_cast<Index>(key >> 32), b = static_cast<Index>(key & 0xffffffffu);
    // A face changed by an earlier unzip may no longer hold this edge (`use` is not updated).
    const std::vector<std::uint32_t>& faces = use[key];
    if (std::any_of(faces.begin(), faces.end(), [&](std::uint32_t f) { return touched[f]; }))
      continue;
    std::vector<std::uint32_t> ab, ba;  // faces running a -> b, and b -> a
    for (std::uint32_t f : faces) (starting_at(tris[f], a)[1] == b ? ab : ba).push_back(f);
    if (ab.size() != 2 || ba.size() != 2) continue;
    double best = -1.0;
    std::array<std::uint32_t, 2> choice{};
    for (std::uint32_t f1 : ab)
      for (std::uint32_t f2 : ba) {
        const Index x = starting_at(tris[f1], a)[2], y = starting_at(tris[f2], b)[2];
        if (x == y || use.count(edge_key(x, y)) != 0) continue;
        const Vec3 n1 = unit_normal(p[y], p[b], p[x]), n2 = unit_normal(p[x], p[a], p[y]);
        const Vec3 old = unit_normal(p[a], p[b], p[x]) + unit_normal(p[b], p[a], p[y]);
        if (!(n1.dot(n2) > 0.0) || !(n1.dot(old) > 0.0) || !(n2.dot(old) > 0.0)) continue;
        const double angle =
            std::min(smallest_angle(p[y], p[b], p[x]), smallest_angle(p[x], p[a], p[y]));
        if (angle > best) {
          best = angle;
          choice = {f1, f2};
        }
      }
    if (best < 0.0) continue;
    const Index x = starting_at(tris[choice[0]], a)[2], y = starting_at(tris[choice[1]], b)[2];
    tris[choice[0]] = {y, b, x};
    tris[choice[1]] = {x, a, y};
    for (std::uint32_t f : use[key]) touched[f] = 1;
    use[edge_key(x, y)] = {choice[0], choice[1]};
    ++resolved;
  }
  return resolved;
}

/// An orphan on the boundary (between two boundary samples whose cells do not meet near it)
/// goes into the nearest boundary edge (u, w) of a triangle around a neighbouring cell:
/// (u, w, x) -> (u, s, x) + (s, w, x). Returns whether it found one.
bool split_boundary_edge(std::vector<Triangle>& tris, const std::vector<Vec3>& p, Index s,
                         const std::vector<Index>& cells,
                         const std::vector<std::vector<std::uint32_t>>& faces) {
  std::unordered_map<std::uint64_t, int> use;
  for (Index cell : cells)
    for (std::uint32_t f : faces[cell])
      for (Index v : tris[f])
        for (std::uint32_t g : faces[v])
          for (int i = 0; i < 3; ++i) use[directed_key(tris[g][i], tris[g][(i + 1) % 3])] = 1;
  double best = kInf;
  std::uint32_t best_face = 0;
  int best_side = -1;
  for (Index cell : cells)
    for (std::uint32_t f : faces[cell])
      for (int i = 0; i < 3; ++i) {
        const Index u = tris[f][i], w = tris[f][(i + 1) % 3];
        if (use.count(directed_key(w, u)) != 0) continue;  // interior edge
        const Vec3 e = p[w] - p[u];
        const double t = (p[s] - p[u]).dot(e) / e.squaredNorm();
        if (!(t > 0.05 && t < 0.95)) continue;
        const double d = (p[u] + t * e - p[s]).norm();
        if (d < best) {
          best = d;
          best_face = f;
          best_side = i;
        }
      }
  if (best_side < 0) return false;
  const Triangle t = tris[best_face];
  const Index u = t[static_cast<std::size_t>(best_side)];
  const Index w = t[static_cast<std::size_t>((best_side + 1) % 3)];
  const Index x = t[static_cast<std::size_t>((best_side + 2) % 3)];
  tris[best_face] = {u, s, x};
  tris.push_back({s, w, x});
  return true;
}

/// Samples in no triangle (a cell touching fewer than three others, or a pillow corner) are
/// inserted into the triangle around a neighbouring cell's sample that contains their
/// projection best (a 1-to-3 split). Returns the number inserted; the rest stay orphans.
std::size_t insert_orphans(std::vector<Triangle>& tris, const std::vector<Vec3>& p,
                           const TriangleMesh& sub, const std::vector<Index>& label) {
  const std::size_t n = p.size();
  std::vector<std::uint8_t> referenced(n, 0);
  for (const Triangle& t : tris)
    for (Index v : t) referenced[v] = 1;
  std::unordered_map<Index, std::vector<Index>> neighbours;  // orphan -> adjacent cells
  for (Index v = 0; v < n; ++v)
    if (!referenced[v]) neighbours[v];
  if (neighbours.empty()) return 0;
  for (const Triangle& t : sub.triangles)
    for (int i = 0; i < 3; ++i) {
      const auto it = neighbours.find(label[t[i]]);
      if (it == neighbours.end()) continue;
      for (int k = 1; k < 3; ++k)
        if (label[t[(i + k) % 3]] != label[t[i]]) it->second.push_back(label[t[(i + k) % 3]]);
    }
  std::vector<Index> orphans;
  for (auto& [v, cells] : neighbours) {
    std::sort(cells.begin(), cells.end());
    cells.erase(std::unique(cells.begin(), cells.end()), cells.end());
    orphans.push_back(v);
  }
  std::sort(orphans.begin(), orphans.end());
  std::size_t inserted = 0;
  for (Index s : orphans) {
    const auto faces = vertex_faces(tris, n);
    double best = 0.0;
    std::size_t best_face = tris.size();
    for (Index cell : neighbours[s])
      for (std::uint32_t f : faces[cell]) {
        const Triangle& t = tris[f];
        const Vec3 e1 = p[t[1]] - p[t[0]], e2 = p[t[2]] - p[t[0]], q = p[s] - p[t[0]];
        const double d11 = e1.dot(e1), d12 = e1.dot(e2), d22 = e2.dot(e2);
        const double det = d11 * d22 - d12 * d12;
        if (!(det > 0.0)) continue;
        const double b1 = (d22 * q.dot(e1) - d12 * q.dot(e2)) / det;
        const double b2 = (d11 * q.dot(e2) - d12 * q.dot(e1)) / det;
        const double score = std::min({1.0 - b1 - b2, b1, b2});
        if (score > best) {
          best = score;
          best_face = f;
        }
      }
    if (best_face == tris.size()) {
      inserted += split_boundary_edge(tris, p, s, neighbours[s], faces) ? 1 : 0;
      continue;
    }
    const Triangle t = tris[best_face];
    tris[best_face] = {t[0], t[1], s};
    tris.push_back({t[1], t[2], s});
    tris.push_back({t[2], t[0], s});
    ++inserted;
  }
  return inserted;
}

// ---------------------------------------------------------------------------------------------
// Checks (shared by the verification and measure_remesh)

struct Defects {
  std::size_t unreferenced = 0;
  std::size_t degenerate = 0;
  std::size_t duplicate = 0;
  std::size_t inconsistent_edges = 0;  // an edge run the same way by two faces
  std::size_t nonmanifold_vertices = 0;
};

/// Counts the defects of `mesh`; with `at`, also marks the vertices at a local defect (in no
/// triangle, on an edge run twice the same way, or with faces that are not one fan).
Defects find_defects(const TriangleMesh& mesh, std::vector<std::uint8_t>* at = nullptr) {
  Defects d;
  if (at != nullptr) at->assign(mesh.positions.size(), 0);
  const auto mark = [&](Index v) {
    if (at != nullptr) (*at)[v] = 1;
  };
  const auto& tris = mesh.triangles;
  const auto& p = mesh.positions;
  const std::size_t n = p.size();
  for (const Triangle& t : tris)
    if (t[0] == t[1] || t[1] == t[2] || t[0] == t[2] ||
        triangle_quality(p[t[0]], p[t[1]], p[t[2]]) < kDegenerateQuality)
      ++d.degenerate;
  std::vector<Triangle> sorted(tris);
  for (Triangle& t : sorted) std::sort(t.begin(), t.end());
  std::sort(sorted.begin(), sorted.end());
  d.duplicate = static_cast<std::size_t>(sorted.end() - std::unique(sorted.begin(), sorted.end()));
  std::unordered_map<std::uint64_t, std::uint32_t> directed;
  directed.reserve(3 * tris.size());
  for (const Triangle& t : tris)
    for (int i = 0; i < 3; ++i) ++directed[directed_key(t[i], t[(i + 1) % 3])];
  for (const auto& [key, count] : directed) {
    const auto a = static_cast<Index>(key >> 32), b = static_cast<Index>(key & 0xffffffffu);
    if (count > 1 && a < b) ++d.inconsistent_edges;
    if (count > 1 && a > b && directed.find(directed_key(b, a)) == directed.end())
      ++d.inconsistent_edges;
    if (count > 1) {
      mark(a);
      mark(b);
    }
  }
  // Vertex-manifold: the faces around v are one fan (connected through edges (v, x)).
  const auto faces = vertex_faces(tris, n);
  std::vector<std::uint32_t> parent;
  for (Index v = 0; v < n; ++v) {
    const auto& fv = faces[v];
    if (fv.empty()) {
      ++d.unreferenced;
      mark(v);
      continue;
    }
    parent.resize(fv.size());
    std::iota(parent.begin(), parent.end(), 0u);
    const auto find = [&](std::uint32_t x) {
      while (parent[x] != x) x = parent[x] = parent[parent[x]];
      return x;
    };
    for (std::size_t i = 0; i < fv.size(); ++i)
      for (std::size_t j = i + 1; j < fv.size(); ++j) {
        const Triangle ti = starting_at(tris[fv[i]], v), tj = starting_at(tris[fv[j]], v);
        if (ti[1] == tj[1] || ti[1] == tj[2] || ti[2] == tj[1] || ti[2] == tj[2])
          parent[find(static_cast<std::uint32_t>(i))] = find(static_cast<std::uint32_t>(j));
      }
    std::size_t roots = 0;
    for (std::uint32_t i = 0; i < fv.size(); ++i) roots += find(i) == i ? 1 : 0;
    if (roots > 1) {
      ++d.nonmanifold_vertices;
      mark(v);
    }
  }
  return d;
}

/// The feature graph without the edges that touch the cell of a sample in no dual triangle, or a
/// vertex next to it: such a cell (a crease sample whose neighbours along a short crease loop
/// enclose it) then grows in 2D like a smooth sample's. Returns `graph` unchanged (same edge
/// count) when every sample is in a triangle.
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
  kept.offsets.assign(n + 1, 0);
  for (const auto& [a, b] : kept.edges) {
    ++kept.offsets[a + 1];
    ++kept.offsets[b + 1];
  }
  std::partial_sum(kept.offsets.begin(), kept.offsets.end(), kept.offsets.begin());
  kept.neighbors.resize(kept.offsets[n]);
  std::vector<std::uint32_t> fill(kept.offsets.begin(), kept.offsets.end() - 1);
  for (const auto& [a, b] : kept.edges) {
    kept.neighbors[fill[a]++] = b;
    kept.neighbors[fill[b]++] = a;
  }
  return kept;
}

/// Empty when `mesh` meets every guarantee against `reference` (M_sub's topology); otherwise
/// what failed.
std::string verify(const TriangleMesh& mesh, const TopologyStats& reference,
                   bool allow_degenerate = false) {
  const Defects d = find_defects(mesh);
  if (d.unreferenced > 0)
    return std::to_string(d.unreferenced) +
           " samples are in no triangle (their cells touch fewer than three others)";
  const TopologyStats s = topology_stats(mesh);
  if (s.nonmanifold_edges > 0)
    return std::to_string(s.nonmanifold_edges) + " output edges have more than two triangles";
  if (d.inconsistent_edges > 0)
    return std::to_string(d.inconsistent_edges) + " output edges are not consistently oriented";
  if (d.nonmanifold_vertices > 0)
    return std::to_string(d.nonmanifold_vertices) + " output vertices are not manifold";
  if (d.duplicate > 0) return std::to_string(d.duplicate) + " duplicate triangles";
  if (d.degenerate > 0 && !allow_degenerate)
    return std::to_string(d.degenerate) + " degenerate triangles";
  if (s.components != reference.components)
    return "the output has " + std::to_string(s.components) + " components, the input " +
           std::to_string(reference.components);
  if (s.boundary_loops != reference.boundary_loops)
    return "the output has " + std::to_string(s.boundary_loops) + " boundary loops, the input " +
           std::to_string(reference.boundary_loops);
  if (s.genus != reference.genus)
    return "the output has genus " + std::to_string(s.genus) + ", the input genus " +
           std::to_string(reference.genus);
  return {};
}

// ---------------------------------------------------------------------------------------------
// Edge flips towards the Delaunay criterion

class Flipper {
 public:
  Flipper(TriangleMesh& mesh, std::unordered_set<std::uint64_t> protected_edges,
          double cos_max_dihedral)
      : mesh_(mesh), protected_(std::move(protected_edges)), cos_max_(cos_max_dihedral) {
    const auto& tris = mesh_.triangles;
    face_count_.assign(mesh_.positions.size(), 0);
    for (std::size_t f = 0; f < tris.size(); ++f)
      for (int i = 0; i < 3; ++i) {
        half_[directed_key(tris[f][i], tris[f][(i + 1) % 3])] = static_cast<std::uint32_t>(f);
        ++face_count_[tris[f][i]];
      }
  }

  std::size_t run(const CancelFlag& cancel) {
    std::vector<std::uint64_t> stack;
    for (const auto& [key, f] : half_)
      if ((key >> 32) < (key & 0xffffffffu)) stack.push_back(key);
    std::sort(stack.begin(), stack.end());  // deterministic order
    std::size_t flips = 0;
    const std::size_t limit = 20 * mesh_.triangles.size() + 100;
    while (!stack.empty() && flips < limit) {
      const std::uint64_t key = stack.back();
      stack.pop_back();
      const auto a = static_cast<Index>(key >> 32), b = static_cast<Index>(key & 0xffffffffu);
      if (try_flip(a, b, stack)) {
        if ((++flips & 1023u) == 0) cancel.check();
      }
    }
    return flips;
  }

  /// The feature edges after run(): a flipped feature edge is replaced by its two halves.
  [[nodiscard]] const std::unordered_set<std::uint64_t>& protected_edges() const {
    return protected_;
  }

 private:
  /// Triangle (a, b, m) is flat with m between a and b.
  [[nodiscard]] bool apex_on_edge(Index m, Index a, Index b) const {
    const auto& p = mesh_.positions;
    return triangle_quality(p[a], p[b], p[m]) < kDegenerateQuality &&
           corner_angle(p[m], p[a], p[b]) > 2.0 * std::numbers::pi / 3.0;
  }

  [[nodiscard]] Index third(std::uint32_t f, Index a, Index b) const {
    for (Index v : mesh_.triangles[f])
      if (v != a && v != b) return v;
    return a;
  }

  bool try_flip(Index a, Index b, std::vector<std::uint64_t>& stack) {
    const auto i1 = half_.find(directed_key(a, b));
    const auto i2 = half_.find(directed_key(b, a));
    if (i1 == half_.end() || i2 == half_.end()) return false;
    if (face_count_[a] <= 3 || face_count_[b] <= 3) return false;
    const std::uint32_t f1 = i1->second, f2 = i2->second;  // f1 = (a, b, c), f2 = (b, a, d)
    const Index c = third(f1, a, b), d = third(f2, a, b);
    // A feature edge is flipped only when a sample lies on it (a flat triangle whose apex is
    // between a and b): the feature then runs a - apex - b, along the edges the flip keeps.
    Index on_feature = kNoLabel;
    if (protected_.count(edge_key(a, b)) != 0) {
      if (apex_on_edge(c, a, b)) {
        on_feature = c;
      } else if (apex_on_edge(d, a, b)) {
        on_feature = d;
      } else {
        return false;
      }
    }
    if (c == d || half_.count(directed_key(c, d)) != 0 || half_.count(directed_key(d, c)) != 0)
      return false;
    const auto& p = mesh_.positions;
    const double old_min =
        std::min(smallest_angle(p[a], p[b], p[c]), smallest_angle(p[b], p[a], p[d]));
    const double new_min =
        std::min(smallest_angle(p[d], p[b], p[c]), smallest_angle(p[c], p[a], p[d]));
    if (!(new_min > old_min + 1e-9)) return false;
    const Vec3 n1 = unit_normal(p[a], p[b], p[c]), n2 = unit_normal(p[b], p[a], p[d]);
    const Vec3 n3 = unit_normal(p[d], p[b], p[c]), n4 = unit_normal(p[c], p[a], p[d]);
    const double q1 = triangle_quality(p[a], p[b], p[c]), q2 = triangle_quality(p[b], p[a], p[d]);
    const bool degenerate = q1 < 0.05 || q2 < 0.05;
    if (!degenerate && n1.dot(n2) < cos_max_) return false;
    if (n3.dot(n4) < cos_max_) return false;
    // The normal of a flat triangle is rounding noise: the fold test uses the other's alone.
    const Vec3 mean = (q1 < kDegenerateQuality ? Vec3::Zero() : n1) +
                      (q2 < kDegenerateQuality ? Vec3::Zero() : n2);
    if (!(n3.dot(mean) > 0.0) || !(n4.dot(mean) > 0.0)) return false;
    if (!degenerate && (n3.dot(n1) < cos_max_ || n4.dot(n2) < cos_max_)) return false;
    // (a, b, c) + (b, a, d) -> (d, b, c) + (c, a, d).
    for (auto [u, v] : {std::pair{a, b}, {b, c}, {c, a}, {b, a}, {a, d}, {d, b}})
      half_.erase(directed_key(u, v));
    mesh_.triangles[f1] = {d, b, c};
    mesh_.triangles[f2] = {c, a, d};
    for (auto [u, v, f] :
         {std::tuple{d, b, f1}, {b, c, f1}, {c, d, f1}, {c, a, f2}, {a, d, f2}, {d, c, f2}})
      half_[directed_key(u, v)] = f;
    if (on_feature != kNoLabel) {
      protected_.erase(edge_key(a, b));
      protected_.insert(edge_key(a, on_feature));
      protected_.insert(edge_key(on_feature, b));
    }
    --face_count_[a];
    --face_count_[b];
    ++face_count_[c];
    ++face_count_[d];
    for (auto [u, v] : {std::pair{a, c}, {c, b}, {b, d}, {d, a}}) stack.push_back(edge_key(u, v));
    return true;
  }

  TriangleMesh& mesh_;
  std::unordered_set<std::uint64_t> protected_;
  double cos_max_;
  std::unordered_map<std::uint64_t, std::uint32_t> half_;
  std::vector<std::uint32_t> face_count_;
};

// ---------------------------------------------------------------------------------------------
// Tangential relaxation (opt-in: TriangulationOptions::relax_iterations)

/// One Gauss-Seidel pass of tangential Lloyd relaxation over the free vertices of `mesh`, in
/// index order (deterministic): each moves to the area-weighted centroid of its triangles'
/// centroids, within its tangent plane, and then onto the nearest point of `surface`.
/// A move is kept only when none of the vertex's triangles turns by more than 30 degrees and
/// their smallest angle stays at least min(its old value, 20 degrees). Marks the vertices
/// moved in `moved`; returns the moves kept.
std::size_t relax_pass(TriangleMesh& mesh, const std::vector<std::vector<std::uint32_t>>& faces,
                       const std::vector<std::uint8_t>& fixed, const TriangleTree& surface,
                       std::vector<std::uint8_t>& moved, std::size_t& rejected) {
  constexpr double kCosMaxTurn = 0.8660254037844387;  // cos 30 degrees
  constexpr double kAngleFloor = 20.0 * std::numbers::pi / 180.0;
  auto& p = mesh.positions;
  std::size_t kept = 0;
  std::vector<Vec3> old_normals;  // of v's triangles, reused across vertices
  for (std::size_t v = 0; v < p.size(); ++v) {
    if (fixed[v] || faces[v].empty()) continue;
    Vec3 centroid = Vec3::Zero(), normal = Vec3::Zero();
    double area = 0.0, old_min = kInf;
    for (std::uint32_t f : faces[v]) {
      const Triangle& t = mesh.triangles[f];
      const Vec3 n = (p[t[1]] - p[t[0]]).cross(p[t[2]] - p[t[0]]);
      const double a = 0.5 * n.norm();
      centroid += a * (p[t[0]] + p[t[1]] + p[t[2]]) / 3.0;
      normal += n;
      area += a;
      old_min = std::min(old_min, smallest_angle(p[t[0]], p[t[1]], p[t[2]]));
    }
    if (!(area > 0.0) || !(normal.norm() > 0.0)) continue;
    normal.normalize();
    Vec3 step = centroid / area - p[v];
    step -= normal * normal.dot(step);
    const TriangleTree::Hit hit = surface.nearest(p[v] + step);
    if (!std::isfinite(hit.squared_distance)) continue;
    const Vec3 old = p[v];
    old_normals.clear();
    for (std::uint32_t f : faces[v]) {
      const Triangle& t = mesh.triangles[f];
      old_normals.push_back(unit_normal(p[t[0]], p[t[1]], p[t[2]]));
    }
    p[v] = hit.point;
    bool keep = (p[v] - old).squaredNorm() > 0.0;
    double new_min = kInf;
    for (std::size_t i = 0; keep && i < faces[v].size(); ++i) {
      const Triangle& t = mesh.triangles[faces[v][i]];
      keep = unit_normal(p[t[0]], p[t[1]], p[t[2]]).dot(old_normals[i]) >= kCosMaxTurn;
      new_min = std::min(new_min, smallest_angle(p[t[0]], p[t[1]], p[t[2]]));
    }
    if (keep && new_min >= std::min(old_min, kAngleFloor)) {
      ++kept;
      moved[v] = 1;
    } else {
      p[v] = old;
      ++rejected;
    }
  }
  return kept;
}

/// Relaxes the remesh `mesh` on the surface of M_sub (options.relax_surface, else `sub`):
/// options.relax_iterations passes, each followed by the Delaunay flips, which keep
/// `feature_edges` up to date. Fixed: the vertices on feature edges (creases, boundaries) and
/// the samples classified corner or sharp, so the features stay where the samples put them.
void relax(TriangleMesh& mesh, const TriangleMesh& sub, const std::vector<Index>& samples,
           const std::vector<std::uint8_t>& feature_vertex,
           std::unordered_set<std::uint64_t>& feature_edges, const TriangulationOptions& options,
           TriangulationStats& stats) {
  const std::size_t n = mesh.positions.size();
  std::vector<std::uint8_t> fixed(n, 0);
  for (std::size_t i = 0; i < n; ++i) fixed[i] = feature_vertex[samples[i]];
  for (std::uint64_t e : feature_edges) {
    fixed[e >> 32] = 1;
    fixed[e & 0xffffffffu] = 1;
  }
  const TriangleTree surface(options.relax_surface != nullptr ? *options.relax_surface : sub);
  const double cos_flip = std::cos(options.max_flip_dihedral_deg * std::numbers::pi / 180.0);
  std::vector<std::uint8_t> moved(n, 0);
  for (int it = 0; it < options.relax_iterations; ++it) {
    options.cancel.check();
    const std::size_t kept = relax_pass(mesh, vertex_faces(mesh.triangles, n), fixed, surface,
                                        moved, stats.relax_rejected);
    if (options.improve) {
      Flipper flipper(mesh, feature_edges, cos_flip);
      stats.flips += flipper.run(options.cancel);
      feature_edges = flipper.protected_edges();
    }
    if (kept == 0) break;
  }
  stats.relaxed_vertices = static_cast<std::size_t>(std::count(moved.begin(), moved.end(), 1));
}

// ---------------------------------------------------------------------------------------------
// Topology-aware vertices: where the samples' dual cannot close, the remesh adds vertices

/// Connected piece of every M_sub vertex, numbered in order of their smallest vertex.
std::vector<Index> vertex_pieces(const TriangleMesh& sub, std::size_t& count) {
  const std::size_t n = sub.positions.size();
  std::vector<Index> parent(n);
  std::iota(parent.begin(), parent.end(), Index{0});
  for (const Triangle& t : sub.triangles) {
    parent[find_root(parent, t[1])] = find_root(parent, t[0]);
    parent[find_root(parent, t[2])] = find_root(parent, t[0]);
  }
  std::vector<Index> piece(n, kNoLabel);
  count = 0;
  for (Index v = 0; v < n; ++v) {
    const Index r = find_root(parent, v);
    if (piece[r] == kNoLabel) piece[r] = static_cast<Index>(count++);
    piece[v] = piece[r];
  }
  return piece;
}

/// Adds `v` to the samples unless it is one already; returns whether it was added.
bool add_vertex(Index v, std::vector<Index>& samples, std::vector<std::uint8_t>& is_sample) {
  if (is_sample[v]) return false;
  is_sample[v] = 1;
  samples.push_back(v);
  return true;
}

/// Every boundary loop of M_sub gets a vertex at least every `max_gap` along it (0: no bound)
/// and at least three vertices, whatever its length: a loop with
/// fewer gets, one at a time, the loop vertex farthest along the loop from those on it (the
/// loop's smallest vertex first when it has none). Two cells cannot close a hole. Returns the
/// number added.
std::size_t add_boundary_loop_vertices(const FeatureGraph& graph, const std::vector<Vec3>& p,
                                       double max_gap, std::vector<Index>& samples,
                                       std::vector<std::uint8_t>& is_sample) {
  const std::size_t n = p.size();
  std::vector<std::array<Index, 2>> next(n, {kNoLabel, kNoLabel});
  for (const auto& [a, b] : graph.boundary) {
    (next[a][0] == kNoLabel ? next[a][0] : next[a][1]) = b;
    (next[b][0] == kNoLabel ? next[b][0] : next[b][1]) = a;
  }
  std::vector<std::uint8_t> seen(n, 0);
  std::size_t added = 0;
  std::vector<Index> loop;
  std::vector<double> arc;
  for (Index start = 0; start < n; ++start) {
    if (next[start][0] == kNoLabel || seen[start]) continue;
    loop.clear();
    Index prev = kNoLabel, cur = start;
    while (cur != kNoLabel && !seen[cur]) {
      seen[cur] = 1;
      loop.push_back(cur);
      const Index forward = next[cur][0] != prev ? next[cur][0] : next[cur][1];
      prev = cur;
      cur = forward;
    }
    arc.assign(loop.size() + 1, 0.0);
    for (std::size_t i = 0; i < loop.size(); ++i)
      arc[i + 1] = arc[i] + (p[loop[(i + 1) % loop.size()]] - p[loop[i]]).norm();
    const double length = arc.back();
    std::vector<std::size_t> on;
    for (std::size_t i = 0; i < loop.size(); ++i)
      if (is_sample[loop[i]]) on.push_back(i);
    // Gaps along the loop longer than max_gap are split evenly (a boundary sampled like a
    // crease: consecutive boundary vertices are joined by a boundary edge of the remesh).
    if (max_gap > 0.0 && !on.empty()) {
      std::vector<std::size_t> fill;
      for (std::size_t k = 0; k < on.size(); ++k) {
        const std::size_t i = on[k], j = on[(k + 1) % on.size()];
        const double gap = on.size() == 1 ? length : std::fmod(arc[j] - arc[i] + length, length);
        const auto parts = static_cast<std::size_t>(std::ceil(gap / max_gap));
        std::size_t cursor = i;
        for (std::size_t q = 1; q < parts; ++q) {
          const double target = arc[i] + gap * static_cast<double>(q) / static_cast<double>(parts);
          const auto along = [&](std::size_t c) {
            return c >= i ? arc[c] : arc[c] + length;  // arc length past i, unwrapped
          };
          while (along((cursor + 1) % loop.size()) <= target && (cursor + 1) % loop.size() != j)
            cursor = (cursor + 1) % loop.size();
          fill.push_back(cursor);
        }
      }
      for (std::size_t c : fill)
        if (add_vertex(loop[c], samples, is_sample)) {
          ++added;
          on.push_back(c);
        }
    }
    while (on.size() < 3 && on.size() < loop.size()) {
      std::size_t best = 0;
      double best_gap = -1.0;
      for (std::size_t i = 0; i < loop.size() && !on.empty(); ++i) {
        double gap = kInf;
        for (std::size_t j : on) {
          const double d = std::abs(arc[i] - arc[j]);
          gap = std::min({gap, d, length - d});
        }
        if (gap > best_gap) {
          best_gap = gap;
          best = i;
        }
      }
      on.push_back(best);
      added += add_vertex(loop[best], samples, is_sample) ? 1 : 0;
    }
  }
  return added;
}

/// The samples whose cell (the M_sub vertices labelled with it, with the edges and triangles
/// among them) is not a disk: not connected, or of Euler characteristic V - E + F other than 1
/// (an annulus around a handle, a thin part or a hole; a whole closed piece).
std::vector<Index> cells_not_disks(const TriangleMesh& sub, const VertexAdjacency& adjacency,
                                   const std::vector<Index>& label, std::size_t samples) {
  const std::size_t n = sub.positions.size();
  std::vector<long> chi(samples, 0);
  std::vector<Index> parent(n);
  std::iota(parent.begin(), parent.end(), Index{0});
  for (Index v = 0; v < n; ++v) {
    if (label[v] == kNoLabel) continue;
    ++chi[label[v]];
    for (Index w : adjacency.neighbors(v))
      if (w > v && label[w] == label[v]) {
        --chi[label[v]];
        parent[find_root(parent, w)] = find_root(parent, v);
      }
  }
  for (const Triangle& t : sub.triangles)
    if (label[t[0]] != kNoLabel && label[t[0]] == label[t[1]] && label[t[0]] == label[t[2]])
      ++chi[label[t[0]]];
  std::vector<std::uint32_t> parts(samples, 0);
  for (Index v = 0; v < n; ++v)
    if (label[v] != kNoLabel && find_root(parent, v) == v) ++parts[label[v]];
  std::vector<Index> bad;
  for (Index i = 0; i < samples; ++i)
    if (parts[i] != 1 || chi[i] != 1) bad.push_back(i);
  return bad;
}

/// For each cell in `cells` (sorted), the vertex of that cell farthest from its sample; a cell
/// of one vertex gives none. Ties go to the smaller vertex.
std::vector<Index> farthest_in_cells(const std::vector<Index>& cells,
                                     const std::vector<Index>& label,
                                     const std::vector<double>& dist, std::size_t samples) {
  std::vector<Index> best(samples, kNoLabel);
  std::vector<std::uint8_t> wanted(samples, 0);
  for (Index c : cells) wanted[c] = 1;
  for (Index v = 0; v < label.size(); ++v) {
    const Index c = label[v];
    if (c == kNoLabel || !wanted[c] || !(dist[v] > 0.0)) continue;
    if (best[c] == kNoLabel || dist[v] > dist[best[c]]) best[c] = v;
  }
  std::vector<Index> out;
  for (Index c : cells)
    if (best[c] != kNoLabel) out.push_back(best[c]);
  return out;
}

// ---------------------------------------------------------------------------------------------
// One attempt on one M_sub

struct Attempt {
  TriangulationResult result;
  std::string failure;  // empty on success
  TopologyStats reference;
  std::size_t offenders = 0;  // cells at a defect or not disks in the last failed round
};

/// Component of the mesh with no sample: the smallest vertex of each (with triangles) whose
/// vertices are unlabelled.
std::vector<Index> unsampled_pieces(const VertexAdjacency& adjacency,
                                    const std::vector<Index>& label,
                                    const std::vector<Index>& piece, std::size_t pieces) {
  std::vector<std::uint8_t> seeded(pieces, 0);
  std::vector<Index> seeds;
  for (Index v = 0; v < label.size(); ++v)
    if (label[v] == kNoLabel && !adjacency.triangles(v).empty() && !seeded[piece[v]]) {
      seeded[piece[v]] = 1;
      seeds.push_back(v);
    }
  return seeds;
}

/// The dual of `samples` on `sub` with the local repairs. When it fails a check and
/// options.add_vertices is set, vertices are added (see triangulation.h) and the vertices
/// labelled again, up to options.max_insertion_rounds times and `max_added` vertices in all;
/// `samples` and `is_sample` grow by the vertices added (after the first `user_samples`).
Attempt triangulate_once(const TriangleMesh& sub, const VertexAdjacency& adjacency,
                         std::vector<Index>& samples, std::vector<std::uint8_t>& is_sample,
                         const std::vector<std::uint8_t>& feature_vertex,
                         const TriangulationOptions& options, bool add_vertices,
                         std::size_t user_samples, std::size_t max_added) {
  Attempt attempt;
  TriangulationResult& r = attempt.result;
  const double cos_feature = std::cos(options.feature_angle_deg * std::numbers::pi / 180.0);
  const FeatureGraph full_graph = build_feature_graph(sub, adjacency, feature_vertex, cos_feature);
  const TopologyStats& reference = attempt.reference =
      reference_topology(sub, adjacency, full_graph);
  if (add_vertices)
    r.stats.boundary_vertices_added = add_boundary_loop_vertices(
        full_graph, sub.positions, options.max_boundary_gap, samples, is_sample);
  std::size_t pieces = 0;
  const std::vector<Index> piece = vertex_pieces(sub, pieces);
  Dual dual;
  std::vector<double> dist;
  for (int round = 0;; ++round) {
    options.cancel.check();
    FeatureGraph graph = full_graph;
    std::vector<Index> label = label_vertices(sub, adjacency, graph, samples, &dist);
    std::vector<Index> extra = unsampled_pieces(adjacency, label, piece, pieces);
    attempt.failure = extra.empty() ? "" : "a connected component of the mesh has no sample";
    if (extra.empty()) {
      dual = build_dual(sub, label, graph);
      r.stats.crease_cuts = 0;
      if (const auto cut =
              without_orphan_features(sub, adjacency, graph, label, dual, samples.size());
          cut.edges.size() < graph.edges.size()) {
        // A crease sample enclosed by one or two cells: label again with the crease cut there.
        graph = cut;
        label = label_vertices(sub, adjacency, graph, samples, &dist);
        dual = build_dual(sub, label, graph);
        r.stats.crease_cuts = 1;
      }
      r.stats.merged_duplicates = dual.merged;
      r.mesh.positions.clear();
      for (Index v : samples) r.mesh.positions.push_back(sub.positions[v]);
      r.stats.flap_splits = split_flaps(dual.triangles, samples.size());
      r.stats.pillows_removed = remove_pillows(dual.triangles);
      r.stats.edges_unzipped = unzip_doubled_edges(dual.triangles, r.mesh.positions);
      r.stats.orphans_inserted = insert_orphans(dual.triangles, r.mesh.positions, sub, label);
      r.mesh.triangles = std::move(dual.triangles);
      // Degenerate triangles are checked after the flips, which remove most of them.
      attempt.failure = verify(r.mesh, reference, /*allow_degenerate=*/true);
      std::vector<std::uint8_t> at;
      if (attempt.failure.empty()) {
        if (options.improve) {
          TriangleMesh flipped = r.mesh;
          Flipper flipper(flipped, dual.feature_edges,
                          std::cos(options.max_flip_dihedral_deg * std::numbers::pi / 180.0));
          const std::size_t flips = flipper.run(options.cancel);
          // A flip pass that broke a check other than degeneracy is dropped.
          if (verify(flipped, reference, /*allow_degenerate=*/true).empty()) {
            r.mesh = std::move(flipped);
            r.stats.flips = flips;
            dual.feature_edges = flipper.protected_edges();
          }
        }
        attempt.failure = verify(r.mesh, reference);  // always, on what is returned
        if (attempt.failure.empty()) break;
        if (!add_vertices) return attempt;
        // Flat triangles left (collinear samples the flips could not separate): split the
        // cells of their corners.
        at.assign(samples.size(), 0);
        const auto& p = r.mesh.positions;
        for (const Triangle& t : r.mesh.triangles)
          if (triangle_quality(p[t[0]], p[t[1]], p[t[2]]) < kDegenerateQuality)
            for (Index v : t) at[v] = 1;
      } else {
        if (!add_vertices) return attempt;
        static_cast<void>(find_defects(r.mesh, &at));
      }
      // Split the cells at a defect and those that are not disks at their farthest vertex.
      std::vector<Index> cells = cells_not_disks(sub, adjacency, label, samples.size());
      for (Index v = 0; v < at.size(); ++v)
        if (at[v]) cells.push_back(v);
      std::sort(cells.begin(), cells.end());
      cells.erase(std::unique(cells.begin(), cells.end()), cells.end());
      attempt.offenders = cells.size();
      extra = farthest_in_cells(cells, label, dist, samples.size());
    }
    if (!add_vertices || extra.empty() || round >= options.max_insertion_rounds ||
        samples.size() + extra.size() > user_samples + max_added)
      return attempt;
    for (Index v : extra) add_vertex(v, samples, is_sample);
    ++r.stats.insertion_rounds;
  }
  if (options.relax_iterations > 0) {
    TriangleMesh relaxed = r.mesh;
    TriangulationStats relaxed_stats = r.stats;
    std::unordered_set<std::uint64_t> relaxed_features = dual.feature_edges;
    relax(relaxed, sub, samples, feature_vertex, relaxed_features, options, relaxed_stats);
    if (verify(relaxed, reference).empty()) {  // a relaxation that broke a check is dropped
      r.mesh = std::move(relaxed);
      r.stats = relaxed_stats;
      dual.feature_edges = std::move(relaxed_features);
    } else {
      r.stats.relax_dropped = true;
    }
  }
  std::unordered_set<std::uint64_t> edges;
  for (const Triangle& t : r.mesh.triangles)
    for (int i = 0; i < 3; ++i) edges.insert(edge_key(t[i], t[(i + 1) % 3]));
  for (std::uint64_t e : dual.feature_edges) r.stats.feature_edges += edges.count(e);
  return attempt;
}

}  // namespace

TriangulationResult triangulate_samples(const TriangleMesh& sub, const VertexAdjacency& adjacency,
                                        const std::vector<Index>& samples,
                                        const Classification& classification,
                                        const TriangulationOptions& options) {
  const std::size_t n = sub.positions.size();
  if (classification.classes.size() != n || adjacency.vertex_count() != n)
    throw Error(ErrorCode::Usage,
                "triangulate_samples: classification or adjacency does not "
                "match M_sub");
  if (samples.size() < 3 && !options.add_vertices)
    throw TriangulationError("the triangulation needs at least 3 samples, got " +
                             std::to_string(samples.size()));
  std::vector<std::uint8_t> is_sample(n, 0);
  for (Index v : samples) {
    if (v >= n || is_sample[v])
      throw Error(ErrorCode::Usage,
                  "triangulate_samples: sample vertices out of range or repeated");
    is_sample[v] = 1;
  }
  std::vector<std::uint8_t> feature_vertex(n);
  for (std::size_t v = 0; v < n; ++v)
    feature_vertex[v] = classification.classes[v] != VertexClass::Smooth;
  std::vector<Index> vertices = samples;  // the samples, then the vertices the remesh adds
  const std::size_t max_added = std::max<std::size_t>(kMinAddedVertices, samples.size() / 2);
  Attempt attempt = triangulate_once(sub, adjacency, vertices, is_sample, feature_vertex, options,
                                     options.add_vertices, samples.size(), max_added);
  const std::size_t added = vertices.size() - samples.size();
  // Refine M_sub (1-to-4) while the dual fails: the vertices keep their indices.
  TriangleMesh finer;
  int level = 0;
  while (!attempt.failure.empty() && level < options.max_refinements) {
    const TriangleMesh& source = level == 0 ? sub : finer;
    SubdividedMesh refined =
        subdivide_midpoint(source, {.mode = SubdivisionMode::Uniform,
                                    .levels = 1,
                                    .max_vertices = 8 * source.positions.size(),
                                    .cancel = options.cancel});
    const std::size_t old = feature_vertex.size();
    feature_vertex.resize(refined.mesh.positions.size());
    is_sample.resize(refined.mesh.positions.size(), 0);
    for (std::size_t i = 0; i < refined.parents.size(); ++i) {
      const auto [a, b] = refined.parents[i];
      feature_vertex[old + i] = feature_vertex[a] && feature_vertex[b];
    }
    const VertexAdjacency refined_adjacency(refined.mesh);
    const TriangulationStats kept = attempt.result.stats;
    attempt = triangulate_once(refined.mesh, refined_adjacency, vertices, is_sample, feature_vertex,
                               options, false, samples.size(), 0);
    attempt.result.stats.boundary_vertices_added = kept.boundary_vertices_added;
    attempt.result.stats.insertion_rounds = kept.insertion_rounds;
    finer = std::move(refined.mesh);
    ++level;
  }
  if (!attempt.failure.empty()) {
    // An estimate, not a search: the cells that could not be closed are about the size of
    // those split so far, so twice the density of samples the remesh reached usually closes.
    const TopologyStats& t = attempt.reference;
    const std::size_t estimate = (2 * (vertices.size() + attempt.offenders) + 99) / 100 * 100;
    throw TriangulationError(
        "the triangulation of the " + std::to_string(samples.size()) +
        " samples fails: " + attempt.failure + " (after adding " + std::to_string(added) +
        " vertices in " + std::to_string(attempt.result.stats.insertion_rounds) + " rounds and " +
        std::to_string(level) + " refinements of M_sub); the mesh (genus " +
        std::to_string(t.genus) + ", " + std::to_string(t.boundary_loops) + " boundary loops, " +
        std::to_string(t.components) + " components) needs an estimated ~" +
        std::to_string(estimate) + " samples, got " + std::to_string(samples.size()) +
        ": raise -n");
  }
  attempt.result.stats.refinements = level;
  attempt.result.added_vertices.assign(
      vertices.begin() + static_cast<std::ptrdiff_t>(samples.size()), vertices.end());
  attempt.result.stats.added_vertices = added;
  return std::move(attempt.result);
}

// ---------------------------------------------------------------------------------------------
// Measurements

namespace {

/// The vertices, plus about `budget` points spread over the triangles in proportion to area
/// (error diffusion on the counts, splitmix barycentric coordinates: deterministic).
std::vector<Vec3> surface_points(const TriangleMesh& mesh, std::size_t budget) {
  std::vector<Vec3> points;
  std::vector<std::uint8_t> used(mesh.positions.size(), 0);
  for (const Triangle& t : mesh.triangles)
    for (Index v : t) used[v] = 1;
  for (std::size_t v = 0; v < mesh.positions.size(); ++v)
    if (used[v]) points.push_back(mesh.positions[v]);
  const double area = surface_area(mesh);
  if (!(area > 0.0)) return points;
  std::uint64_t state = 0x2545F4914F6CDD1DULL;
  auto uniform = [&state]() {
    std::uint64_t z = (state += 0x9E3779B97F4A7C15ULL);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
    return static_cast<double>((z ^ (z >> 31)) >> 11) * 0x1.0p-53;
  };
  double carry = 0.0;
  for (std::size_t f = 0; f < mesh.triangles.size(); ++f) {
    carry += static_cast<double>(budget) * triangle_area(mesh, f) / area;
    const auto& t = mesh.triangles[f];
    while (carry >= 1.0) {
      carry -= 1.0;
      const double r1 = std::sqrt(uniform()), r2 = uniform();
      points.push_back((1 - r1) * mesh.positions[t[0]] + r1 * (1 - r2) * mesh.positions[t[1]] +
                       r1 * r2 * mesh.positions[t[2]]);
    }
  }
  return points;
}

struct OneSided {
  double max = 0.0;
  double sum = 0.0;
};

OneSided one_sided(const std::vector<Vec3>& points, const TriangleTree& tree) {
  std::vector<double> d(points.size(), 0.0);
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, points.size(), 1024), [&](const auto& r) {
    for (std::size_t i = r.begin(); i != r.end(); ++i)
      d[i] = std::sqrt(tree.nearest(points[i]).squared_distance);
  });
  OneSided s;
  for (double x : d) {
    s.max = std::max(s.max, x);
    s.sum += x;
  }
  return s;
}

}  // namespace

bool RemeshQuality::meets_guarantees() const {
  return output.nonmanifold_edges == 0 && nonmanifold_vertices == 0 && inconsistent_edges == 0 &&
         duplicate_triangles == 0 && degenerate_triangles == 0 && orientation_agreement > 0.5 &&
         output.components == input.components && output.boundary_loops == input.boundary_loops &&
         output.genus == input.genus;
}

RemeshQuality measure_remesh(const TriangleMesh& input, const TriangleMesh& remesh,
                             const RemeshMeasureOptions& options) {
  RemeshQuality q;
  q.input = topology_stats(input);
  q.output = topology_stats(remesh);
  const Defects d = find_defects(remesh);
  q.nonmanifold_vertices = d.nonmanifold_vertices;
  q.inconsistent_edges = d.inconsistent_edges;
  q.duplicate_triangles = d.duplicate;
  q.degenerate_triangles = d.degenerate;

  const auto& p = remesh.positions;
  const std::size_t nf = remesh.triangles.size();
  if (nf > 0) {
    q.quality_min = q.angle_min_deg = kInf;
    std::size_t below = 0;
    for (const Triangle& t : remesh.triangles) {
      const double quality = triangle_quality(p[t[0]], p[t[1]], p[t[2]]);
      const double angle = smallest_angle(p[t[0]], p[t[1]], p[t[2]]) * 180.0 / std::numbers::pi;
      q.quality_min = std::min(q.quality_min, quality);
      q.quality_mean += quality;
      q.angle_min_deg = std::min(q.angle_min_deg, angle);
      q.angle_mean_deg += angle;
      below += angle < 30.0 ? 1 : 0;
    }
    q.quality_mean /= static_cast<double>(nf);
    q.angle_mean_deg /= static_cast<double>(nf);
    q.angle_below_30_percent = 100.0 * static_cast<double>(below) / static_cast<double>(nf);
  }
  if (input.triangles.empty() || nf == 0) return q;

  const TriangleTree input_tree(input), remesh_tree(remesh);
  const double diagonal = bounding_box(input.positions).diagonal();
  const double scale = diagonal > 0.0 ? 100.0 / diagonal : 0.0;
  const std::vector<Vec3> on_remesh = surface_points(remesh, options.hausdorff_points);
  const std::vector<Vec3> on_input = surface_points(input, options.hausdorff_points);
  const OneSided to_input = one_sided(on_remesh, input_tree);
  const OneSided to_remesh = one_sided(on_input, remesh_tree);
  q.hausdorff_to_input_percent = to_input.max * scale;
  q.hausdorff_to_remesh_percent = to_remesh.max * scale;
  q.hausdorff_percent = std::max(q.hausdorff_to_input_percent, q.hausdorff_to_remesh_percent);
  q.hausdorff_points = on_remesh.size() + on_input.size();
  q.mean_distance_percent =
      (to_input.sum + to_remesh.sum) * scale / static_cast<double>(q.hausdorff_points);

  // Orientation: each output triangle's normal against the nearest input triangle's, at its
  // centroid, weighted by area.
  std::vector<double> agree(nf, 0.0);
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, nf, 512), [&](const auto& r) {
    for (std::size_t f = r.begin(); f != r.end(); ++f) {
      const Triangle& t = remesh.triangles[f];
      const Vec3 centre = (p[t[0]] + p[t[1]] + p[t[2]]) / 3.0;
      const auto hit = input_tree.nearest(centre);
      const double dot = triangle_normal(remesh, f).dot(triangle_normal(input, hit.face));
      agree[f] = dot > 0.0 ? triangle_area(remesh, f) : 0.0;
    }
  });
  const double total = surface_area(remesh);
  q.orientation_agreement =
      total > 0.0 ? std::accumulate(agree.begin(), agree.end(), 0.0) / total : 0.0;
  return q;
}

}  // namespace bluenoise
