// SPDX-License-Identifier: MIT
// Tests of repair_mesh(): each repair on a mesh built to need it, and the manifold/orientation
// invariants on every shared mesh.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <numbers>
#include <set>
#include <string>
#include <vector>

#include "bluenoise/errors.h"
#include "bluenoise/mesh.h"
#include "bluenoise/mesh_io.h"
#include "bluenoise/mesh_repair.h"
#include "test_support.h"

namespace bluenoise {
namespace {

namespace fs = std::filesystem;

/// Unit cube, outward counter-clockwise triangles.
TriangleMesh cube() {
  TriangleMesh m;
  m.positions = {{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0},
                 {0, 0, 1}, {1, 0, 1}, {1, 1, 1}, {0, 1, 1}};
  m.triangles = {{0, 2, 1}, {0, 3, 2}, {4, 5, 6}, {4, 6, 7}, {0, 1, 5}, {0, 5, 4},
                 {3, 7, 6}, {3, 6, 2}, {0, 4, 7}, {0, 7, 3}, {1, 2, 6}, {1, 6, 5}};
  return m;
}

/// A flat n x n grid of quads in z = 0, two triangles each, facing +z.
TriangleMesh grid(int n) {
  TriangleMesh m;
  for (int j = 0; j <= n; ++j)
    for (int i = 0; i <= n; ++i) m.positions.emplace_back(i, j, 0);
  auto id = [n](int i, int j) { return static_cast<Index>(j * (n + 1) + i); };
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < n; ++i) {
      m.triangles.push_back({id(i, j), id(i + 1, j), id(i + 1, j + 1)});
      m.triangles.push_back({id(i, j), id(i + 1, j + 1), id(i, j + 1)});
    }
  return m;
}

Triangle reversed(const Triangle& t) { return {t[0], t[2], t[1]}; }

double signed_volume(const TriangleMesh& m) {
  double v = 0.0;
  for (const Triangle& t : m.triangles)
    v += m.positions[t[0]].dot(m.positions[t[1]].cross(m.positions[t[2]]));
  return v / 6.0;
}

/// Each directed edge appears at most once: neighbours agree on orientation (and <= 2 faces).
bool is_consistently_oriented(const TriangleMesh& m) {
  std::set<std::pair<Index, Index>> seen;
  for (const Triangle& t : m.triangles)
    for (int i = 0; i < 3; ++i)
      if (!seen.insert({t[i], t[(i + 1) % 3]}).second) return false;
  return true;
}

/// Number of vertices whose incident faces form more than one fan (edge-connected around them).
std::size_t nonmanifold_vertices(const TriangleMesh& m) {
  std::vector<std::vector<std::size_t>> faces_of(m.positions.size());
  for (std::size_t f = 0; f < m.triangles.size(); ++f)
    for (Index v : m.triangles[f]) faces_of[v].push_back(f);
  std::size_t bad = 0;
  for (std::size_t v = 0; v < m.positions.size(); ++v) {
    const auto& fs = faces_of[v];
    if (fs.empty()) continue;
    // Flood fill over faces sharing an edge (v, w).
    std::vector<bool> reached(fs.size(), false);
    std::vector<std::size_t> stack = {0};
    reached[0] = true;
    while (!stack.empty()) {
      const std::size_t a = stack.back();
      stack.pop_back();
      for (std::size_t b = 0; b < fs.size(); ++b) {
        if (reached[b]) continue;
        int shared = 0;
        for (Index x : m.triangles[fs[a]])
          for (Index y : m.triangles[fs[b]]) shared += x == y;
        if (shared >= 2) {
          reached[b] = true;
          stack.push_back(b);
        }
      }
    }
    if (std::find(reached.begin(), reached.end(), false) != reached.end()) ++bad;
  }
  return bad;
}

/// The invariants every repaired mesh must satisfy.
void expect_clean(const RepairResult& r) {
  const TriangleMesh& m = r.mesh;
  ASSERT_FALSE(m.triangles.empty());
  const TopologyStats s = topology_stats(m);
  EXPECT_EQ(s.nonmanifold_edges, 0u);
  EXPECT_EQ(nonmanifold_vertices(m), 0u);
  EXPECT_EQ(s.vertices, m.positions.size()) << "unreferenced vertices left";
  EXPECT_EQ(s.components, r.report.components);
  std::set<std::array<Index, 3>> sets;
  for (const Triangle& t : m.triangles) {
    for (Index v : t) ASSERT_LT(v, m.positions.size());
    EXPECT_TRUE(t[0] != t[1] && t[1] != t[2] && t[0] != t[2]);
    auto k = t;
    std::sort(k.begin(), k.end());
    EXPECT_TRUE(sets.insert(k).second) << "duplicate triangle";
  }
  const RepairReport& p = r.report;
  EXPECT_EQ(p.output_vertices, m.positions.size());
  EXPECT_EQ(p.output_triangles, m.triangles.size());
  EXPECT_EQ(
      p.input_vertices - p.welded_vertices - p.unreferenced_vertices + p.nonmanifold_vertices_split,
      p.output_vertices);
  EXPECT_EQ(p.input_triangles - p.degenerate_triangles - p.duplicate_triangles -
                p.nonmanifold_edge_triangles,
            p.output_triangles);
}

void expect_no_repairs(const RepairReport& p) {
  EXPECT_EQ(p.welded_vertices, 0u);
  EXPECT_EQ(p.degenerate_triangles, 0u);
  EXPECT_EQ(p.duplicate_triangles, 0u);
  EXPECT_EQ(p.nonmanifold_edge_triangles, 0u);
  EXPECT_EQ(p.nonmanifold_vertices_split, 0u);
  EXPECT_EQ(p.flipped_triangles, 0u);
  EXPECT_EQ(p.unreferenced_vertices, 0u);
}

std::string nothing_left_message(const TriangleMesh& m, const std::string& name) {
  try {
    (void)repair_mesh(m, name);
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ErrorCode::InvalidInput);
    return e.what();
  }
  ADD_FAILURE() << "repair succeeded";
  return {};
}

