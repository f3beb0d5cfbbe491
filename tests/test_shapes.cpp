// SPDX-License-Identifier: MIT
// Generated shapes: closed oriented manifolds with the genus, corners and creases they promise.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <map>
#include <numbers>
#include <numeric>
#include <set>
#include <string>
#include <utility>
#include <vector>

#include "bluenoise/errors.h"
#include "bluenoise/shapes.h"

namespace {

using bluenoise::Index;
using bluenoise::TriangleMesh;
using bluenoise::Vec3;

using Edge = std::pair<Index, Index>;

Edge undirected(Index a, Index b) { return {std::min(a, b), std::max(a, b)}; }

Vec3 face_normal(const TriangleMesh& mesh, std::size_t t) {
  const auto& [a, b, c] = mesh.triangles[t];
  const auto& p = mesh.positions;
  return (p[b] - p[a]).cross(p[c] - p[a]);
}

// Undirected edge -> the triangles using it.
std::map<Edge, std::vector<std::size_t>> edge_faces(const TriangleMesh& mesh) {
  std::map<Edge, std::vector<std::size_t>> faces;
  for (std::size_t t = 0; t < mesh.triangles.size(); ++t)
    for (int k = 0; k < 3; ++k)
      faces[undirected(mesh.triangles[t][k], mesh.triangles[t][(k + 1) % 3])].push_back(t);
  return faces;
}

long euler_characteristic(const TriangleMesh& mesh) {
  return static_cast<long>(mesh.positions.size()) - static_cast<long>(edge_faces(mesh).size()) +
         static_cast<long>(mesh.triangles.size());
}

std::size_t component_count(const TriangleMesh& mesh) {
  std::vector<Index> parent(mesh.positions.size());
  std::iota(parent.begin(), parent.end(), Index{0});
  auto find = [&](Index v) {
    while (parent[v] != v) v = parent[v] = parent[parent[v]];
    return v;
  };
  for (const auto& t : mesh.triangles) {
    parent[find(t[1])] = find(t[0]);
    parent[find(t[2])] = find(t[0]);
  }
  std::set<Index> roots;
  for (Index v = 0; v < parent.size(); ++v) roots.insert(find(v));
  return roots.size();
}

double signed_volume(const TriangleMesh& mesh) {
  double six_volume = 0.0;
  for (const auto& [a, b, c] : mesh.triangles)
    six_volume += mesh.positions[a].dot(mesh.positions[b].cross(mesh.positions[c]));
  return six_volume / 6.0;
}

double diagonal(const TriangleMesh& mesh) {
  Vec3 lo = mesh.positions.front();
  Vec3 hi = lo;
  for (const Vec3& p : mesh.positions) {
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  }
  return (hi - lo).norm();
}

// Smallest interior angle over all triangles, in degrees.
double min_angle_degrees(const TriangleMesh& mesh) {
  double smallest = 180.0;
  for (const auto& t : mesh.triangles) {
    for (int k = 0; k < 3; ++k) {
      const Vec3 u = mesh.positions[t[(k + 1) % 3]] - mesh.positions[t[k]];
      const Vec3 v = mesh.positions[t[(k + 2) % 3]] - mesh.positions[t[k]];
      smallest = std::min(smallest, std::atan2(u.cross(v).norm(), u.dot(v)));
    }
  }
  return smallest * 180.0 / std::numbers::pi;
}

int expected_genus(const std::string& name) {
  if (name == "torus") return 1;
  if (name == "bracket") return 2;
  if (name.starts_with("plate")) return std::stoi(name.substr(5));
  return 0;
}

// Everything a generated shape promises, as a list of violations (empty when valid).
std::vector<std::string> manifold_problems(const TriangleMesh& mesh, int genus) {
  std::vector<std::string> problems;
  auto check = [&](bool ok, const std::string& what) {
    if (!ok) problems.push_back(what);
  };
  if (mesh.positions.empty() || mesh.triangles.empty()) return {"empty mesh"};
  const double scale = diagonal(mesh);

  // Indices in range, every vertex used, no degenerate triangles.
  std::vector<std::vector<std::size_t>> vertex_faces(mesh.positions.size());
  std::size_t degenerate = 0;
  for (std::size_t t = 0; t < mesh.triangles.size(); ++t) {
    for (const Index v : mesh.triangles[t]) {
      if (v >= mesh.positions.size()) return {"vertex index out of range"};
      vertex_faces[v].push_back(t);
    }
    if (!(face_normal(mesh, t).norm() / 2 > 1e-10 * scale * scale)) ++degenerate;
  }
  check(degenerate == 0, std::to_string(degenerate) + " degenerate triangles");
  check(std::none_of(vertex_faces.begin(), vertex_faces.end(),
                     [](const auto& faces) { return faces.empty(); }),
        "isolated vertices");

  // No two vertices at (nearly) the same place: shared boundaries really are shared.
  std::vector<Index> order(mesh.positions.size());
  std::iota(order.begin(), order.end(), Index{0});
  std::sort(order.begin(), order.end(),
            [&](Index a, Index b) { return mesh.positions[a].x() < mesh.positions[b].x(); });
  const double tolerance = 1e-9 * scale;
  std::size_t duplicates = 0;
  for (std::size_t i = 0; i < order.size(); ++i) {
    const Vec3& p = mesh.positions[order[i]];
    for (std::size_t j = i + 1;
         j < order.size() && mesh.positions[order[j]].x() - p.x() <= tolerance; ++j)
      if ((mesh.positions[order[j]] - p).norm() <= tolerance) ++duplicates;
  }
  check(duplicates == 0, std::to_string(duplicates) + " duplicate positions");

  // Closed and consistently oriented: each undirected edge once in each direction.
  std::map<Edge, std::pair<int, int>> directions;
  for (const auto& t : mesh.triangles) {
    for (int k = 0; k < 3; ++k) {
      const Index a = t[k];
      const Index b = t[(k + 1) % 3];
      auto& [forward, backward] = directions[undirected(a, b)];
      ++(a < b ? forward : backward);
    }
  }
  const auto bad_edges = std::count_if(directions.begin(), directions.end(), [](const auto& e) {
    return e.second.first != 1 || e.second.second != 1;
  });
  check(bad_edges == 0, std::to_string(bad_edges) + " edges not used once in each direction");

  // Vertex-manifold: the one-ring of every vertex is a single fan (one closed cycle).
  std::size_t bad_vertices = 0;
  for (Index v = 0; v < vertex_faces.size(); ++v) {
    std::map<Index, Index> next;  // for each incident triangle (v, a, b): a -> b
    bool ok = !vertex_faces[v].empty();
    for (const std::size_t t : vertex_faces[v]) {
      const auto& tri = mesh.triangles[t];
      const auto k = std::find(tri.begin(), tri.end(), v) - tri.begin();
      ok = ok && next.emplace(tri[(k + 1) % 3], tri[(k + 2) % 3]).second;
    }
    if (ok) {
      const Index start = next.begin()->first;
      Index current = start;
      std::size_t steps = 0;
      do {
        const auto it = next.find(current);
        if (it == next.end()) break;
        current = it->second;
        ++steps;
      } while (current != start && steps <= next.size());
      ok = current == start && steps == next.size();
    }
    if (!ok) ++bad_vertices;
  }
  check(bad_vertices == 0, std::to_string(bad_vertices) + " vertices not a single fan");

  const std::size_t components = component_count(mesh);
  check(components == 1, std::to_string(components) + " components");
  const long chi = euler_characteristic(mesh);
  check(chi == 2 - 2 * genus, "Euler characteristic " + std::to_string(chi) + ", expected " +
                                  std::to_string(2 - 2 * genus));
  check(signed_volume(mesh) > 0.0, "signed volume not positive");
  return problems;
}

std::string joined(const std::vector<std::string>& lines) {
  std::string text;
  for (const std::string& line : lines) text += line + "\n";
  return text;
}

void expect_valid_closed_manifold(const TriangleMesh& mesh, int genus) {
  const std::vector<std::string> problems = manifold_problems(mesh, genus);
  EXPECT_TRUE(problems.empty()) << joined(problems);
}

bool mentions(const std::vector<std::string>& problems, const std::string& what) {
  return std::any_of(problems.begin(), problems.end(),
                     [&](const std::string& p) { return p.find(what) != std::string::npos; });
}

// The checker itself must reject the defects it looks for.
TEST(ManifoldCheck, RejectsBrokenMeshes) {
  const TriangleMesh cube = bluenoise::make_cube(1.0, 2);
  ASSERT_TRUE(manifold_problems(cube, 0).empty());

  TriangleMesh flipped = cube;
  std::swap(flipped.triangles[3][1], flipped.triangles[3][2]);
  EXPECT_TRUE(mentions(manifold_problems(flipped, 0), "edges not used once"));

  TriangleMesh inside_out = cube;
  for (auto& t : inside_out.triangles) std::swap(t[1], t[2]);
  EXPECT_TRUE(mentions(manifold_problems(inside_out, 0), "signed volume"));

  TriangleMesh cracked = cube;  // one triangle gets its own copy of a shared vertex
  cracked.positions.push_back(cracked.positions[cracked.triangles[0][0]]);
  cracked.triangles[0][0] = static_cast<Index>(cracked.positions.size() - 1);
  EXPECT_TRUE(mentions(manifold_problems(cracked, 0), "duplicate positions"));
  EXPECT_TRUE(mentions(manifold_problems(cracked, 0), "edges not used once"));

  TriangleMesh pinched = cube;  // a second cube touching at one corner: a non-manifold vertex
  const Vec3 corner = Vec3::Constant(0.5);
  const auto offset = static_cast<Index>(pinched.positions.size());
  Index opposite = 0;  // the second cube's corner at -corner + 2 corner
  for (Index v = 0; v < cube.positions.size(); ++v) {
    if (cube.positions[v] == -corner) opposite = v;
    if (cube.positions[v] != -corner) pinched.positions.push_back(cube.positions[v] + 2 * corner);
  }
  Index shared = 0;
  for (Index v = 0; v < cube.positions.size(); ++v)
    if (cube.positions[v] == corner) shared = v;
  for (auto t : cube.triangles) {
    for (Index& v : t) v = v == opposite ? shared : (v < opposite ? v : v - 1) + offset;
    pinched.triangles.push_back(t);
  }
  const auto problems = manifold_problems(pinched, 0);
  EXPECT_TRUE(mentions(problems, "not a single fan")) << joined(problems);

  EXPECT_TRUE(mentions(manifold_problems(bluenoise::make_torus(), 0), "Euler characteristic"));
}

class ShapeByName : public ::testing::TestWithParam<std::string> {};

TEST_P(ShapeByName, IsClosedOrientedManifoldWithExpectedGenus) {
  const TriangleMesh mesh = bluenoise::make_shape(GetParam());
  expect_valid_closed_manifold(mesh, expected_genus(GetParam()));
}

TEST_P(ShapeByName, HasNoSlivers) {
  // Cylinder cap fans (64 segments) have the smallest angles: 360/64 degrees.
  EXPECT_GT(min_angle_degrees(bluenoise::make_shape(GetParam())), 5.0);
}

TEST_P(ShapeByName, IsDeterministic) {
  const TriangleMesh a = bluenoise::make_shape(GetParam());
  const TriangleMesh b = bluenoise::make_shape(GetParam());
  EXPECT_EQ(a.positions, b.positions);
  EXPECT_EQ(a.triangles, b.triangles);
}

INSTANTIATE_TEST_SUITE_P(AllShapes, ShapeByName, ::testing::ValuesIn(bluenoise::shape_names()),
                         [](const auto& param_info) { return param_info.param; });

TEST(Shapes, NamesAreTheDocumentedOnes) {
  const std::vector<std::string> names = bluenoise::shape_names();
  EXPECT_EQ(names.size(), 14u);
  for (const char* name : {"cube", "sphere", "cylinder", "torus", "plate1", "plate9", "bracket"})
    EXPECT_NE(std::find(names.begin(), names.end(), name), names.end()) << name;
}

TEST(Shapes, UnknownNameThrowsUsageError) {
  EXPECT_THROW((void)bluenoise::make_shape("nope"), bluenoise::Error);
  try {
    (void)bluenoise::make_shape("nope");
  } catch (const bluenoise::Error& e) {
    EXPECT_EQ(e.code(), bluenoise::ErrorCode::Usage);
    EXPECT_NE(std::string(e.what()).find("'nope'"), std::string::npos);
    EXPECT_NE(std::string(e.what()).find("bracket"), std::string::npos);
  }
  EXPECT_THROW((void)bluenoise::make_shape("plate0"), bluenoise::Error);
  EXPECT_THROW((void)bluenoise::make_shape("plate10"), bluenoise::Error);
}

TEST(Shapes, InvalidParametersThrowUsageError) {
  EXPECT_THROW((void)bluenoise::make_cube(1.0, 0), bluenoise::Error);
  EXPECT_THROW((void)bluenoise::make_cube(-1.0, 1), bluenoise::Error);
  EXPECT_THROW((void)bluenoise::make_icosphere(-1), bluenoise::Error);
  EXPECT_THROW((void)bluenoise::make_cylinder(0.5, 1.0, 2, 1), bluenoise::Error);
  EXPECT_THROW((void)bluenoise::make_torus(0.3, 0.35), bluenoise::Error);
  EXPECT_THROW((void)bluenoise::make_plate_with_holes(2, 0.2, 30), bluenoise::Error);
  EXPECT_THROW((void)bluenoise::make_plate_with_holes(-1), bluenoise::Error);
  EXPECT_THROW((void)bluenoise::make_bracket(4), bluenoise::Error);
}

// Vertices where faces of three mutually perpendicular planes meet.
std::vector<Vec3> trihedral_corners(const TriangleMesh& mesh) {
  std::vector<std::vector<Vec3>> normals(mesh.positions.size());
  for (std::size_t t = 0; t < mesh.triangles.size(); ++t) {
    const Vec3 n = face_normal(mesh, t).normalized();
    for (const Index v : mesh.triangles[t]) {
      auto& list = normals[v];
      if (std::none_of(list.begin(), list.end(),
                       [&](const Vec3& m) { return m.dot(n) > 1 - 1e-9; }))
        list.push_back(n);
    }
  }
  std::vector<Vec3> corners;
  for (std::size_t v = 0; v < normals.size(); ++v) {
    const auto& n = normals[v];
    if (n.size() == 3 && std::abs(n[0].dot(n[1])) < 1e-9 && std::abs(n[1].dot(n[2])) < 1e-9 &&
        std::abs(n[0].dot(n[2])) < 1e-9)
      corners.push_back(mesh.positions[v]);
  }
  return corners;
}

TEST(Cube, CornersAndEdgesAreExact) {
  for (const int n : {1, 2, 5}) {
    const double size = 2.0;
    const double h = size / 2;
    const TriangleMesh mesh = bluenoise::make_cube(size, n);
    expect_valid_closed_manifold(mesh, 0);
    EXPECT_EQ(mesh.positions.size(), static_cast<std::size_t>(6 * n * n + 2));
    EXPECT_EQ(mesh.triangles.size(), static_cast<std::size_t>(12 * n * n));

    const std::vector<Vec3> corners = trihedral_corners(mesh);
    ASSERT_EQ(corners.size(), 8u) << "n = " << n;
    for (const Vec3& c : corners)
      for (int k = 0; k < 3; ++k) EXPECT_EQ(std::abs(c[k]), h);

    // Every vertex is on the surface; crease edges lie exactly on the 12 cube edges.
    for (const Vec3& p : mesh.positions) EXPECT_EQ(p.cwiseAbs().maxCoeff(), h);
    std::size_t crease_edges = 0;
    for (const auto& [edge, faces] : edge_faces(mesh)) {
      ASSERT_EQ(faces.size(), 2u);
      const Vec3 n0 = face_normal(mesh, faces[0]).normalized();
      const Vec3 n1 = face_normal(mesh, faces[1]).normalized();
      if (n0.dot(n1) > 1 - 1e-9) continue;
      EXPECT_NEAR(n0.dot(n1), 0.0, 1e-12);
      ++crease_edges;
      for (const Index v : {edge.first, edge.second}) {
        const Vec3 a = mesh.positions[v].cwiseAbs();
        EXPECT_EQ((a.array() == h).count(), a == Vec3::Constant(h) ? 3 : 2);
      }
    }
    EXPECT_EQ(crease_edges, static_cast<std::size_t>(12 * n));
  }
}

TEST(Icosphere, CountsAndRadius) {
  for (int level = 0; level <= 3; ++level) {
    const double radius = 2.5;
    const TriangleMesh mesh = bluenoise::make_icosphere(level, radius);
    expect_valid_closed_manifold(mesh, 0);
    const std::size_t four_l = std::size_t{1} << (2 * level);
    EXPECT_EQ(mesh.positions.size(), 10 * four_l + 2);
    EXPECT_EQ(mesh.triangles.size(), 20 * four_l);
    for (const Vec3& p : mesh.positions) EXPECT_NEAR(p.norm(), radius, 1e-12 * radius);
  }
}

TEST(Cylinder, CapsMeetTheSideAtTwoExactCircles) {
  const double radius = 0.75;
  const double height = 2.0;
  const int segments = 48;
  const int rings = 5;
  const TriangleMesh mesh = bluenoise::make_cylinder(radius, height, segments, rings);
  expect_valid_closed_manifold(mesh, 0);
  EXPECT_EQ(mesh.positions.size(), static_cast<std::size_t>(segments * (rings + 1) + 2));

  for (const double z : {-height / 2, height / 2}) {
    std::size_t rim = 0;
    std::size_t centre = 0;
    for (const Vec3& p : mesh.positions) {
      if (p.z() != z) continue;
      const double r = std::hypot(p.x(), p.y());
      if (r == 0.0) {
        ++centre;
      } else {
        EXPECT_NEAR(r, radius, 1e-15 * radius);
        ++rim;
      }
    }
    EXPECT_EQ(rim, static_cast<std::size_t>(segments));
    EXPECT_EQ(centre, 1u);
  }

  // The crease between caps and side: 2 * segments edges, all between rim vertices.
  std::size_t crease_edges = 0;
  for (const auto& [edge, faces] : edge_faces(mesh)) {
    const Vec3 n0 = face_normal(mesh, faces[0]).normalized();
    const Vec3 n1 = face_normal(mesh, faces[1]).normalized();
    const bool cap0 = std::abs(n0.z()) > 1 - 1e-12;
    const bool cap1 = std::abs(n1.z()) > 1 - 1e-12;
    if (cap0 == cap1) continue;
    ++crease_edges;
    for (const Index v : {edge.first, edge.second}) {
      const Vec3& p = mesh.positions[v];
      EXPECT_EQ(std::abs(p.z()), height / 2);
      EXPECT_NEAR(std::hypot(p.x(), p.y()), radius, 1e-15 * radius);
    }
  }
  EXPECT_EQ(crease_edges, static_cast<std::size_t>(2 * segments));
}

TEST(Torus, HasGenusOne) {
  const TriangleMesh mesh = bluenoise::make_torus(2.0, 0.5, 40, 16);
  expect_valid_closed_manifold(mesh, 1);
  EXPECT_EQ(mesh.positions.size(), 40u * 16u);
}

TEST(Plate, GenusEqualsHoleCount) {
  for (const int holes : {0, 1, 2, 5}) {
    for (const auto& [thickness, segments] :
         {std::pair{0.2, 32}, std::pair{0.1, 16}, std::pair{0.5, 48}}) {
      SCOPED_TRACE("holes " + std::to_string(holes) + ", thickness " + std::to_string(thickness) +
                   ", segments " + std::to_string(segments));
      const TriangleMesh mesh = bluenoise::make_plate_with_holes(holes, thickness, segments);
      expect_valid_closed_manifold(mesh, holes);
      Vec3 lo = mesh.positions.front();
      Vec3 hi = lo;
      for (const Vec3& p : mesh.positions) {
        lo = lo.cwiseMin(p);
        hi = hi.cwiseMax(p);
      }
      EXPECT_EQ(lo, Vec3::Zero());
      EXPECT_EQ(hi, Vec3(std::max(2.0, holes + 1.0), 1.0, thickness));
    }
  }
}

TEST(Bracket, HasGenusTwoAndChamferCorners) {
  for (const int segments : {8, 16, 32, 64}) {
    SCOPED_TRACE("segments " + std::to_string(segments));
    const TriangleMesh mesh = bluenoise::make_bracket(segments);
    expect_valid_closed_manifold(mesh, 2);
    // Right-angled profile corners (heel, base end bottom, inner corner, flange top inner) on
    // both side faces; chamfer ends meet at non-perpendicular planes and do not count.
    EXPECT_EQ(trihedral_corners(mesh).size(), 8u);
  }
}

}  // namespace

