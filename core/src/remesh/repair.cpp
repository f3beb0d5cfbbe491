// SPDX-License-Identifier: MIT
// Local repairs of the dual: flaps, pillows, doubled edges and orphan samples.
#include <algorithm>
#include <unordered_map>
#include <utility>

#include "remesh_internal.h"

namespace bluenoise::remesh {

namespace {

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

}  // namespace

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

}  // namespace bluenoise::remesh