// --- mesh.h helpers, which the repair checks rely on --------------------------------------------

TEST(MeshBasics, AreasNormalsAndBoundingBox) {
  const TriangleMesh m = cube();
  EXPECT_DOUBLE_EQ(surface_area(m), 6.0);
  EXPECT_DOUBLE_EQ(triangle_area(m, 0), 0.5);
  EXPECT_EQ(triangle_normal(m, 0), Vec3(0, 0, -1));
  EXPECT_EQ(triangle_normal(m, 2), Vec3(0, 0, 1));
  const BoundingBox box = bounding_box(m.positions);
  EXPECT_EQ(box.min, Vec3(0, 0, 0));
  EXPECT_EQ(box.max, Vec3(1, 1, 1));
  EXPECT_DOUBLE_EQ(box.diagonal(), std::sqrt(3.0));
  EXPECT_EQ(bounding_box({}).diagonal(), 0.0);
  TriangleMesh with_isolated = m;
  with_isolated.positions.emplace_back(5, 5, 5);
  const std::vector<Vec3> n = vertex_normals(with_isolated);
  EXPECT_TRUE(n[0].isApprox(Vec3(-1, -1, -1).normalized()));
  EXPECT_TRUE(n[6].isApprox(Vec3(1, 1, 1).normalized()));
  EXPECT_EQ(n[8], Vec3::Zero());
  TriangleMesh flat;
  flat.positions = {{0, 0, 0}, {1, 0, 0}, {2, 0, 0}};
  flat.triangles = {{0, 1, 2}};
  EXPECT_EQ(triangle_normal(flat, 0), Vec3::Zero());
}

