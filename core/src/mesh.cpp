// SPDX-License-Identifier: MIT
// Geometric helpers and topological statistics of indexed triangle meshes.
#include "bluenoise/mesh.h"

#include <oneapi/tbb/blocked_range.h>
#include <oneapi/tbb/parallel_for.h>
#include <oneapi/tbb/parallel_sort.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <numeric>
#include <utility>
#include <vector>

#include "detail/mesh_tables.h"

namespace bluenoise {

namespace {

constexpr std::int64_t kNone = -1;

using detail::EdgeTable;
using detail::UnionFind;

/// Counts boundary loops by walking boundary half-edges around each vertex's fan; this resolves
/// loops pinched at one vertex. Needs an edge-manifold, consistently oriented mesh.
/// `twin[c]` is the opposite corner across c's edge, or kNone on the boundary.
/// Returns kNone when the walk finds the mesh is not in that state.
std::int64_t walk_boundary_loops(const TriangleMesh& mesh, const std::vector<std::int64_t>& twin) {
  const auto& tris = mesh.triangles;
  const std::size_t nc = twin.size();
  std::vector<bool> visited(nc, false);
  std::int64_t loops = 0;
  for (std::size_t start = 0; start < nc; ++start) {
    if (twin[start] != kNone || visited[start]) continue;
    ++loops;
    std::size_t h = start;
    while (!visited[h]) {
      visited[h] = true;
      // Rotate around the head vertex of h until the next boundary half-edge out of it.
      std::size_t c = 3 * (h / 3) + (h % 3 + 1) % 3;  // corner leaving the head vertex, same face
      std::size_t steps = 0;
      while (twin[c] != kNone) {
        const auto t = static_cast<std::size_t>(twin[c]);  // runs into the head vertex
        c = 3 * (t / 3) + (t % 3 + 1) % 3;
        if (++steps > tris.size()) return kNone;
      }
      h = c;
    }
    if (h != start) return kNone;  // entered a cycle elsewhere: not a permutation
  }
  return loops;
}

}  // namespace

double triangle_area(const TriangleMesh& mesh, std::size_t t) {
  const auto& tri = mesh.triangles[t];
  const Vec3& a = mesh.positions[tri[0]];
  return 0.5 * (mesh.positions[tri[1]] - a).cross(mesh.positions[tri[2]] - a).norm();
}

Vec3 triangle_normal(const TriangleMesh& mesh, std::size_t t) {
  const auto& tri = mesh.triangles[t];
  const Vec3& a = mesh.positions[tri[0]];
  const Vec3 n = (mesh.positions[tri[1]] - a).cross(mesh.positions[tri[2]] - a);
  const double len = n.norm();
  return len > 0.0 ? Vec3(n / len) : Vec3::Zero();
}

double surface_area(const TriangleMesh& mesh) {
  double area = 0.0;
  for (std::size_t t = 0; t < mesh.triangles.size(); ++t) area += triangle_area(mesh, t);
  return area;
}

BoundingBox bounding_box(const std::vector<Vec3>& points) {
  BoundingBox box;
  if (points.empty()) return box;
  box.min = box.max = points.front();
  for (const Vec3& p : points) {
    box.min = box.min.cwiseMin(p);
    box.max = box.max.cwiseMax(p);
  }
  return box;
}

namespace {
/// Spreads the low 21 bits of x to every third bit (Morton interleaving).
std::uint64_t spread_bits(std::uint64_t x) {
  x &= 0x1fffff;
  x = (x | x << 32) & 0x1f00000000ffffULL;
  x = (x | x << 16) & 0x1f0000ff0000ffULL;
  x = (x | x << 8) & 0x100f00f00f00f00fULL;
  x = (x | x << 4) & 0x10c30c30c30c30c3ULL;
  x = (x | x << 2) & 0x1249249249249249ULL;
  return x;
}
}  // namespace

std::vector<Index> z_order(const std::vector<Vec3>& points, double cell) {
  const BoundingBox box = bounding_box(points);
  const double size = std::max({cell, (box.max - box.min).maxCoeff() / double(1 << 21), 1e-300});
  std::vector<std::pair<std::uint64_t, Index>> keyed(points.size());
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, points.size(), 4096), [&](const auto& r) {
    for (std::size_t v = r.begin(); v != r.end(); ++v) {
      std::uint64_t code = 0;
      for (int a = 0; a < 3; ++a) {
        const double c = std::floor((points[v][a] - box.min[a]) / size);
        code |= spread_bits(static_cast<std::uint64_t>(std::clamp(c, 0.0, double(0x1fffff)))) << a;
      }
      keyed[v] = {code, static_cast<Index>(v)};
    }
  });
  tbb::parallel_sort(keyed.begin(), keyed.end());  // the keys are distinct: one result
  std::vector<Index> order(points.size());
  for (std::size_t i = 0; i < order.size(); ++i) order[i] = keyed[i].second;
  return order;
}

