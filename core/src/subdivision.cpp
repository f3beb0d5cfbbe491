// SPDX-License-Identifier: MIT
#include "bluenoise/subdivision.h"

#include <oneapi/tbb/blocked_range.h>
#include <oneapi/tbb/parallel_for.h>
#include <oneapi/tbb/parallel_reduce.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <functional>
#include <limits>
#include <string>
#include <utility>

#include "bluenoise/errors.h"

namespace bluenoise {
namespace {

constexpr std::uint32_t kNoTwin = std::numeric_limits<std::uint32_t>::max();
constexpr std::size_t kGrain = 16384;  // elements per task in the parallel loops

[[noreturn]] void throw_too_large(std::size_t limit) {
  throw Error(ErrorCode::Usage, "midpoint subdivision would exceed the limit of " +
                                    std::to_string(limit) +
                                    " M_sub vertices; lower the sample count or the subdivision");
}

/// Half-edge h = 3t + i runs from corner i to corner i + 1 of triangle t.
[[nodiscard]] std::size_t next_corner(std::size_t h) { return h - h % 3 + (h % 3 + 1) % 3; }

/// The half-edges of `triangles` grouped by undirected edge: a counting sort by the smaller
/// vertex, then each bucket sorted by (larger vertex, half-edge), in parallel over buckets.
/// keys[start[v] .. start[v + 1]) are (larger << 32 | half-edge) of the edges whose smaller
/// vertex is v. Deterministic whatever the thread count.
struct EdgeBuckets {
  std::vector<std::size_t> start;
  std::vector<std::uint64_t> keys;
};

EdgeBuckets bucket_edges(const std::vector<Triangle>& triangles, std::size_t vertex_count) {
  EdgeBuckets e;
  e.start.assign(vertex_count + 1, 0);
  for (const Triangle& t : triangles)
    for (int i = 0; i < 3; ++i) ++e.start[std::min(t[i], t[(i + 1) % 3]) + 1];
  for (std::size_t v = 0; v < vertex_count; ++v) e.start[v + 1] += e.start[v];
  e.keys.resize(3 * triangles.size());
  std::vector<std::size_t> fill(e.start.begin(), e.start.end() - 1);
  for (std::size_t t = 0; t < triangles.size(); ++t)
    for (int i = 0; i < 3; ++i) {
      const Index a = triangles[t][i], b = triangles[t][(i + 1) % 3];
      e.keys[fill[std::min(a, b)]++] = (std::uint64_t{std::max(a, b)} << 32) | (3 * t + i);
    }
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, vertex_count, kGrain), [&](const auto& r) {
    for (std::size_t v = r.begin(); v != r.end(); ++v)
      std::sort(e.keys.begin() + static_cast<std::ptrdiff_t>(e.start[v]),
                e.keys.begin() + static_cast<std::ptrdiff_t>(e.start[v + 1]));
  });
  return e;
}

[[nodiscard]] std::uint32_t key_half_edge(std::uint64_t key) {
  return static_cast<std::uint32_t>(key & 0xffffffffu);
}
[[nodiscard]] std::uint32_t key_other(std::uint64_t key) {
  return static_cast<std::uint32_t>(key >> 32);
}