namespace {

TEST(KnownAnswerShapes, AreClosedOrientedManifolds) {
  for (const auto& [name, genus] :
       std::vector<std::pair<std::string, int>>{{"coarse-sphere", 0},
                                                {"coarse-torus", 1},
                                                {"blob", 0},
                                                {"cone", 0},
                                                {"filleted-cube:0.1", 0},
                                                {"cube-noise:0.003", 0}}) {
    SCOPED_TRACE(name);
    expect_valid_closed_manifold(bluenoise::make_shape(name), genus);
  }
  EXPECT_EQ(bluenoise::make_shape("coarse-sphere").triangles.size(), 320u);
  EXPECT_EQ(bluenoise::make_shape("coarse-torus").triangles.size(), 768u);
}

TEST(KnownAnswerShapes, FilletedCubeLiesOnTheRoundedBox) {
  const double r = 0.1, h = 0.5;
  const TriangleMesh mesh = bluenoise::make_filleted_cube(r);
  for (const Vec3& p : mesh.positions) {
    const Vec3 inner = p.cwiseMax(-(h - r)).cwiseMin(h - r);
    EXPECT_NEAR((p - inner).norm(), r, 1e-12) << p.transpose();
  }
  // Area of the rounded box: 6 (s - 2r)^2 flat + 6 pi r (s - 2r) cylinders + 4 pi r^2 sphere;
  // the tessellation is inscribed, so a little below.
  double area = 0.0;
  for (std::size_t t = 0; t < mesh.triangles.size(); ++t) {
    const auto& [a, b, c] = mesh.triangles[t];
    area +=
        0.5 *
        (mesh.positions[b] - mesh.positions[a]).cross(mesh.positions[c] - mesh.positions[a]).norm();
  }
  const double s = 1.0 - 2 * r;
  const double exact = 6 * s * s + 6 * std::numbers::pi * r * s + 4 * std::numbers::pi * r * r;
  EXPECT_LT(area, exact);
  EXPECT_GT(area, 0.995 * exact);
  EXPECT_THROW((void)bluenoise::make_filleted_cube(0.5), bluenoise::Error);
  EXPECT_THROW((void)bluenoise::make_shape("filleted-cube:x"), bluenoise::Error);
}

TEST(KnownAnswerShapes, NoiseIsDeterministicWithTheRequestedDeviation) {
  const TriangleMesh clean = bluenoise::make_cube(1.0, 40);
  TriangleMesh a = clean, b = clean;
  bluenoise::add_gaussian_noise(a, 0.003, 7);
  bluenoise::add_gaussian_noise(b, 0.003, 7);
  EXPECT_EQ(a.positions, b.positions);
  double sum2 = 0.0;
  for (std::size_t v = 0; v < a.positions.size(); ++v)
    sum2 += (a.positions[v] - clean.positions[v]).squaredNorm();
  const double sd = std::sqrt(sum2 / (3.0 * static_cast<double>(a.positions.size())));
  EXPECT_NEAR(sd, 0.003 * std::sqrt(3.0), 0.05 * 0.003 * std::sqrt(3.0));
}

TEST(KnownAnswerShapes, ConeHasItsApexAndSaddleIsAnOpenPatch) {
  const TriangleMesh cone = bluenoise::make_cone();
  EXPECT_NE(std::find(cone.positions.begin(), cone.positions.end(), Vec3(0, 0, 1)),
            cone.positions.end());
  const TriangleMesh saddle = bluenoise::make_saddle(0.3, 24);
  std::map<Edge, int> uses;
  for (const auto& t : saddle.triangles)
    for (int i = 0; i < 3; ++i) ++uses[undirected(t[i], t[(i + 1) % 3])];
  const auto boundary =
      std::count_if(uses.begin(), uses.end(), [](const auto& e) { return e.second == 1; });
  EXPECT_EQ(boundary, 4 * 24);
  for (const Vec3& p : saddle.positions)
    EXPECT_NEAR(p.z(), 0.3 * (p.x() * p.x() - p.y() * p.y()), 1e-15);
}

}  // namespace