TEST(MeshBasics, TopologyStats) {
  TopologyStats s = topology_stats(cube());
  EXPECT_EQ(s.vertices, 8u);
  EXPECT_EQ(s.edges, 18u);
  EXPECT_EQ(s.faces, 12u);
  EXPECT_EQ(s.boundary_loops, 0u);
  EXPECT_EQ(s.components, 1u);
  EXPECT_EQ(s.euler_characteristic, 2);
  EXPECT_EQ(s.genus, 0);
  s = topology_stats(grid(4));
  EXPECT_EQ(s.boundary_loops, 1u);
  EXPECT_EQ(s.euler_characteristic, 1);
  EXPECT_EQ(s.genus, 0);
  // Two triangles touching at one vertex: two boundary loops pinched together, found by
  // walking the boundary around the vertex fans (merging boundary edges would see one).
  TriangleMesh bowtie;
  bowtie.positions = {{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {-1, 0, 0}, {-1, -1, 0}, {7, 7, 7}};
  bowtie.triangles = {{0, 1, 2}, {0, 3, 4}};
  s = topology_stats(bowtie);
  EXPECT_EQ(s.vertices, 5u);  // the isolated vertex is not counted
  EXPECT_EQ(s.boundary_loops, 2u);
  EXPECT_EQ(s.components, 1u);
  // An edge with three faces.
  TriangleMesh fins;
  fins.positions = {{0, 0, 0}, {0, 0, 1}, {1, 0, 0}, {0, 1, 0}, {-1, 0, 0}};
  fins.triangles = {{0, 1, 2}, {1, 0, 3}, {0, 1, 4}};
  EXPECT_EQ(topology_stats(fins).nonmanifold_edges, 1u);
}

TEST(MeshRepair, CleanMeshIsUnchanged) {
  const TriangleMesh m = cube();
  ASSERT_GT(signed_volume(m), 0.0);
  const RepairResult r = repair_mesh(m, "cube");
  expect_clean(r);
  expect_no_repairs(r.report);
  EXPECT_EQ(r.report.components, 1u);
  EXPECT_EQ(r.mesh.positions, m.positions);
  EXPECT_EQ(r.mesh.triangles, m.triangles);
}

TEST(MeshRepair, WeldsExactDuplicatePositions) {
  const TriangleMesh c = cube();
  TriangleMesh soup;  // every triangle with its own three vertices
  for (const Triangle& t : c.triangles) {
    const auto base = static_cast<Index>(soup.positions.size());
    for (Index v : t) soup.positions.push_back(c.positions[v]);
    soup.triangles.push_back({base, base + 1, base + 2});
  }
  const RepairResult r = repair_mesh(soup, "soup");
  expect_clean(r);
  EXPECT_EQ(r.report.welded_vertices, 36u - 8u);
  EXPECT_EQ(r.mesh.positions.size(), 8u);
  EXPECT_EQ(r.mesh.triangles.size(), 12u);
  const TopologyStats s = topology_stats(r.mesh);
  EXPECT_EQ(s.boundary_loops, 0u);
  EXPECT_EQ(s.genus, 0);
  EXPECT_NEAR(signed_volume(r.mesh), 1.0, 1e-12);
}

TEST(MeshRepair, WeldToleranceMergesNearDuplicates) {
  const TriangleMesh c = cube();
  TriangleMesh soup;
  int k = 0;
  for (const Triangle& t : c.triangles) {
    const auto base = static_cast<Index>(soup.positions.size());
    for (Index v : t) soup.positions.push_back(c.positions[v] + Vec3::Constant(1e-9 * (k++ % 5)));
    soup.triangles.push_back({base, base + 1, base + 2});
  }
  const RepairResult exact = repair_mesh(soup, "soup");
  EXPECT_GT(exact.mesh.positions.size(), 8u);
  const RepairResult loose = repair_mesh(soup, "soup", {.weld_tolerance = 1e-6});
  expect_clean(loose);
  EXPECT_EQ(loose.report.welded_vertices, 28u);
  EXPECT_EQ(loose.mesh.positions.size(), 8u);
  EXPECT_EQ(topology_stats(loose.mesh).boundary_loops, 0u);
}

TEST(MeshRepair, DropsDegenerateTriangles) {
  TriangleMesh m = cube();
  m.triangles.push_back({0, 1, 1});  // repeated index
  const auto base = static_cast<Index>(m.positions.size());
  m.positions.insert(m.positions.end(), {{2, 0, 0}, {3, 0, 0}, {4, 0, 0}});
  m.triangles.push_back({base, base + 1, base + 2});  // collinear
  m.positions.insert(m.positions.end(), {{0, 0, 2}, {1, 0, 2}, {0.5, 1e-26, 2}});
  m.triangles.push_back(
      {base + 3, base + 4, base + 5});  // sliver, area 5e-27 < (1e-12 * diagonal)^2
  const RepairResult r = repair_mesh(m, "degenerate");
  expect_clean(r);
  EXPECT_EQ(r.report.degenerate_triangles, 3u);
  EXPECT_EQ(r.report.unreferenced_vertices, 6u);
  EXPECT_EQ(r.mesh.triangles, cube().triangles);
}

TEST(MeshRepair, DropsDuplicateTrianglesWhateverTheirOrientation) {
  TriangleMesh m = cube();
  m.triangles.push_back(m.triangles[3]);
  m.triangles.push_back(reversed(m.triangles[7]));
  m.triangles.push_back({m.triangles[2][1], m.triangles[2][2], m.triangles[2][0]});  // rotated
  const RepairResult r = repair_mesh(m, "duplicates");
  expect_clean(r);
  EXPECT_EQ(r.report.duplicate_triangles, 3u);
  EXPECT_EQ(r.report.flipped_triangles, 0u);
  EXPECT_EQ(r.mesh.triangles, cube().triangles);  // the first of each set is kept
}

TEST(MeshRepair, EdgeWithFourFacesKeepsTwoConsistentOnes) {
  TriangleMesh m;
  m.positions = {{0, 0, 0}, {0, 0, 1}, {1, 0, 0}, {0, 1, 0}, {-1, 0, 0}, {0, -1, 0}};
  m.triangles = {{0, 1, 2}, {0, 1, 3}, {1, 0, 4}, {1, 0, 5}};  // four fins on edge (0, 1)
  const RepairResult r = repair_mesh(m, "fins");
  expect_clean(r);
  EXPECT_EQ(r.report.nonmanifold_edge_triangles, 2u);
  ASSERT_EQ(r.mesh.triangles.size(), 2u);
  // Kept: the first fin and the first one running the edge the other way (vertex 4's fin).
  EXPECT_EQ(r.mesh.positions[r.mesh.triangles[0][2]], Vec3(1, 0, 0));
  EXPECT_EQ(r.mesh.positions[r.mesh.triangles[1][2]], Vec3(-1, 0, 0));
  EXPECT_TRUE(is_consistently_oriented(r.mesh));
  EXPECT_EQ(r.report.flipped_triangles, 0u);
}

TEST(MeshRepair, SharedNonManifoldEdgeFileBecomesEdgeManifold) {
  BLUENOISE_REQUIRE_SHARED_MESHES();
  const LoadedMesh in = read_mesh(testing::shared_mesh("bad_nm_edges_simple.off"));
  EXPECT_EQ(topology_stats(in.mesh).nonmanifold_edges, 0u);  // only after welding
  const RepairResult r = repair_mesh(in.mesh, "bad_nm_edges_simple.off");
  expect_clean(r);
  EXPECT_EQ(r.report.welded_vertices, 2u);
  EXPECT_EQ(r.report.nonmanifold_edge_triangles, 2u);  // 4 faces on one edge: 2 go
}

TEST(MeshRepair, BowtieVertexIsSplit) {
  TriangleMesh m;
  // Two fans of two triangles each, touching only at vertex 0.
  m.positions = {{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0}, {-1, 0, 0}, {-1, -1, 0}, {0, -1, 0}};
  m.triangles = {{0, 1, 2}, {0, 2, 3}, {0, 4, 5}, {0, 5, 6}};
  ASSERT_EQ(nonmanifold_vertices(m), 1u);
  const RepairResult r = repair_mesh(m, "bowtie");
  expect_clean(r);
  EXPECT_EQ(r.report.nonmanifold_vertices_split, 1u);
  EXPECT_EQ(r.mesh.positions.size(), 8u);
  EXPECT_EQ(r.report.components, 2u);
  EXPECT_EQ(r.mesh.positions.back(), Vec3(0, 0, 0));  // the copy is appended
  EXPECT_EQ(topology_stats(r.mesh).boundary_loops, 2u);
}

TEST(MeshRepair, ReorientsASingleFlippedTriangle) {
  for (std::size_t flipped : {std::size_t{0}, std::size_t{5}, std::size_t{11}}) {
    SCOPED_TRACE(flipped);
    TriangleMesh m = cube();
    m.triangles[flipped] = reversed(m.triangles[flipped]);
    const RepairResult r = repair_mesh(m, "flipped");
    expect_clean(r);
    EXPECT_EQ(r.report.flipped_triangles, 1u);  // even when the BFS starts at the flipped one
    EXPECT_EQ(r.mesh.triangles, cube().triangles);
  }
  TriangleMesh open = grid(3);
  open.triangles[7] = reversed(open.triangles[7]);
  const RepairResult r = repair_mesh(open, "grid");
  expect_clean(r);
  EXPECT_EQ(r.report.flipped_triangles, 1u);
  EXPECT_TRUE(is_consistently_oriented(r.mesh));
  EXPECT_EQ(r.mesh.triangles, grid(3).triangles);
}

TEST(MeshRepair, InsideOutClosedMeshGetsPositiveVolume) {
  TriangleMesh m = cube();
  for (Triangle& t : m.triangles) t = reversed(t);
  ASSERT_LT(signed_volume(m), 0.0);
  const RepairResult r = repair_mesh(m, "inside-out");
  expect_clean(r);
  EXPECT_EQ(r.report.flipped_triangles, 12u);
  EXPECT_GT(signed_volume(r.mesh), 0.0);
  EXPECT_EQ(r.mesh.triangles, cube().triangles);
}

TEST(MeshRepair, NonOrientableStripTerminates) {
  TriangleMesh m;  // a Moebius strip of 12 quads
  const int n = 12;
  for (int i = 0; i < n; ++i) {
    const double a = 2 * std::numbers::pi * i / n;
    const double w = 0.3 * std::cos(a / 2);
    const double h = 0.3 * std::sin(a / 2);
    const Vec3 c(std::cos(a), std::sin(a), 0);
    const Vec3 radial(std::cos(a), std::sin(a), 0);
    m.positions.push_back(c + w * radial + Vec3(0, 0, h));
    m.positions.push_back(c - w * radial - Vec3(0, 0, h));
  }
  for (int i = 0; i < n; ++i) {
    const auto a0 = static_cast<Index>(2 * i);
    const auto a1 = a0 + 1;
    Index b0 = static_cast<Index>(2 * ((i + 1) % n));
    Index b1 = b0 + 1;
    if (i == n - 1) std::swap(b0, b1);  // the half twist
    m.triangles.push_back({a0, a1, b1});
    m.triangles.push_back({a0, b1, b0});
  }
  const RepairResult r = repair_mesh(m, "moebius");
  expect_clean(r);
  EXPECT_EQ(r.mesh.triangles.size(), 24u);
  EXPECT_EQ(topology_stats(r.mesh).boundary_loops, 1u);  // a Moebius strip has one boundary
}

TEST(MeshRepair, DropsUnreferencedVerticesAndRenumbers) {
  const TriangleMesh c = cube();
  TriangleMesh m;
  m.positions = {{9, 9, 9}, {8, 8, 8}};
  m.positions.insert(m.positions.end(), c.positions.begin(), c.positions.end());
  m.positions.emplace_back(7, 7, 7);
  for (const Triangle& t : c.triangles) m.triangles.push_back({t[0] + 2, t[1] + 2, t[2] + 2});
  const RepairResult r = repair_mesh(m, "unreferenced");
  expect_clean(r);
  EXPECT_EQ(r.report.unreferenced_vertices, 3u);
  EXPECT_EQ(r.mesh.positions, c.positions);
  EXPECT_EQ(r.mesh.triangles, c.triangles);
}

TEST(MeshRepair, CountsComponents) {
  TriangleMesh m = cube();
  const TriangleMesh c = cube();
  for (const Vec3& p : c.positions) m.positions.push_back(p + Vec3(3, 0, 0));
  for (const Triangle& t : c.triangles) m.triangles.push_back({t[0] + 8, t[1] + 8, t[2] + 8});
  const RepairResult r = repair_mesh(m, "two cubes");
  expect_clean(r);
  EXPECT_EQ(r.report.components, 2u);
  expect_no_repairs(r.report);
}

TEST(MeshRepair, NothingLeftToSampleNamesTheReason) {
  TriangleMesh points;
  points.positions = {{0, 0, 0}, {1, 0, 0}};
  EXPECT_EQ(nothing_left_message(points, "points.ply"),
            "'points.ply': nothing left to sample: the file has no faces");
  TriangleMesh flat;
  flat.positions = {{0, 0, 0}, {1, 0, 0}, {2, 0, 0}};
  flat.triangles = {{0, 1, 2}, {0, 0, 1}};
  EXPECT_EQ(nothing_left_message(flat, "flat.off"),
            "'flat.off': nothing left to sample: all 2 triangles are degenerate (zero area)");
}

TEST(MeshRepair, RejectsBrokenPreconditionsInsteadOfCrashing) {
  TriangleMesh m = cube();
  m.triangles.push_back({0, 1, 99});
  EXPECT_THROW((void)repair_mesh(m, "range"), Error);
  TriangleMesh n = cube();
  n.positions[3].y() = std::nan("");
  EXPECT_THROW((void)repair_mesh(n, "nan"), Error);
}

TEST(MeshRepair, HugeFiniteCoordinatesAreBadInputNamingTheFile) {
  TriangleMesh m = cube();
  m.positions[2].x() = 1e300;  // finite, but its squared length is not
  const std::string message = nothing_left_message(m, "huge.off");
  EXPECT_NE(message.find("huge.off"), std::string::npos) << message;
  EXPECT_NE(message.find("vertex 2"), std::string::npos) << message;
  TriangleMesh ok = cube();
  for (Vec3& p : ok.positions) p *= 1e140;  // large but safe: accepted
  EXPECT_NO_THROW((void)repair_mesh(ok, "large.off"));
}

TEST(MeshRepair, IsDeterministic) {
  TriangleMesh m = cube();
  m.triangles.push_back(m.triangles[4]);
  m.triangles[2] = reversed(m.triangles[2]);
  m.positions.push_back(m.positions[0]);
  m.triangles.push_back({8, 1, 3});
  const RepairResult a = repair_mesh(m, "m");
  const RepairResult b = repair_mesh(m, "m");
  EXPECT_EQ(a.mesh.positions, b.mesh.positions);
  EXPECT_EQ(a.mesh.triangles, b.mesh.triangles);
}

// --- Shared meshes -------------------------------------------------------------------------------

TEST(MeshRepairShared, DegenerateAndEmptyFilesHaveNothingToSample) {
  BLUENOISE_REQUIRE_SHARED_MESHES();
  for (const char* file : {"bad_degtri_single.off", "bad_points_only.ply"}) {
    SCOPED_TRACE(file);
    const LoadedMesh in = read_mesh(testing::shared_mesh(file));
    const std::string msg = nothing_left_message(in.mesh, file);
    EXPECT_NE(msg.find("nothing left to sample"), std::string::npos) << msg;
    EXPECT_NE(msg.find(file), std::string::npos) << msg;
  }
}

TEST(MeshRepairShared, DuplicateFacesWithOppositeWindingAreDropped) {
  BLUENOISE_REQUIRE_SHARED_MESHES();
  const LoadedMesh in = read_mesh(testing::shared_mesh("bad_degenerated.obj"));
  const RepairResult r = repair_mesh(in.mesh, "bad_degenerated.obj");
  expect_clean(r);
  EXPECT_EQ(r.report.duplicate_triangles, 12u);
}

TEST(MeshRepairShared, SphereWithHoleGetsItsTwoPinchedVerticesSplit) {
  BLUENOISE_REQUIRE_SHARED_MESHES();
  const LoadedMesh in = read_mesh(testing::shared_mesh("sphereWithHole.stl"));
  const RepairResult r = repair_mesh(in.mesh, "sphereWithHole.stl");
  expect_clean(r);
  EXPECT_EQ(r.report.nonmanifold_vertices_split, 2u);
  EXPECT_EQ(r.mesh.triangles.size(), 285u);
}

TEST(MeshRepairShared, CleanModelsKeepTheirTopology) {
  BLUENOISE_REQUIRE_SHARED_MESHES();
  struct Case {
    const char* file;
    long genus;
    std::size_t boundary_loops;
  };
  for (const Case& c :
       {Case{"fandisk.obj", 0, 0}, Case{"socket.off", 7, 0}, Case{"rocker-arm.obj", 1, 0},
        Case{"eight.off", 2, 0}, Case{"3holes.off", 3, 0}, Case{"TinyTorus.obj", 1, 0},
        Case{"camelhead.off", 0, 1}, Case{"fandisk_quads.off", 0, 0}}) {
    SCOPED_TRACE(c.file);
    const LoadedMesh in = read_mesh(testing::shared_mesh(c.file));
    const RepairResult r = repair_mesh(in.mesh, c.file);
    expect_clean(r);
    expect_no_repairs(r.report);
    const TopologyStats s = topology_stats(r.mesh);
    EXPECT_EQ(s.genus, c.genus);
    EXPECT_EQ(s.boundary_loops, c.boundary_loops);
    EXPECT_EQ(r.report.components, 1u);
    if (c.boundary_loops == 0) {
      EXPECT_GT(signed_volume(r.mesh), 0.0);
    }
  }
}

TEST(MeshRepairShared, EveryFileRepairsToAManifoldMeshOrFailsCleanly) {
  BLUENOISE_REQUIRE_SHARED_MESHES();
  std::size_t repaired = 0;
  for (const auto& entry : fs::directory_iterator(testing::shared_mesh_dir())) {
    const std::string ext = entry.path().extension().string();
    if (ext != ".off" && ext != ".obj" && ext != ".ply" && ext != ".stl") continue;
    const std::string name = entry.path().filename().string();
    SCOPED_TRACE(name);
    try {
      const LoadedMesh in = read_mesh(entry.path());
      const RepairResult r = repair_mesh(in.mesh, name);
      expect_clean(r);
      EXPECT_TRUE(is_consistently_oriented(r.mesh));
      // Repairing again changes nothing but re-welding the copies of split vertices.
      const RepairResult again = repair_mesh(r.mesh, name);
      EXPECT_EQ(again.mesh.triangles.size(), r.mesh.triangles.size());
      EXPECT_EQ(again.report.welded_vertices, r.report.nonmanifold_vertices_split);
      ++repaired;
    } catch (const Error& e) {
      EXPECT_TRUE(e.code() == ErrorCode::InvalidInput || e.code() == ErrorCode::InputMissing)
          << e.what();
    } catch (const std::exception& e) {
      ADD_FAILURE() << "unexpected exception: " << e.what();
    }
  }
  EXPECT_GT(repaired, 15u);
}

}  // namespace
}  // namespace bluenoise