/// Triangle soup with half-edge twins (see next_corner). Splitting an edge at its midpoint
/// replaces each of its (one or two) triangles by two. Flat arrays, 32-bit twins, triangles
/// stored as M_sub's own triangle array (no copy at the end).
class EdgeSplitter {
 public:
  EdgeSplitter(const TriangleMesh& mesh, std::size_t max_vertices, std::size_t expected_vertices)
      : max_vertices_(max_vertices) {
    // Reserved address space that is never written costs no resident memory.
    const std::size_t expected = std::min(max_vertices, expected_vertices) + 1024;
    positions_.reserve(expected);
    parents_.reserve(expected);
    triangles_.reserve(2 * expected + 2 * mesh.triangles.size());
    twins_.reserve(3 * triangles_.capacity());
    positions_ = mesh.positions;
    triangles_ = mesh.triangles;
    twins_.assign(3 * triangles_.size(), kNoTwin);
    // Pair half-edges a->b and b->a: exactly two in opposite directions (repair_mesh
    // guarantees manifold edges; anything else stays unpaired, a boundary).
    const EdgeBuckets e = bucket_edges(triangles_, positions_.size());
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, positions_.size(), kGrain),
                      [&](const auto& r) {
                        for (std::size_t v = r.begin(); v != r.end(); ++v) {
                          const std::size_t end = e.start[v + 1];
                          for (std::size_t i = e.start[v]; i + 1 < end; ++i) {
                            const std::uint64_t k = e.keys[i], l = e.keys[i + 1];
                            if (key_other(k) == key_other(l) &&
                                from(key_half_edge(k)) != from(key_half_edge(l)) &&
                                (i + 2 == end || key_other(e.keys[i + 2]) != key_other(k))) {
                              link(key_half_edge(k), key_half_edge(l));
                              ++i;
                            }
                          }
                        }
                      });
  }

  [[nodiscard]] std::size_t half_edges() const { return twins_.size(); }
  [[nodiscard]] double length(std::size_t h) const {
    return (positions_[to(h)] - positions_[from(h)]).norm();
  }

  /// Splits the edge of half-edge h; calls `touched(h')` for each half-edge whose edge is new
  /// or now lives at a different half-edge index.
  template <class Touched>
  void split(std::size_t h, Touched&& touched) {
    if (positions_.size() >= max_vertices_) throw_too_large(max_vertices_);
    const Index a = from(h), b = to(h);
    const auto m = static_cast<Index>(positions_.size());
    positions_.push_back(0.5 * (positions_[a] + positions_[b]));
    parents_.push_back({a, b});
    const std::uint32_t g = twins_[h];
    const std::size_t t_new = split_side(h, m, touched);
    if (g == kNoTwin) return;
    const std::size_t s_new = split_side(g, m, touched);
    // Pair the halves of the split edge: (a->m | m->a) and (m->b | b->m).
    link(h, 3 * s_new);
    link(3 * t_new, g);
  }

  std::vector<std::array<Index, 2>> take_parents() { return std::move(parents_); }

  TriangleMesh take_mesh() {
    std::vector<std::uint32_t>().swap(twins_);
    TriangleMesh out;
    out.positions = std::move(positions_);
    out.triangles = std::move(triangles_);
    return out;
  }

 private:
  [[nodiscard]] Index& corner(std::size_t h) { return triangles_[h / 3][h % 3]; }
  [[nodiscard]] Index from(std::size_t h) const { return triangles_[h / 3][h % 3]; }
  [[nodiscard]] Index to(std::size_t h) const { return from(next_corner(h)); }
  void link(std::size_t h, std::size_t g) {
    twins_[h] = static_cast<std::uint32_t>(g);
    twins_[g] = static_cast<std::uint32_t>(h);
  }

  // Triangle (a, b, c) with h = a->b becomes (a, m, c); a new triangle (m, b, c) is appended.
  // Returns the new triangle's index. The twins across the split edge are left for the caller.
  template <class Touched>
  std::size_t split_side(std::size_t h, Index m, Touched&& touched) {
    const std::size_t hb = next_corner(h), hc = next_corner(hb);
    const Index b = from(hb), c = from(hc);
    const std::size_t t_new = triangles_.size();
    triangles_.push_back({m, b, c});
    twins_.insert(twins_.end(), {kNoTwin, kNoTwin, kNoTwin});
    const std::uint32_t bc_twin = twins_[hb];
    corner(hb) = m;                   // t is now (a, m, c): hb runs m->c
    twins_[3 * t_new + 1] = bc_twin;  // b->c moved to the new triangle
    if (bc_twin != kNoTwin) twins_[bc_twin] = static_cast<std::uint32_t>(3 * t_new + 1);
    link(hb, 3 * t_new + 2);  // m->c | c->m
    twins_[h] = kNoTwin;
    touched(h);              // a->m
    touched(hb);             // m->c
    touched(3 * t_new);      // m->b
    touched(3 * t_new + 1);  // b->c (moved)
    return t_new;
  }

  std::vector<Vec3> positions_;
  std::vector<std::array<Index, 2>> parents_;
  std::vector<Triangle> triangles_;
  std::vector<std::uint32_t> twins_;
  std::size_t max_vertices_;
};

