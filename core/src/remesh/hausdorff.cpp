// SPDX-License-Identifier: MIT
// measure_remesh(): topology, defects, triangle quality, the sampled Hausdorff distance and the
// orientation of a remesh against its input.
#include <oneapi/tbb/blocked_range.h>
#include <oneapi/tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <numbers>
#include <numeric>
#include <vector>

#include "../triangle_tree.h"
#include "bluenoise/triangulation.h"
#include "remesh_internal.h"

namespace bluenoise {

namespace {

using detail::TriangleTree;
using remesh::Defects;
using remesh::find_defects;
using remesh::kInf;
using remesh::smallest_angle;
using remesh::triangle_quality;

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
