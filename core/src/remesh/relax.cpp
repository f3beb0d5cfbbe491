// SPDX-License-Identifier: MIT
// Tangential relaxation of the remesh on M_sub (opt-in: TriangulationOptions::relax_iterations).
#include <numbers>
#include <utility>

#include "../triangle_tree.h"
#include "remesh_internal.h"

namespace bluenoise::remesh {

namespace {

using detail::TriangleTree;

/// A relaxation move is undone when the vertex's old position (on the surface) ends up further
/// than this times the mean length of its edges from its new triangles. Without it, 1 pass on
/// camelhead at N = 2000 took the Hausdorff distance from 0.58% to 1.22% of the diagonal (5
/// passes: 1.92%): Lloyd steps pull tips and ridges in. 0.05 keeps it at 0.60% (bunny: 1.11 ->
/// 0.74%, spot 0.81 -> 0.67%) for a mean Q of 0.864 against 0.872; 0.02 costs Q 0.847 for no
/// further gain, 0.1 keeps 0.78%.
constexpr double kMaxRelaxDeviation = 0.05;

/// One Gauss-Seidel pass of tangential Lloyd relaxation over the free vertices of `mesh`, in
/// index order (deterministic): each moves to the area-weighted centroid of its triangles'
/// centroids, within its tangent plane, and then onto the nearest point of `surface`.
/// A move is kept only when none of the vertex's triangles turns by more than 30 degrees, their
/// smallest angle stays at least min(its old value, 20 degrees) and they pass within
/// kMaxRelaxDeviation edge lengths of the old position. Marks the vertices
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
    double new_min = kInf, to_old = kInf, edges = 0.0;
    for (std::size_t i = 0; keep && i < faces[v].size(); ++i) {
      const Triangle& t = mesh.triangles[faces[v][i]];
      keep = unit_normal(p[t[0]], p[t[1]], p[t[2]]).dot(old_normals[i]) >= kCosMaxTurn;
      new_min = std::min(new_min, smallest_angle(p[t[0]], p[t[1]], p[t[2]]));
      to_old = std::min(to_old,
                        (detail::closest_on_triangle(old, p[t[0]], p[t[1]], p[t[2]]) - old).norm());
      for (Index w : t)
        if (w != v) edges += (p[w] - p[v]).norm();
    }
    // The old position lies on the surface: the new fan must pass near it, so a tip or a ridge
    // is not pulled in (faces[v].size() triangles hold 2 * size() edge ends of v).
    const double mean_edge = edges / (2.0 * static_cast<double>(faces[v].size()));
    if (keep && to_old > kMaxRelaxDeviation * mean_edge) keep = false;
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

}  // namespace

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
      FlipResult flipped = flip_edges(mesh, feature_edges, cos_flip, options.cancel);
      stats.flips += flipped.flips;
      feature_edges = std::move(flipped.feature_edges);
    }
    if (kept == 0) break;
  }
  stats.relaxed_vertices = static_cast<std::size_t>(std::count(moved.begin(), moved.end(), 1));
}

}  // namespace bluenoise::remesh