/// A generous guess of the vertex count of the bisection to length h, for reserve(): an
/// equilateral triangle of side h / 2 per (area, doubled).
std::size_t expected_vertices(const TriangleMesh& mesh, double h) {
  const double per_vertex = std::sqrt(3.0) / 4.0 * 0.25 * h * h;
  const double guess =
      surface_area(mesh) / per_vertex + 2.0 * static_cast<double>(mesh.positions.size());
  return guess < 4e9 ? static_cast<std::size_t>(guess) : std::size_t{4'000'000'000};
}

/// Longest-edge-first bisection until every edge is at most h. Edges wait in buckets of
/// quarter octaves of length (2^(b/4) h), so "longest first" holds to within a factor 1.19
/// at O(1) per edge; within a bucket, last in first out.
void subdivide_to_length(const TriangleMesh& mesh, double h, std::size_t max_vertices,
                         const CancelFlag& cancel, SubdividedMesh& result) {
  EdgeSplitter splitter(mesh, max_vertices, expected_vertices(mesh, h));
  struct Entry {
    double length;
    std::size_t half_edge;
  };
  std::vector<std::vector<Entry>> buckets;
  std::size_t top = 0;  // no bucket above this one holds entries
  // Every edge of the result is seen here with its final length (<= h) when it is made or
  // moved, and an edge <= h is never split: the largest such length is M_sub's longest edge.
  double longest = 0.0;
  auto push = [&](std::size_t e) {
    const double len = splitter.length(e);
    if (!(len > h)) {
      longest = std::max(longest, len);
      return;
    }
    const auto b = static_cast<std::size_t>(4.0 * std::log2(len / h));
    if (b >= buckets.size()) buckets.resize(b + 1);
    buckets[b].push_back({len, e});
    top = std::max(top, b);
  };
  for (std::size_t e = 0; e < splitter.half_edges(); ++e) push(e);
  std::size_t steps = 0;
  while (!buckets.empty()) {
    if ((++steps & 4095u) == 0) cancel.check();
    auto& bucket = buckets[top];
    if (bucket.empty()) {
      if (top == 0) break;
      --top;
      continue;
    }
    const Entry entry = bucket.back();
    bucket.pop_back();
    // Stale entry: the half-edge now holds another (shorter) edge; its edge was re-queued.
    if (splitter.length(entry.half_edge) != entry.length) continue;
    splitter.split(entry.half_edge, push);
  }
  result.parents = splitter.take_parents();
  result.mesh = splitter.take_mesh();
  result.longest_edge = longest;
}

/// One uniform 1-to-4 split: a midpoint on every edge, four triangles per triangle. The new
/// vertices are numbered in the order a sequential pass over the triangles meets their edges
/// (edges (a, b), (b, c), (c, a) of each triangle): edge e's vertex is the rank of its first
/// half-edge among all first half-edges. Every array is written in parallel; the output does
/// not depend on the thread count.
TriangleMesh split_one_to_four(const TriangleMesh& mesh, std::size_t max_vertices,
                               const CancelFlag& cancel,
                               std::vector<std::array<Index, 2>>& parents) {
  const std::size_t nv = mesh.positions.size(), nt = mesh.triangles.size();
  const EdgeBuckets e = bucket_edges(mesh.triangles, nv);
  cancel.check();
  // first[h]: the smallest half-edge of h's undirected edge (any direction, any multiplicity).
  std::vector<std::uint32_t> first(3 * nt);
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, nv, kGrain), [&](const auto& r) {
    for (std::size_t v = r.begin(); v != r.end(); ++v)
      for (std::size_t i = e.start[v], g = i; i < e.start[v + 1]; ++i) {
        if (key_other(e.keys[i]) != key_other(e.keys[g])) g = i;
        first[key_half_edge(e.keys[i])] = key_half_edge(e.keys[g]);
      }
  });
  // rank[h] for first half-edges: how many first half-edges precede h (blocked prefix sum).
  std::vector<std::uint32_t> rank(3 * nt);
  const std::size_t blocks = (3 * nt + kGrain - 1) / kGrain;
  std::vector<std::uint32_t> block_sum(blocks + 1, 0);
  tbb::parallel_for(std::size_t{0}, blocks, [&](std::size_t b) {
    std::uint32_t count = 0;
    for (std::size_t h = b * kGrain; h < std::min(3 * nt, (b + 1) * kGrain); ++h)
      count += first[h] == h ? 1u : 0u;
    block_sum[b + 1] = count;
  });
  for (std::size_t b = 0; b < blocks; ++b) block_sum[b + 1] += block_sum[b];
  const std::size_t edges = block_sum[blocks];
  if (edges > 0 && nv + edges > max_vertices) throw_too_large(max_vertices);
  cancel.check();

  TriangleMesh out;
  out.positions.resize(nv + edges);
  out.triangles.resize(4 * nt);
  const std::size_t parent_base = parents.size();
  parents.resize(parent_base + edges);
  tbb::parallel_for(std::size_t{0}, blocks, [&](std::size_t b) {
    std::uint32_t r = block_sum[b];
    for (std::size_t h = b * kGrain; h < std::min(3 * nt, (b + 1) * kGrain); ++h)
      if (first[h] == h) {
        const Index a = mesh.triangles[h / 3][h % 3];
        const Index c = mesh.triangles[h / 3][(h % 3 + 1) % 3];
        out.positions[nv + r] = 0.5 * (mesh.positions[a] + mesh.positions[c]);
        parents[parent_base + r] = {a, c};
        rank[h] = r++;
      }
  });
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, nv, kGrain), [&](const auto& r) {
    std::copy(mesh.positions.begin() + static_cast<std::ptrdiff_t>(r.begin()),
              mesh.positions.begin() + static_cast<std::ptrdiff_t>(r.end()),
              out.positions.begin() + static_cast<std::ptrdiff_t>(r.begin()));
  });
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, nt, kGrain), [&](const auto& r) {
    for (std::size_t t = r.begin(); t != r.end(); ++t) {
      const auto [a, b, c] = mesh.triangles[t];
      auto mid = [&](std::size_t h) { return static_cast<Index>(nv + rank[first[h]]); };
      const Index ab = mid(3 * t), bc = mid(3 * t + 1), ca = mid(3 * t + 2);
      out.triangles[4 * t] = {a, ab, ca};
      out.triangles[4 * t + 1] = {ab, b, bc};
      out.triangles[4 * t + 2] = {ca, bc, c};
      out.triangles[4 * t + 3] = {ab, bc, ca};
    }
  });
  return out;
}

