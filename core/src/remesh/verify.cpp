// SPDX-License-Identifier: MIT
// The checks every returned remesh passes (also counted by measure_remesh).
#include <algorithm>
#include <numeric>
#include <unordered_map>

#include "remesh_internal.h"

namespace bluenoise::remesh {

Defects find_defects(const TriangleMesh& mesh, std::vector<std::uint8_t>* at) {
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

std::string verify(const TriangleMesh& mesh, const TopologyStats& reference,
                   bool allow_degenerate) {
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

}  // namespace bluenoise::remesh