std::vector<Index> reorder_along_z_curve(TriangleMesh& mesh, double cell) {
  const std::size_t nv = mesh.positions.size();
  std::vector<Index> order = z_order(mesh.positions, cell);
  std::vector<Index> new_index(nv);
  std::vector<Vec3> positions(nv);
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, nv, 8192), [&](const auto& r) {
    for (std::size_t i = r.begin(); i != r.end(); ++i) {
      new_index[order[i]] = static_cast<Index>(i);
      positions[i] = mesh.positions[order[i]];
    }
  });
  mesh.positions = std::move(positions);
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, mesh.triangles.size(), 8192),
                    [&](const auto& r) {
                      for (std::size_t t = r.begin(); t != r.end(); ++t)
                        for (Index& v : mesh.triangles[t]) v = new_index[v];
                    });
  return order;
}

std::vector<Vec3> vertex_normals(const TriangleMesh& mesh) {
  std::vector<Vec3> normals(mesh.positions.size(), Vec3::Zero());
  for (const auto& tri : mesh.triangles) {
    const Vec3& a = mesh.positions[tri[0]];
    // The cross product's length is twice the area: this is the area weighting.
    const Vec3 n = (mesh.positions[tri[1]] - a).cross(mesh.positions[tri[2]] - a);
    for (Index v : tri) normals[v] += n;
  }
  for (Vec3& n : normals) {
    const double len = n.norm();
    n = len > 0.0 ? Vec3(n / len) : Vec3::Zero();
  }
  return normals;
}

TopologyStats topology_stats(const TriangleMesh& mesh) {
  TopologyStats stats;
  const auto& tris = mesh.triangles;
  const std::size_t nv = mesh.positions.size();
  stats.faces = tris.size();

  std::vector<bool> referenced(nv, false);
  for (const auto& t : tris)
    for (Index v : t) referenced[v] = true;
  stats.vertices = static_cast<std::size_t>(std::count(referenced.begin(), referenced.end(), true));

  const EdgeTable table = detail::build_edge_table(mesh.triangles, mesh.positions.size());
  const std::size_t groups = table.group_begin.size() - 1;
  stats.edges = groups;
  std::vector<std::int64_t> twin(3 * tris.size(), kNone);
  bool can_walk = true;
  auto tail = [&](std::uint32_t c) { return tris[c / 3][c % 3]; };
  for (std::size_t g = 0; g < groups; ++g) {
    const std::size_t size = table.group_begin[g + 1] - table.group_begin[g];
    if (size > 2) {
      ++stats.nonmanifold_edges;
      can_walk = false;
    } else if (size == 2) {
      const std::uint32_t a = table.corners[table.group_begin[g]];
      const std::uint32_t b = table.corners[table.group_begin[g] + 1];
      if (tail(a) == tail(b)) can_walk = false;  // both faces run the edge the same way
      twin[a] = b;
      twin[b] = a;
    }
  }

  std::int64_t loops = can_walk ? walk_boundary_loops(mesh, twin) : kNone;
  if (loops == kNone) {
    // Non-manifold or inconsistently oriented: connected components of the boundary edges.
    UnionFind uf(nv);
    std::vector<bool> on_boundary(nv, false);
    for (std::size_t g = 0; g < groups; ++g) {
      if (table.group_begin[g + 1] - table.group_begin[g] != 1) continue;
      const std::uint32_t c = table.corners[table.group_begin[g]];
      const Index a = tris[c / 3][c % 3];
      const Index b = tris[c / 3][(c % 3 + 1) % 3];
      on_boundary[a] = on_boundary[b] = true;
      uf.unite(a, b);
    }
    loops = 0;
    for (std::size_t v = 0; v < nv; ++v)
      if (on_boundary[v] && uf.find(v) == v) ++loops;
  }
  stats.boundary_loops = static_cast<std::size_t>(loops);

  UnionFind uf(nv);
  for (const auto& t : tris) {
    uf.unite(t[0], t[1]);
    uf.unite(t[0], t[2]);
  }
  for (std::size_t v = 0; v < nv; ++v)
    if (referenced[v] && uf.find(v) == v) ++stats.components;

  stats.euler_characteristic = static_cast<long>(stats.vertices) - static_cast<long>(stats.edges) +
                               static_cast<long>(stats.faces);
  stats.genus = (2 * static_cast<long>(stats.components) - static_cast<long>(stats.boundary_loops) -
                 stats.euler_characteristic) /
                2;
  return stats;
}

}  // namespace bluenoise
