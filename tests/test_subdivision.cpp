// SPDX-License-Identifier: MIT
#include <gtest/gtest.h>
#include <oneapi/tbb/global_control.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <atomic>
#include <cmath>
#include <map>
#include <numbers>
#include <utility>
#include <vector>

#include "bluenoise/errors.h"
#include "bluenoise/mesh.h"
#include "bluenoise/mesh_topology.h"
#include "bluenoise/shapes.h"
#include "bluenoise/subdivision.h"

namespace bluenoise {
namespace {

/// Distance from p to triangle t of mesh (brute force, for small meshes).
double distance_to_triangle(const TriangleMesh& m, const Triangle& t, const Vec3& p) {
  const Vec3 &a = m.positions[t[0]], &b = m.positions[t[1]], &c = m.positions[t[2]];
  const Vec3 n = (b - a).cross(c - a).normalized();
  const Vec3 q = p - n.dot(p - a) * n;  // projection on the plane
  // Inside test by barycentric signs; else distance to the edges.
  auto inside = [&](const Vec3& u, const Vec3& v) { return n.dot((v - u).cross(q - u)) >= -1e-12; };
  if (inside(a, b) && inside(b, c) && inside(c, a)) return (p - q).norm();
  auto seg = [&](const Vec3& u, const Vec3& v) {
    const double s = std::clamp((p - u).dot(v - u) / (v - u).squaredNorm(), 0.0, 1.0);
    return (p - (u + s * (v - u))).norm();
  };
  return std::min({seg(a, b), seg(b, c), seg(c, a)});
}

double distance_to_mesh(const TriangleMesh& m, const Vec3& p) {
  double best = 1e300;
  for (const auto& t : m.triangles) best = std::min(best, distance_to_triangle(m, t, p));
  return best;
}

/// Every directed edge once, and its reverse once: closed, edge-manifold, consistently oriented.
bool is_closed_and_oriented(const TriangleMesh& m) {
  std::map<std::pair<Index, Index>, int> directed;
  for (const auto& t : m.triangles)
    for (int i = 0; i < 3; ++i) ++directed[{t[i], t[(i + 1) % 3]}];
  for (const auto& [e, count] : directed) {
    if (count != 1) return false;
    auto it = directed.find({e.second, e.first});
    if (it == directed.end() || it->second != 1) return false;
  }
  return true;
}

double max_edge(const TriangleMesh& m) {
  double longest = 0;
  for (const auto& t : m.triangles)
    for (int i = 0; i < 3; ++i)
      longest = std::max(longest, (m.positions[t[i]] - m.positions[t[(i + 1) % 3]]).norm());
  return longest;
}

TEST(Subdivision, UniformOneToFourCountsAndMidpoints) {
  const TriangleMesh cube = make_cube();
  const auto stats = topology_stats(cube);
  const SubdividedMesh sub =
      subdivide_midpoint(cube, {.mode = SubdivisionMode::Uniform, .levels = 1});
  EXPECT_EQ(sub.mesh.triangles.size(), 4 * cube.triangles.size());
  EXPECT_EQ(sub.mesh.positions.size(), cube.positions.size() + stats.edges);
  // The input's vertices come first, unchanged.
  for (std::size_t v = 0; v < cube.positions.size(); ++v)
    EXPECT_EQ(sub.mesh.positions[v], cube.positions[v]);
  EXPECT_NEAR(surface_area(sub.mesh), surface_area(cube), 1e-12);
  EXPECT_TRUE(is_closed_and_oriented(sub.mesh));
  EXPECT_EQ(sub.levels, 1);
}

/// The sequential 1-to-4 split with a map from vertex pair to midpoint: the reference order
/// (edges (a, b), (b, c), (c, a) of each triangle in turn, each new edge numbered when met).
SubdividedMesh reference_one_to_four(const TriangleMesh& mesh, int levels) {
  SubdividedMesh r;
  r.mesh = mesh;
  for (int k = 0; k < levels; ++k) {
    TriangleMesh out;
    out.positions = r.mesh.positions;
    std::map<std::pair<Index, Index>, Index> midpoint;
    auto mid = [&](Index a, Index b) {
      const auto key = std::minmax(a, b);
      auto [it, inserted] = midpoint.try_emplace({key.first, key.second}, 0);
      if (inserted) {
        it->second = static_cast<Index>(out.positions.size());
        out.positions.push_back(0.5 * (r.mesh.positions[a] + r.mesh.positions[b]));
        r.parents.push_back({a, b});
      }
      return it->second;
    };
    for (const auto& [a, b, c] : r.mesh.triangles) {
      const Index ab = mid(a, b), bc = mid(b, c), ca = mid(c, a);
      out.triangles.push_back({a, ab, ca});
      out.triangles.push_back({ab, b, bc});
      out.triangles.push_back({ca, bc, c});
      out.triangles.push_back({ab, bc, ca});
    }
    r.mesh = std::move(out);
  }
  return r;
}

void expect_same(const SubdividedMesh& a, const SubdividedMesh& b) {
  ASSERT_EQ(a.mesh.positions.size(), b.mesh.positions.size());
  ASSERT_EQ(a.mesh.triangles.size(), b.mesh.triangles.size());
  for (std::size_t v = 0; v < a.mesh.positions.size(); ++v)
    ASSERT_EQ(a.mesh.positions[v], b.mesh.positions[v]) << "vertex " << v;
  for (std::size_t t = 0; t < a.mesh.triangles.size(); ++t)
    ASSERT_EQ(a.mesh.triangles[t], b.mesh.triangles[t]) << "triangle " << t;
  ASSERT_EQ(a.parents, b.parents);
}

TEST(Subdivision, UniformNumbersVerticesInSequentialFirstEncounterOrder) {
  // A closed shape, one with boundaries (the bracket's holes are closed; an open strip is not).
  TriangleMesh strip;
  for (int i = 0; i < 6; ++i) {
    strip.positions.push_back(Vec3(i, 0, 0));
    strip.positions.push_back(Vec3(i, 1, 0.1 * i));
  }
  for (Index i = 0; i + 1 < 6; ++i)
    strip.triangles.insert(strip.triangles.end(),
                           {{2 * i, 2 * i + 2, 2 * i + 1}, {2 * i + 1, 2 * i + 2, 2 * i + 3}});
  for (const TriangleMesh& mesh : {make_shape("bracket"), make_shape("torus"), strip})
    for (int levels : {1, 2, 3}) {
      SCOPED_TRACE(levels);
      expect_same(subdivide_midpoint(mesh, {.mode = SubdivisionMode::Uniform, .levels = levels}),
                  reference_one_to_four(mesh, levels));
    }
}

TEST(Subdivision, OutputDoesNotDependOnThreadCount) {
  const TriangleMesh mesh = make_shape("bracket");
  const double h = 0.008 * bounding_box(mesh.positions).diagonal();
  for (const SubdivisionOptions& options :
       {SubdivisionOptions{.mode = SubdivisionMode::Uniform, .levels = 4},
        SubdivisionOptions{.mode = SubdivisionMode::Auto, .max_edge_length = h}}) {
    SubdividedMesh one, two;
    {
      const tbb::global_control c(tbb::global_control::max_allowed_parallelism, 1);
      one = subdivide_midpoint(mesh, options);
    }
    {
      const tbb::global_control c(tbb::global_control::max_allowed_parallelism, 2);
      two = subdivide_midpoint(mesh, options);
    }
    ASSERT_GT(one.mesh.positions.size(), 40000u);  // large enough to be split into tasks
    expect_same(one, two);
  }
}

TEST(Subdivision, LongestEdgeIsTheLongestEdgeOfTheResult) {
  const TriangleMesh mesh = make_shape("bracket");
  const double h = 0.03 * bounding_box(mesh.positions).diagonal();
  for (const SubdivisionOptions& options :
       {SubdivisionOptions{.mode = SubdivisionMode::Uniform, .levels = 1},
        SubdivisionOptions{.mode = SubdivisionMode::Auto, .max_edge_length = h}}) {
    const SubdividedMesh sub = subdivide_midpoint(mesh, options);
    double longest = 0.0;
    for (const Triangle& t : sub.mesh.triangles)
      for (int i = 0; i < 3; ++i)
        longest = std::max(longest,
                           (sub.mesh.positions[t[(i + 1) % 3]] - sub.mesh.positions[t[i]]).norm());
    EXPECT_EQ(sub.longest_edge, longest);
  }
}

namespace {

void expect_adjacency_matches_brute_force(const TriangleMesh& m) {
  const VertexAdjacency adjacency(m);
  std::vector<std::vector<Index>> neighbors(m.positions.size()), triangles(m.positions.size());
  for (std::size_t t = 0; t < m.triangles.size(); ++t)
    for (int i = 0; i < 3; ++i) {
      triangles[m.triangles[t][i]].push_back(static_cast<Index>(t));
      for (int j = 0; j < 3; ++j)
        if (j != i) neighbors[m.triangles[t][i]].push_back(m.triangles[t][j]);
    }
  ASSERT_EQ(adjacency.vertex_count(), m.positions.size());
  for (Index v = 0; v < m.positions.size(); ++v) {
    std::sort(neighbors[v].begin(), neighbors[v].end());
    neighbors[v].erase(std::unique(neighbors[v].begin(), neighbors[v].end()), neighbors[v].end());
    const auto n = adjacency.neighbors(v);
    ASSERT_EQ(std::vector<Index>(n.begin(), n.end()), neighbors[v]) << "vertex " << v;
    const auto t = adjacency.triangles(v);
    ASSERT_EQ(std::vector<Index>(t.begin(), t.end()), triangles[v]) << "vertex " << v;
    for (Index tri : t) {  // (v, j, k) is the triangle itself, rotated
      const auto [j, k] = opposite_edge(m, v, tri);
      const Triangle& corners = m.triangles[tri];
      const bool rotation = (corners == Triangle{v, j, k}) || (corners == Triangle{j, k, v}) ||
                            (corners == Triangle{k, v, j});
      ASSERT_TRUE(rotation) << "vertex " << v << ", triangle " << tri;
    }
  }
}

}  // namespace

TEST(VertexAdjacency, MatchesABruteForceScanOfTheTriangles) {
  expect_adjacency_matches_brute_force(
      subdivide_midpoint(make_shape("bracket"), {.mode = SubdivisionMode::Uniform, .levels = 2})
          .mesh);
}

// Vertices with more neighbours than triangles plus one (bowties: two triangles meeting at a
// vertex), many of them, before and after a manifold grid.
TEST(VertexAdjacency, MatchesABruteForceScanOnBowtiesBesideAGrid) {
  auto add_bowties = [](TriangleMesh& m, int count) {
    for (int i = 0; i < count; ++i) {
      const auto c = static_cast<Index>(m.positions.size());
      const double x = 3.0 * i;
      m.positions.emplace_back(x, 0.0, 5.0);
      for (const double dx : {-1.0, 1.0}) {
        m.positions.emplace_back(x + dx, -1.0, 5.0);
        m.positions.emplace_back(x + dx, 1.0, 5.0);
      }
      m.triangles.push_back({c, c + 1, c + 2});
      m.triangles.push_back({c, c + 4, c + 3});
    }
  };
  auto add_grid = [](TriangleMesh& m, int side) {
    const auto base = static_cast<Index>(m.positions.size());
    auto at = [&](int x, int y) { return base + static_cast<Index>(side * y + x); };
    for (int y = 0; y < side; ++y)
      for (int x = 0; x < side; ++x) m.positions.emplace_back(x, y, 0.0);
    for (int y = 0; y + 1 < side; ++y)
      for (int x = 0; x + 1 < side; ++x) {
        m.triangles.push_back({at(x, y), at(x + 1, y), at(x + 1, y + 1)});
        m.triangles.push_back({at(x, y), at(x + 1, y + 1), at(x, y + 1)});
      }
  };
  TriangleMesh first, second;
  add_bowties(first, 4000);
  add_grid(first, 100);
  add_grid(second, 100);
  add_bowties(second, 4000);
  expect_adjacency_matches_brute_force(first);
  expect_adjacency_matches_brute_force(second);
}

// Boundary fans, a flipped triangle, an edge shared by three triangles, a vertex whose fans touch
// only at it, an unreferenced vertex and a vertex of 24 triangles.
TEST(VertexAdjacency, MatchesABruteForceScanOnOpenAndNonManifoldMeshes) {
  TriangleMesh m;
  for (int y = 0; y < 4; ++y)
    for (int x = 0; x < 4; ++x) m.positions.emplace_back(x, y, 0.0);
  auto at = [](int x, int y) { return static_cast<Index>(4 * y + x); };
  for (int y = 0; y < 3; ++y)
    for (int x = 0; x < 3; ++x) {
      m.triangles.push_back({at(x, y), at(x + 1, y), at(x + 1, y + 1)});
      m.triangles.push_back({at(x, y), at(x + 1, y + 1), at(x, y + 1)});
    }
  std::swap(m.triangles[7][1], m.triangles[7][2]);  // flipped
  m.positions.emplace_back(1.5, 0.5, 1.0);          // 16: a fin on edge (5, 6)
  m.triangles.push_back({at(1, 1), at(2, 1), 16});
  m.positions.emplace_back(4.0, 4.0, 0.0);  // 17, 18: a fan touching the grid only at (3, 3)
  m.positions.emplace_back(4.0, 3.0, 0.0);
  m.triangles.push_back({at(3, 3), 17, 18});
  m.positions.emplace_back(9.0, 9.0, 9.0);                  // 19: unreferenced
  const auto hub = static_cast<Index>(m.positions.size());  // 20: 24 triangles, a closed fan
  m.positions.emplace_back(0.0, 0.0, -5.0);
  for (int i = 0; i < 24; ++i) {
    const double a = 2.0 * std::numbers::pi * i / 24.0;
    m.positions.emplace_back(std::cos(a), std::sin(a), -5.0);
  }
  for (Index i = 0; i < 24; ++i) m.triangles.push_back({hub, hub + 1 + i, hub + 1 + (i + 1) % 24});
  expect_adjacency_matches_brute_force(m);
}

TEST(Subdivision, UniformLevelsMultiplyFaces) {
  const TriangleMesh sphere = make_icosphere(1);
  for (int k = 0; k <= 3; ++k) {
    const auto sub = subdivide_midpoint(sphere, {.mode = SubdivisionMode::Uniform, .levels = k});
    EXPECT_EQ(sub.mesh.triangles.size(), sphere.triangles.size() << (2 * k));
    EXPECT_EQ(topology_stats(sub.mesh).genus, 0);
  }
}

TEST(Subdivision, AutoBoundsEveryEdgeAndStaysOnTheSurface) {
  for (const std::string name : {"cube", "cylinder", "plate2", "bracket"}) {
    const TriangleMesh input = make_shape(name);
    const double h = 0.05 * bounding_box(input.positions).diagonal();
    const SubdividedMesh sub =
        subdivide_midpoint(input, {.mode = SubdivisionMode::Auto, .max_edge_length = h});
    EXPECT_LE(max_edge(sub.mesh), h) << name;
    EXPECT_LE(sub.longest_edge, h) << name;
    EXPECT_GT(sub.mesh.positions.size(), input.positions.size()) << name;
    EXPECT_NEAR(surface_area(sub.mesh), surface_area(input), 1e-9 * surface_area(input)) << name;
    EXPECT_TRUE(is_closed_and_oriented(sub.mesh)) << name;
    EXPECT_EQ(topology_stats(sub.mesh).genus, topology_stats(input).genus) << name;
    // Midpoints lie on the input's faces: feature geometry is preserved exactly.
    for (std::size_t v = input.positions.size(); v < sub.mesh.positions.size(); v += 7)
      ASSERT_LT(distance_to_mesh(input, sub.mesh.positions[v]), 1e-12) << name << " vertex " << v;
  }
}

TEST(Subdivision, AutoIsDeterministic) {
  const TriangleMesh input = make_shape("bracket");
  const SubdivisionOptions o{.mode = SubdivisionMode::Auto, .max_edge_length = 0.03};
  const auto a = subdivide_midpoint(input, o), b = subdivide_midpoint(input, o);
  EXPECT_EQ(a.mesh.positions, b.mesh.positions);
  EXPECT_EQ(a.mesh.triangles, b.mesh.triangles);
}

TEST(Subdivision, RefusesToExceedTheVertexLimit) {
  const TriangleMesh cube = make_cube();
  EXPECT_THROW(
      (void)subdivide_midpoint(
          cube, {.mode = SubdivisionMode::Auto, .max_edge_length = 1e-3, .max_vertices = 10'000}),
      Error);
  EXPECT_THROW(
      (void)subdivide_midpoint(cube, {.mode = SubdivisionMode::Auto, .max_edge_length = 0.0}),
      Error);
}

// The service cancels a job on drain or timeout; subdivision of a large M_sub must notice.
TEST(Subdivision, RaisedCancelFlagStopsBothModes) {
  const TriangleMesh cube = make_cube();
  const std::atomic<bool> raised{true};
  EXPECT_THROW((void)subdivide_midpoint(cube, {.mode = SubdivisionMode::Auto,
                                               .max_edge_length = 0.01,
                                               .cancel = CancelFlag{&raised}}),
               Cancelled);
  EXPECT_THROW((void)subdivide_midpoint(
                   cube, {.mode = SubdivisionMode::Uniform, .levels = 7, .cancel = {&raised}}),
               Cancelled);
  const std::atomic<bool> lowered{false};
  EXPECT_NO_THROW((void)subdivide_midpoint(
      cube,
      {.mode = SubdivisionMode::Auto, .max_edge_length = 0.05, .cancel = CancelFlag{&lowered}}));
}

}  // namespace
}  // namespace bluenoise
