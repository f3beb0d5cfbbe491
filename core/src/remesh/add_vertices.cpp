// SPDX-License-Identifier: MIT
// Topology-aware vertices: where the samples' dual cannot close, the remesh adds M_sub vertices.
#include <numeric>

#include "remesh_internal.h"

namespace bluenoise::remesh {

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

bool add_vertex(Index v, std::vector<Index>& samples, std::vector<std::uint8_t>& is_sample) {
  if (is_sample[v]) return false;
  is_sample[v] = 1;
  samples.push_back(v);
  return true;
}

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

}  // namespace bluenoise::remesh
