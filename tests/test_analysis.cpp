// SPDX-License-Identifier: MIT
#include <gtest/gtest.h>
#include <oneapi/tbb/task_arena.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <numbers>
#include <string>
#include <vector>

#include "bluenoise/analysis.h"
#include "bluenoise/errors.h"
#include "bluenoise/mesh_io.h"
#include "bluenoise/shapes.h"

namespace bluenoise {
namespace {

/// The 12 vertices of an icosahedron inscribed in the unit sphere.
std::vector<Vec3> icosahedron_vertices() {
  const double phi = std::numbers::phi;
  std::vector<Vec3> v;
  for (double a : {-1.0, 1.0})
    for (double b : {-phi, phi}) {
      v.emplace_back(0.0, a, b);
      v.emplace_back(a, b, 0.0);
      v.emplace_back(b, 0.0, a);
    }
  for (Vec3& p : v) p.normalize();
  return v;
}

/// The icosahedron's edge as a chord and as a great-circle arc on the unit sphere.
const double kChord = 4.0 / std::sqrt(10.0 + 2.0 * std::sqrt(5.0));  // 1.05146...
const double kArc = 2.0 * std::asin(kChord / 2.0);                   // 1.10715...
/// Angle from a face centre to its corners (the face's circumradius on the sphere).
const double kFaceCircumAngle = std::acos(std::sqrt((5.0 + 2.0 * std::sqrt(5.0)) / 15.0));

double expected_spacing(const TriangleMesh& mesh, std::size_t n) {
  return 2.0 * std::sqrt(surface_area(mesh) / (2.0 * std::sqrt(3.0) * static_cast<double>(n)));
}

std::vector<Vec3> cube_corners() {
  std::vector<Vec3> corners;
  for (double x : {-0.5, 0.5})
    for (double y : {-0.5, 0.5})
      for (double z : {-0.5, 0.5}) corners.emplace_back(x, y, z);
  return corners;
}

std::filesystem::path temp_file(const std::string& name) {
  const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
  return std::filesystem::temp_directory_path() /
         (std::string("bluenoise_test_analysis_") + info->name() + "_" + name);
}

TEST(Analysis, IcosahedronVerticesOnASphereHaveTheExactMinimumDistance) {
  const TriangleMesh sphere = make_icosphere(5);
  const std::vector<Vec3> points = icosahedron_vertices();
  for (Geodesic g : {Geodesic::Fmm, Geodesic::Dijkstra}) {
    const QualityReport r = analyze_samples(sphere, points, nullptr, {.geodesic = g});
    EXPECT_EQ(r.count, 12u);
    EXPECT_NEAR(r.spacing, expected_spacing(sphere, 12), 1e-12);
    EXPECT_NEAR(r.d_min_euclidean, kChord, 1e-9);
    EXPECT_NEAR(r.rho_euclidean, kChord / r.spacing, 1e-9);
    EXPECT_NEAR(r.mean_nn_euclidean, kChord / r.spacing, 1e-9);
    EXPECT_EQ(r.isolated_points, 0u);
    EXPECT_LT(r.snap_max, 0.02);
    if (g == Geodesic::Fmm) {
      EXPECT_NEAR(r.d_min_geodesic, kArc, 0.02 * kArc);
      EXPECT_NEAR(r.rho_geodesic, r.d_min_geodesic / r.spacing, 1e-12);
      EXPECT_NEAR(r.mean_nn_geodesic * r.spacing, kArc, 0.02 * kArc);
      EXPECT_NEAR(r.coverage * r.spacing, kFaceCircumAngle, 0.03 * kFaceCircumAngle);
    } else {
      // Dijkstra on the edges never underestimates the geodesic (up to the polygonal sphere).
      EXPECT_GT(r.d_min_geodesic, 0.995 * kArc);
    }
    // A sphere has no crease.
    EXPECT_EQ(r.feature_edges, 0u);
    EXPECT_EQ(r.corners, 0u);
    EXPECT_EQ(r.feature_gap_max, 0.0);
    EXPECT_FALSE(r.radius_ratio_min.has_value());
  }
}

TEST(Analysis, RadiusRatioFindsEveryPairCloserThanItsRadius) {
  const TriangleMesh sphere = make_icosphere(5);
  const std::vector<Vec3> points = icosahedron_vertices();
  std::vector<double> radii(points.size(), 1.0);
  const QualityReport ok = analyze_samples(sphere, points, &radii);
  ASSERT_TRUE(ok.radius_ratio_min.has_value());
  EXPECT_NEAR(*ok.radius_ratio_min, kArc, 0.02 * kArc);
  EXPECT_EQ(ok.radius_violations, 0u);
  // Radius 1.2 > arc: each of the icosahedron's 30 edges is a violating pair, counted once.
  radii.assign(points.size(), 1.2);
  const QualityReport bad = analyze_samples(sphere, points, &radii);
  EXPECT_NEAR(*bad.radius_ratio_min, kArc / 1.2, 0.02 * kArc / 1.2);
  EXPECT_EQ(bad.radius_violations, 30u);
  // Within the tolerance is not a violation; without it, it is.
  radii.assign(points.size(), 1.005 * kArc);
  EXPECT_EQ(analyze_samples(sphere, points, &radii).radius_violations, 0u);
  EXPECT_EQ(analyze_samples(sphere, points, &radii, {.radius_tolerance = 0.0}).radius_violations,
            30u);
  // One larger radius: the pairs of that point are judged by it.
  radii.assign(points.size(), 1.0);
  radii[0] = 1.2;
  const QualityReport one = analyze_samples(sphere, points, &radii);
  EXPECT_NEAR(*one.radius_ratio_min, kArc / 1.2, 0.02 * kArc / 1.2);
  EXPECT_EQ(one.radius_violations, 5u);
}

TEST(Analysis, CubeCornersAreHitAndTheGapIsOneEdge) {
  const TriangleMesh cube = make_cube(1.0, 4);  // each edge is a chain of 4 mesh edges
  std::vector<Vec3> points = cube_corners();
  const QualityReport r = analyze_samples(cube, points, nullptr);
  EXPECT_EQ(r.feature_edges, 12u * 4u);
  EXPECT_EQ(r.crease_chains, 12u);
  EXPECT_NEAR(r.crease_length, 12.0, 1e-12);
  EXPECT_EQ(r.corners, 8u);
  EXPECT_EQ(r.corners_hit, 8u);
  EXPECT_EQ(r.crease_points, 8u);
  EXPECT_NEAR(r.feature_gap_max * r.spacing, 1.0, 1e-12);
  EXPECT_NEAR(r.feature_gap_mean * r.spacing, 1.0, 1e-12);
  // Across a cube edge the geodesic between two corners is that edge: Euclidean = geodesic.
  EXPECT_NEAR(r.d_min_euclidean, 1.0, 1e-12);
  EXPECT_NEAR(r.d_min_geodesic, 1.0, 0.01);

  points.pop_back();
  const QualityReport seven = analyze_samples(cube, points, nullptr);
  EXPECT_EQ(seven.corners, 8u);
  EXPECT_EQ(seven.corners_hit, 7u);
  // The three edges at the missing corner still span one edge from their other end.
  EXPECT_NEAR(seven.feature_gap_max * seven.spacing, 1.0, 1e-12);
}

TEST(Analysis, PointsBetweenCornersSplitTheGap) {
  const TriangleMesh cube = make_cube(1.0, 4);
  std::vector<Vec3> points = cube_corners();
  // A point in the middle of the edge x = y = -1/2 (between two mesh edges of the chain) and one
  // at a quarter of the edge y = z = 1/2 (inside a mesh edge).
  points.emplace_back(-0.5, -0.5, 0.0);
  points.emplace_back(-0.25, 0.5, 0.5);
  const QualityReport r = analyze_samples(cube, points, nullptr);
  EXPECT_EQ(r.crease_points, 10u);
  EXPECT_NEAR(r.feature_gap_max * r.spacing, 1.0, 1e-12);  // the other ten edges
  // 10 full edges + 2 halves + a quarter and three quarters: 14 gaps over a length of 12.
  EXPECT_NEAR(r.feature_gap_mean * r.spacing, 12.0 / 14.0, 1e-12);
}

TEST(Analysis, PointsOffTheCreasesLeaveTheWholeCreaseAsAGap) {
  const TriangleMesh cube = make_cube(1.0, 4);
  const std::vector<Vec3> face_centres = {{0.5, 0, 0},  {-0.5, 0, 0}, {0, 0.5, 0},
                                          {0, -0.5, 0}, {0, 0, 0.5},  {0, 0, -0.5}};
  const QualityReport r = analyze_samples(cube, face_centres, nullptr);
  EXPECT_EQ(r.corners_hit, 0u);
  EXPECT_EQ(r.crease_points, 0u);
  EXPECT_NEAR(r.feature_gap_max * r.spacing, 1.0, 1e-12);
  // Points on faces, not at vertices: the snap error is bounded by M_ref's edges.
  EXPECT_LT(r.snap_max, 0.1);
  EXPECT_NEAR(r.d_min_euclidean, std::sqrt(0.5), 1e-12);
  EXPECT_NEAR(r.d_min_geodesic, 1.0, 0.02);  // over the edge between two adjacent faces
  // The farthest surface points from the face centres are the corners: 1/2 + 1/2 along a face.
  EXPECT_NEAR(r.coverage * r.spacing, std::sqrt(0.5), 0.03);

  // A closed crease (a cylinder's rim is a loop without corners) with no point is a gap of its
  // full length; two points opposite each other halve it.
  const TriangleMesh cylinder = make_cylinder(0.5, 1.0, 64, 8);
  double perimeter = 0.0;
  for (int k = 0; k < 64; ++k) perimeter += 2.0 * 0.5 * std::sin(std::numbers::pi / 64.0);
  const QualityReport side =
      analyze_samples(cylinder, {{0.5, 0.0, 0.0}, {-0.5, 0.0, 0.0}}, nullptr);
  EXPECT_EQ(side.corners, 0u);
  EXPECT_EQ(side.crease_chains, 2u);
  EXPECT_NEAR(side.crease_length, 2.0 * perimeter, 1e-9);
  EXPECT_NEAR(side.feature_gap_max * side.spacing, perimeter, 1e-9);
  EXPECT_NEAR(side.feature_gap_mean * side.spacing, perimeter, 1e-9);

  // Rim vertices: the highest-x and lowest-x vertex of each rim.
  std::vector<Vec3> rim;
  for (double z : {-0.5, 0.5})
    for (double sign : {1.0, -1.0}) {
      Vec3 best(0, 0, 0);
      for (const Vec3& p : cylinder.positions)
        if (p.z() == z && sign * p.x() > sign * best.x()) best = p;
      rim.push_back(best);
    }
  const QualityReport halves = analyze_samples(cylinder, rim, nullptr);
  EXPECT_EQ(halves.crease_points, 4u);
  EXPECT_NEAR(halves.feature_gap_max * halves.spacing, perimeter / 2.0, 1e-9);
  EXPECT_NEAR(halves.feature_gap_mean * halves.spacing, perimeter / 2.0, 1e-9);
}

TEST(Analysis, HashGridNearestNeighboursMatchBruteForce) {
  const TriangleMesh sphere = make_icosphere(5);
  // Vertices of a coarser, rotated icosphere: irregular spacing and never on grid planes.
  const Eigen::Matrix3d rotation =
      Eigen::AngleAxisd(0.3, Vec3(1.0, 2.0, 3.0).normalized()).toRotationMatrix();
  std::vector<Vec3> points;
  for (const Vec3& p : make_icosphere(3).positions) points.push_back(rotation * p);
  double d_min = std::numeric_limits<double>::infinity(), nn_sum = 0.0;
  for (std::size_t i = 0; i < points.size(); ++i) {
    double nn = std::numeric_limits<double>::infinity();
    for (std::size_t j = 0; j < points.size(); ++j)
      if (i != j) nn = std::min(nn, (points[i] - points[j]).norm());
    d_min = std::min(d_min, nn);
    nn_sum += nn;
  }
  const QualityReport r = analyze_samples(sphere, points, nullptr);
  EXPECT_NEAR(r.d_min_euclidean, d_min, 1e-12);
  EXPECT_NEAR(r.mean_nn_euclidean * r.spacing, nn_sum / static_cast<double>(points.size()), 1e-9);
  // Geodesic >= chord, and on a sphere at this scale only slightly longer.
  EXPECT_GE(r.d_min_geodesic, r.d_min_euclidean);
  EXPECT_LT(r.d_min_geodesic, 1.03 * r.d_min_euclidean);
  EXPECT_GE(r.mean_nn_geodesic, r.mean_nn_euclidean);
  EXPECT_EQ(r.isolated_points, 0u);
}

TEST(Analysis, SameReportWhateverTheThreadCount) {
  const TriangleMesh sphere = make_icosphere(4);
  const Eigen::Matrix3d rotation =
      Eigen::AngleAxisd(0.7, Vec3(3.0, 1.0, 2.0).normalized()).toRotationMatrix();
  std::vector<Vec3> points;
  std::vector<double> radii;
  for (const Vec3& p : make_icosphere(3).positions) {
    points.push_back(rotation * p);
    radii.push_back(0.1 + 0.02 * std::abs(p.z()));
  }
  const QualityReport parallel = analyze_samples(sphere, points, &radii);
  QualityReport serial;
  tbb::task_arena one_thread(1);
  one_thread.execute([&] { serial = analyze_samples(sphere, points, &radii); });
  EXPECT_EQ(parallel.d_min_geodesic, serial.d_min_geodesic);
  EXPECT_EQ(parallel.mean_nn_geodesic, serial.mean_nn_geodesic);
  EXPECT_EQ(parallel.mean_nn_euclidean, serial.mean_nn_euclidean);
  EXPECT_EQ(parallel.coverage, serial.coverage);
  EXPECT_EQ(parallel.radius_ratio_min, serial.radius_ratio_min);
  EXPECT_EQ(parallel.radius_violations, serial.radius_violations);
  EXPECT_EQ(parallel.snap_max, serial.snap_max);
  EXPECT_GT(parallel.coverage, 0.0);
}

TEST(Analysis, PointsAloneInTheirComponentAreIsolated) {
  TriangleMesh two = make_icosphere(3);
  const TriangleMesh other = make_icosphere(3);
  const auto offset = static_cast<Index>(two.positions.size());
  for (const Vec3& p : other.positions) two.positions.push_back(p + Vec3(3.0, 0.0, 0.0));
  for (const Triangle& t : other.triangles)
    two.triangles.push_back({t[0] + offset, t[1] + offset, t[2] + offset});
  const std::vector<Vec3> points = {{1, 0, 0}, {-1, 0, 0}, {4, 0, 0}};
  const QualityReport r = analyze_samples(two, points, nullptr);
  EXPECT_EQ(r.isolated_points, 1u);
  EXPECT_NEAR(r.d_min_euclidean, 2.0, 1e-12);
  // Through the gap to the other sphere is not a path: half a great circle on the first one.
  EXPECT_NEAR(r.d_min_geodesic, std::numbers::pi, 0.03 * std::numbers::pi);
}

TEST(Analysis, RejectsAnEmptyPointSetAndMismatchedRadii) {
  const TriangleMesh cube = make_cube();
  EXPECT_THROW((void)analyze_samples(cube, {}, nullptr), Error);
  const std::vector<double> radii(3, 1.0);
  EXPECT_THROW((void)analyze_samples(cube, cube_corners(), &radii), Error);
}

TEST(Analysis, ReadPointsRoundTripsTheSampleWriter) {
  SampleSet samples;
  for (int i = 0; i < 50; ++i) {
    const double a = 0.37 * i;
    samples.positions.emplace_back(std::cos(a), std::sin(a), 0.01 * i - 0.2);
    samples.normals.emplace_back(0.0, 0.0, 1.0);
    samples.classes.push_back(static_cast<VertexClass>(i % 3));
    samples.radii.push_back(0.05 + 0.001 * i);
  }
  for (PlyEncoding encoding : {PlyEncoding::BinaryLittleEndian, PlyEncoding::Ascii}) {
    const auto path = temp_file(encoding == PlyEncoding::Ascii ? "ascii.ply" : "binary.ply");
    write_samples_ply(path, samples, encoding);
    const PointCloud cloud = read_point_cloud_ply(path);
    ASSERT_EQ(cloud.positions.size(), samples.size());
    ASSERT_TRUE(cloud.classes.has_value());
    ASSERT_TRUE(cloud.radii.has_value());
    for (std::size_t i = 0; i < samples.size(); ++i) {
      EXPECT_LT((cloud.positions[i] - samples.positions[i]).norm(), 1e-6);
      EXPECT_EQ((*cloud.classes)[i], samples.classes[i]);
      EXPECT_NEAR((*cloud.radii)[i], samples.radii[i], 1e-7);
    }
    EXPECT_EQ(read_points_ply(path).size(), samples.size());
    std::filesystem::remove(path);
  }
}

TEST(Analysis, ReadPointsSkipsOtherElementsAndProperties) {
  // A face element before the vertices (with a list property), unknown vertex properties, CRLF.
  const auto path = temp_file("peer.ply");
  {
    std::ofstream out(path, std::ios::binary);
    out << "ply\r\nformat ascii 1.0\r\ncomment peer tool\r\nelement face 2\r\n"
           "property list uchar int vertex_indices\r\nelement vertex 3\r\nproperty double y\r\n"
           "property float quality\r\nproperty list uchar float extra\r\nproperty float x\r\n"
           "property float z\r\nend_header\r\n3 0 1 2\r\n4 0 1 2 3\r\n"
           "2 7 1 0.5 9 1\r\n3.5 0 2 8 8 -1e-2 +4\r\n4 1 0 5 6\r\n";
  }
  const PointCloud cloud = read_point_cloud_ply(path);
  ASSERT_EQ(cloud.positions.size(), 3u);
  EXPECT_EQ(cloud.positions[0], Vec3(9, 2, 1));
  EXPECT_EQ(cloud.positions[1], Vec3(-1e-2, 3.5, 4));
  EXPECT_EQ(cloud.positions[2], Vec3(5, 4, 6));
  EXPECT_FALSE(cloud.classes.has_value());
  EXPECT_FALSE(cloud.radii.has_value());

  // Truncated data is an error naming the file, not a crash.
  {
    std::ofstream out(path, std::ios::binary);
    out << "ply\nformat ascii 1.0\nelement vertex 2\nproperty float x\nproperty float y\n"
           "property float z\nend_header\n1 2 3\n4 5\n";
  }
  try {
    (void)read_points_ply(path);
    ADD_FAILURE() << "truncated PLY accepted";
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ErrorCode::InvalidInput);
    EXPECT_NE(std::string(e.what()).find(path.string()), std::string::npos);
  }
  std::filesystem::remove(path);
  EXPECT_THROW((void)read_points_ply(path), Error);  // missing file
}

}  // namespace
}  // namespace bluenoise
