// SPDX-License-Identifier: MIT
#include "bluenoise/subdivision.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <string>
#include <utility>

#include "bluenoise/errors.h"

namespace bluenoise {
namespace {

constexpr std::int64_t kNoTwin = -1;

[[noreturn]] void throw_too_large(std::size_t limit) {
  throw Error(ErrorCode::Usage, "midpoint subdivision would exceed the limit of " +
                                    std::to_string(limit) +
                                    " M_sub vertices; lower the sample count or the subdivision");
}

/// Triangle soup with half-edge twins: half-edge 3t+i runs from corner i to corner i+1 of t.
/// Splitting an edge at its midpoint replaces each of its (one or two) triangles by two.
class EdgeSplitter {
 public:
  EdgeSplitter(const TriangleMesh& mesh, std::size_t max_vertices)
      : positions_(mesh.positions), max_vertices_(max_vertices) {
    corners_.reserve(mesh.triangles.size() * 3);
    for (const Triangle& t : mesh.triangles) corners_.insert(corners_.end(), t.begin(), t.end());
    twins_.assign(corners_.size(), kNoTwin);
    // Pair half-edges a->b and b->a by sorting (min, max, half-edge).
    struct Key {
      Index lo, hi;
      std::uint32_t h;
      bool operator<(const Key& o) const {
        return lo != o.lo ? lo < o.lo : hi != o.hi ? hi < o.hi : h < o.h;
      }
    };
    std::vector<Key> keys(corners_.size());
    for (std::size_t h = 0; h < corners_.size(); ++h) {
      const Index a = from(h), b = to(h);
      keys[h] = {std::min(a, b), std::max(a, b), static_cast<std::uint32_t>(h)};
    }
    std::sort(keys.begin(), keys.end());
    for (std::size_t i = 0; i + 1 < keys.size(); ++i) {
      const Key &k = keys[i], &l = keys[i + 1];
      // Exactly two half-edges in opposite directions (repair_mesh guarantees manifold edges).
      if (k.lo == l.lo && k.hi == l.hi && from(k.h) != from(l.h) &&
          (i + 2 == keys.size() || keys[i + 2].lo != k.lo || keys[i + 2].hi != k.hi)) {
        link(k.h, l.h);
        ++i;
      }
    }
  }

  [[nodiscard]] std::size_t half_edges() const { return corners_.size(); }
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
    const std::int64_t g = twins_[h];
    const std::size_t t_new = split_side(h, m, touched);
    if (g == kNoTwin) return;
    const auto gs = static_cast<std::size_t>(g);
    const std::size_t s_new = split_side(gs, m, touched);
    // Pair the halves of the split edge: (a->m | m->a) and (m->b | b->m).
    link(h, 3 * s_new);
    link(3 * t_new, gs);
  }

  std::vector<std::array<Index, 2>> take_parents() { return std::move(parents_); }

  TriangleMesh take_mesh() {
    TriangleMesh out;
    out.positions = std::move(positions_);
    out.triangles.resize(corners_.size() / 3);
    for (std::size_t t = 0; t < out.triangles.size(); ++t)
      out.triangles[t] = {corners_[3 * t], corners_[3 * t + 1], corners_[3 * t + 2]};
    return out;
  }

 private:
  [[nodiscard]] static std::size_t next(std::size_t h) { return h - h % 3 + (h % 3 + 1) % 3; }
  [[nodiscard]] Index from(std::size_t h) const { return corners_[h]; }
  [[nodiscard]] Index to(std::size_t h) const { return corners_[next(h)]; }
  void link(std::size_t h, std::size_t g) {
    twins_[h] = static_cast<std::int64_t>(g);
    twins_[g] = static_cast<std::int64_t>(h);
  }

  // Triangle (a, b, c) with h = a->b becomes (a, m, c); a new triangle (m, b, c) is appended.
  // Returns the new triangle's index. The twins across the split edge are left for the caller.
  template <class Touched>
  std::size_t split_side(std::size_t h, Index m, Touched&& touched) {
    const std::size_t t = h / 3, hb = next(h), hc = next(hb);
    const Index b = corners_[hb], c = corners_[hc];
    const std::size_t t_new = corners_.size() / 3;
    corners_.insert(corners_.end(), {m, b, c});
    twins_.insert(twins_.end(), {kNoTwin, kNoTwin, kNoTwin});
    const std::int64_t bc_twin = twins_[hb];
    corners_[hb] = m;                 // t is now (a, m, c): hb runs m->c
    twins_[3 * t_new + 1] = bc_twin;  // b->c moved to the new triangle
    if (bc_twin != kNoTwin)
      twins_[static_cast<std::size_t>(bc_twin)] = static_cast<std::int64_t>(3 * t_new + 1);
    link(hb, 3 * t_new + 2);  // m->c | c->m
    twins_[h] = kNoTwin;
    touched(h);              // a->m
    touched(hb);             // m->c
    touched(3 * t_new);      // m->b
    touched(3 * t_new + 1);  // b->c (moved)
    (void)t;
    return t_new;
  }

