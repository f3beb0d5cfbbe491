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

}  // namespace
}  // namespace bluenoise
