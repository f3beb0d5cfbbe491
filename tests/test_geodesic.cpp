// SPDX-License-Identifier: MIT
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "bluenoise/geodesic.h"
#include "bluenoise/mesh_topology.h"
#include "bluenoise/shapes.h"
#include "bluenoise/subdivision.h"

namespace bluenoise {
namespace {

/// A flat n x n grid on [0,1]^2 with alternating diagonals (a mildly anisotropic mesh).
TriangleMesh make_grid(int n) {
  TriangleMesh m;
  for (int j = 0; j <= n; ++j)
    for (int i = 0; i <= n; ++i) m.positions.emplace_back(double(i) / n, double(j) / n, 0.0);
  auto id = [n](int i, int j) { return static_cast<Index>(j * (n + 1) + i); };
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < n; ++i) {
      const Index a = id(i, j), b = id(i + 1, j), c = id(i + 1, j + 1), d = id(i, j + 1);
      if ((i + j) % 2 == 0) {
        m.triangles.push_back({a, b, c});
        m.triangles.push_back({a, c, d});
      } else {
        m.triangles.push_back({a, b, d});
        m.triangles.push_back({b, c, d});
      }
    }
  return m;
}

struct Errors {
  double max_relative = 0;
  double mean_relative = 0;
};

Errors flat_errors(Geodesic method) {
  const int n = 60;
  const TriangleMesh grid = make_grid(n);
  const VertexAdjacency adjacency(grid);
  GeodesicSearch search(grid, adjacency, method);
  const Index centre = static_cast<Index>((n / 2) * (n + 1) + n / 2);
  EXPECT_TRUE(search.grow(centre, 0.4));
  Errors e;
  std::size_t counted = 0;
  for (const auto& visit : search.visited()) {
    const double exact = (grid.positions[visit.vertex] - grid.positions[centre]).norm();
    if (exact < 0.1) continue;  // far enough from the source to average over many triangles
    const double rel = (visit.distance - exact) / exact;
    e.max_relative = std::max(e.max_relative, std::abs(rel));
    e.mean_relative += std::abs(rel);
    ++counted;
    EXPECT_LT(visit.distance, 0.4);
  }
  e.mean_relative /= static_cast<double>(counted);
  return e;
}

TEST(Geodesic, FastMarchingIsAccurateOnAPlane) {
  const Errors fmm = flat_errors(Geodesic::Fmm);
  const Errors dijkstra = flat_errors(Geodesic::Dijkstra);
  EXPECT_LT(fmm.max_relative, 0.02);
  EXPECT_LT(fmm.mean_relative, 0.005);
  // Dijkstra on edges overestimates (metrication error); FMM must be clearly better.
  EXPECT_GT(dijkstra.max_relative, 0.05);
  EXPECT_LT(fmm.mean_relative * 4, dijkstra.mean_relative);
}

TEST(Geodesic, DijkstraNeverUnderestimatesAndFmmMatchesGreatCircles) {
  const TriangleMesh sphere = make_icosphere(5);
  const VertexAdjacency adjacency(sphere);
  GeodesicSearch fmm(sphere, adjacency, Geodesic::Fmm);
  GeodesicSearch dijkstra(sphere, adjacency, Geodesic::Dijkstra);
  const Index source = 0;
  ASSERT_TRUE(fmm.grow(source, 1.0));
  ASSERT_TRUE(dijkstra.grow(source, 1.0));
  double worst = 0;
  for (const auto& visit : fmm.visited()) {
    const Vec3& p = sphere.positions[visit.vertex];
    const double exact = std::acos(std::clamp(p.dot(sphere.positions[source]), -1.0, 1.0));
    if (exact > 0.2) worst = std::max(worst, std::abs(visit.distance - exact) / exact);
  }
  EXPECT_LT(worst, 0.03);
  for (const auto& visit : dijkstra.visited()) {
    const Vec3& p = sphere.positions[visit.vertex];
    const double chord = (p - sphere.positions[source]).norm();
    EXPECT_GE(visit.distance, chord - 1e-12);
  }
}

TEST(Geodesic, GrowVisitsInOrderAndStopsAtTheFirstMarkedVertex) {
  const TriangleMesh grid = make_grid(20);
  const VertexAdjacency adjacency(grid);
  GeodesicSearch search(grid, adjacency, Geodesic::Fmm);
  std::vector<std::uint8_t> stop(grid.positions.size(), 0);
  const Index marked = 21 * 10 + 15;  // (0.75, 0.5)
  stop[marked] = 1;
  const Index source = 21 * 10 + 5;  // (0.25, 0.5)
  EXPECT_FALSE(search.grow(source, 2.0, stop.data()));
  const auto visited = search.visited();
  ASSERT_FALSE(visited.empty());
  EXPECT_EQ(visited.back().vertex, marked);
  EXPECT_NEAR(visited.back().distance, 0.5, 1e-9);
  for (std::size_t i = 1; i < visited.size(); ++i)
    EXPECT_LE(visited[i - 1].distance, visited[i].distance);
  // Radius smaller than the distance to the mark: complete, mark not reached.
  EXPECT_TRUE(search.grow(source, 0.45, stop.data()));
  for (const auto& v : search.visited()) EXPECT_NE(v.vertex, marked);
}

TEST(Geodesic, RelaxFieldGivesTheNearestSourceDistance) {
  const TriangleMesh grid = make_grid(24);
  const VertexAdjacency adjacency(grid);
  GeodesicSearch search(grid, adjacency, Geodesic::Dijkstra);
  const std::vector<Index> sources = {0, 300, 624};
  std::vector<double> field(grid.positions.size(), GeodesicSearch::kInfinity);
  search.relax_field(sources, field);
  for (Index v = 0; v < grid.positions.size(); v += 13) {
    double nearest = GeodesicSearch::kInfinity;
    for (Index s : sources) {
      ASSERT_TRUE(search.grow(s, 10.0));
      for (const auto& visit : search.visited())
        if (visit.vertex == v) nearest = std::min(nearest, visit.distance);
    }
    EXPECT_DOUBLE_EQ(field[v], nearest);
  }
}

TEST(Geodesic, SurfaceBallHoldsEveryVertexWithinTheRadiusAndNoFarOnes) {
  // On a plane the geodesic distance is the Euclidean one: the ball of radius r holds every
  // vertex closer than r, and none farther than r + the longest edge.
  const TriangleMesh grid = make_grid(40);
  const VertexAdjacency adjacency(grid);
  GeodesicSearch search(grid, adjacency, Geodesic::Dijkstra);
  const double edge = std::sqrt(2.0) / 40;
  for (Index source : {Index(0), Index(41 * 20 + 20), Index(41 * 5 + 33)}) {
    const double r = 0.23;
    search.ball(source, r);
    std::vector<std::uint8_t> in(grid.positions.size(), 0);
    for (const auto& visit : search.visited()) {
      in[visit.vertex] = 1;
      EXPECT_DOUBLE_EQ(visit.distance,
                       (grid.positions[visit.vertex] - grid.positions[source]).norm());
    }
    for (std::size_t v = 0; v < grid.positions.size(); ++v) {
      const double d = (grid.positions[v] - grid.positions[source]).norm();
      if (d < r) {
        EXPECT_TRUE(in[v]) << v;
      }
      if (d >= r + edge) {
        EXPECT_FALSE(in[v]) << v;
      }
    }
  }
}

TEST(Geodesic, SurfaceBallDoesNotCrossAThinWall) {
  // A plate 0.2 thick. From the top vertex farthest from every wall (rim or hole), the vertex
  // below it is 0.2 away in space but farther than twice the wall distance along the surface:
  // a ball wider than the thickness and short of the walls must not reach it.
  const TriangleMesh plate =
      subdivide_midpoint(make_plate_with_holes(1), {.mode = SubdivisionMode::Uniform, .levels = 3})
          .mesh;
  const VertexAdjacency adjacency(plate);
  const auto& p = plate.positions;
  double longest = 0;
  for (const auto& t : plate.triangles)
    for (int i = 0; i < 3; ++i) longest = std::max(longest, (p[t[i]] - p[t[(i + 1) % 3]]).norm());
  Index top = 0;
  double best = 0;
  for (std::size_t v = 0; v < p.size(); ++v) {
    if (p[v].z() != 0.2) continue;
    double wall = GeodesicSearch::kInfinity;
    for (std::size_t w = 0; w < p.size(); ++w)
      if (p[w].z() > 0.0 && p[w].z() < 0.2) wall = std::min(wall, (p[w] - p[v]).norm());
    if (wall > best) best = wall, top = Index(v);
  }
  Index bottom = 0;
  for (std::size_t v = 0; v < p.size(); ++v)
    if (p[v].z() == 0.0 && (p[v] - p[top]).norm() < (p[bottom] - p[top]).norm()) bottom = Index(v);
  const double radius = best - 2 * longest;
  ASSERT_GT(radius, (p[bottom] - p[top]).norm()) << "the plate is too coarse for this test";
  GeodesicSearch search(plate, adjacency, Geodesic::Fmm);
  search.ball(top, radius);
  EXPECT_GT(search.visited().size(), 10u);
  for (const auto& visit : search.visited()) EXPECT_NE(visit.vertex, bottom);
}

}  // namespace
}  // namespace bluenoise