double longest_edge(const TriangleMesh& mesh) {
  return tbb::parallel_reduce(
      tbb::blocked_range<std::size_t>(0, mesh.triangles.size(), kGrain), 0.0,
      [&](const auto& r, double longest) {
        for (std::size_t t = r.begin(); t != r.end(); ++t) {
          const Triangle& tri = mesh.triangles[t];
          for (int i = 0; i < 3; ++i)
            longest = std::max(longest,
                               (mesh.positions[tri[i]] - mesh.positions[tri[(i + 1) % 3]]).norm());
        }
        return longest;
      },
      [](double x, double y) { return std::max(x, y); });
}

/// The share of half-edges longer than h.
double share_longer_than(const TriangleMesh& mesh, double h) {
  if (mesh.triangles.empty()) return 0.0;
  const std::size_t longer = tbb::parallel_reduce(
      tbb::blocked_range<std::size_t>(0, mesh.triangles.size(), kGrain), std::size_t{0},
      [&](const auto& r, std::size_t count) {
        for (std::size_t t = r.begin(); t != r.end(); ++t) {
          const Triangle& tri = mesh.triangles[t];
          for (int i = 0; i < 3; ++i)
            count += (mesh.positions[tri[i]] - mesh.positions[tri[(i + 1) % 3]]).norm() > h;
        }
        return count;
      },
      std::plus<>());
  return static_cast<double>(longer) / static_cast<double>(3 * mesh.triangles.size());
}