  std::vector<Vec3> positions_;
  std::vector<std::array<Index, 2>> parents_;
  std::vector<Index> corners_;
  std::vector<std::int64_t> twins_;
  std::size_t max_vertices_;
};

/// Longest-edge-first bisection until every edge is at most h. Edges wait in buckets of
/// quarter octaves of length (2^(b/4) h), so "longest first" holds to within a factor 1.19
/// at O(1) per edge; within a bucket, last in first out.
void subdivide_to_length(const TriangleMesh& mesh, double h, std::size_t max_vertices,
                         const CancelFlag& cancel, SubdividedMesh& result) {
  EdgeSplitter splitter(mesh, max_vertices);
  struct Entry {
    double length;
    std::size_t half_edge;
  };
  std::vector<std::vector<Entry>> buckets;
  std::size_t top = 0;  // no bucket above this one holds entries
  auto push = [&](std::size_t e) {
    const double len = splitter.length(e);
    if (!(len > h)) return;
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
}

/// One uniform 1-to-4 split: a midpoint on every edge, four triangles per triangle.
TriangleMesh split_one_to_four(const TriangleMesh& mesh, std::size_t max_vertices,
                               const CancelFlag& cancel,
                               std::vector<std::array<Index, 2>>& parents) {
  TriangleMesh out;
  out.positions = mesh.positions;
  std::map<std::pair<Index, Index>, Index> midpoint;
  auto mid = [&](Index a, Index b) {
    const auto key = std::minmax(a, b);
    auto [it, inserted] = midpoint.try_emplace({key.first, key.second}, 0);
    if (inserted) {
      if (out.positions.size() >= max_vertices) throw_too_large(max_vertices);
      it->second = static_cast<Index>(out.positions.size());
      out.positions.push_back(0.5 * (mesh.positions[a] + mesh.positions[b]));
      parents.push_back({a, b});
    }
    return it->second;
  };
  out.triangles.reserve(mesh.triangles.size() * 4);
  std::size_t done = 0;
  for (const auto& [a, b, c] : mesh.triangles) {
    if ((++done & 4095u) == 0) cancel.check();
    const Index ab = mid(a, b), bc = mid(b, c), ca = mid(c, a);
    out.triangles.push_back({a, ab, ca});
    out.triangles.push_back({ab, b, bc});
    out.triangles.push_back({ca, bc, c});
    out.triangles.push_back({ab, bc, ca});
  }
  return out;
}

double longest_edge(const TriangleMesh& mesh) {
  double longest = 0.0;
  for (const auto& t : mesh.triangles)
    for (int i = 0; i < 3; ++i)
      longest = std::max(longest, (mesh.positions[t[i]] - mesh.positions[t[(i + 1) % 3]]).norm());
  return longest;
}

}  // namespace

SubdividedMesh subdivide_midpoint(const TriangleMesh& mesh, const SubdivisionOptions& options) {
  SubdividedMesh result;
  if (options.mode == SubdivisionMode::Auto) {
    if (!(options.max_edge_length > 0.0) || !std::isfinite(options.max_edge_length))
      throw Error(ErrorCode::Usage, "subdivision: max_edge_length must be a positive length");
    subdivide_to_length(mesh, options.max_edge_length, options.max_vertices, options.cancel,
                        result);
  } else {
    if (options.levels < 0) throw Error(ErrorCode::Usage, "subdivision levels must be >= 0");
    result.mesh = mesh;
    for (int k = 0; k < options.levels; ++k)
      result.mesh =
          split_one_to_four(result.mesh, options.max_vertices, options.cancel, result.parents);
    result.levels = options.levels;
  }
  result.input_vertices = mesh.positions.size();
  result.longest_edge = longest_edge(result.mesh);
  return result;
}

}  // namespace bluenoise