/// When at least this share of the half-edges left after the bisection to 2h are longer than h,
/// the last octave is one uniform 1-to-4 split instead of more bisection. The bisection splits
/// the short "cross" edges it makes as well, so the uniform split costs few extra vertices:
/// measured on 14 shared meshes and sizes (vote meshes and M_sub), the uniform split has
/// -1.6 ... +2.1% the vertices of the bisection where the share is >= 0.83, and 2.7-14% more
/// where it is 0.73-0.82.
constexpr double kUniformShare = 0.83;

/// Auto mode: longest-edge-first bisection to 2h (sequential: its order numbers the vertices),
/// then the last octave to h as one parallel uniform 1-to-4 split where the mesh was mostly made
/// by splits (SubdividedMesh::from_bisection) and nearly every edge needs it, else bisection. That
/// split makes 3/4 of the vertices in a fraction of the time (FANDISK N = 20,000, vote mesh to
/// M_sub: 87 ms against 578 ms). Deterministic for any thread count.
void subdivide_auto(const TriangleMesh& mesh, const SubdivisionOptions& options,
                    SubdividedMesh& result) {
  const double h = options.max_edge_length;
  const TriangleMesh* coarse = &mesh;
  if (longest_edge(mesh) > 2.0 * h) {
    subdivide_to_length(mesh, 2.0 * h, options.max_vertices, options.cancel, result);
    coarse = &result.mesh;
  }
  const auto made_by_splits = [&](std::size_t vertices) {
    return options.source_from_bisection || vertices >= 4 * mesh.positions.size();
  };
  if (made_by_splits(coarse->positions.size()) && share_longer_than(*coarse, h) >= kUniformShare) {
    TriangleMesh fine =
        split_one_to_four(*coarse, options.max_vertices, options.cancel, result.parents);
    result.mesh = std::move(fine);
    result.longest_edge = longest_edge(result.mesh);
    result.from_bisection = true;
    return;
  }
  SubdividedMesh rest;
  subdivide_to_length(*coarse, h, options.max_vertices, options.cancel, rest);
  result.parents.insert(result.parents.end(), rest.parents.begin(), rest.parents.end());
  result.mesh = std::move(rest.mesh);
  result.longest_edge = rest.longest_edge;
  result.from_bisection = made_by_splits(result.mesh.positions.size());
}

}  // namespace

SubdividedMesh subdivide_midpoint(const TriangleMesh& mesh, const SubdivisionOptions& options) {
  SubdividedMesh result;
  if (options.mode == SubdivisionMode::Auto) {
    if (!(options.max_edge_length > 0.0) || !std::isfinite(options.max_edge_length))
      throw Error(ErrorCode::Usage, "subdivision: max_edge_length must be a positive length");
    subdivide_auto(mesh, options, result);
  } else {
    if (options.levels < 0) throw Error(ErrorCode::Usage, "subdivision levels must be >= 0");
    for (int k = 0; k < options.levels; ++k)
      result.mesh = split_one_to_four(k == 0 ? mesh : result.mesh, options.max_vertices,
                                      options.cancel, result.parents);
    if (options.levels == 0) result.mesh = mesh;
    result.levels = options.levels;
  }
  result.input_vertices = mesh.positions.size();
  if (options.mode != SubdivisionMode::Auto) result.longest_edge = longest_edge(result.mesh);
  return result;
}

}  // namespace bluenoise
