// SPDX-License-Identifier: MIT
// Triangulation of the samples (docs/design.md §2.7): the guarantees on generated shapes and on
// the real meshes, creases and boundaries followed by output edges, the measurements, and the
// failure at a far too small N. Checks are independent of the library's own verification.
#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <map>
#include <set>
#include <string>

#include "bluenoise/mesh_io.h"
#include "bluenoise/mesh_repair.h"
#include "bluenoise/pipeline.h"
#include "bluenoise/shapes.h"
#include "bluenoise/triangulation.h"
#include "test_support.h"

namespace bluenoise::testing {
namespace {

PipelineOptions remesh_options(std::size_t n, std::uint64_t seed = 1) {
  PipelineOptions options;
  options.sampling.target_samples = n;
  options.sampling.seed = seed;
  options.triangulate = true;
  options.remesh_measure.hausdorff_points = 20'000;
  return options;
}

/// Signed volume (positive for an outward-oriented closed mesh).
double signed_volume(const TriangleMesh& m) {
  double v = 0.0;
  for (const auto& t : m.triangles)
    v += m.positions[t[0]].dot(m.positions[t[1]].cross(m.positions[t[2]])) / 6.0;
  return v;
}

/// Independent check of the guarantees: every undirected edge has one face (boundary) or two
/// faces running it in opposite directions; each vertex's faces form one fan; no repeated
/// vertex set; no zero-area triangle; every vertex used. Returns "" or what failed.
std::string independent_check(const TriangleMesh& m) {
  std::map<std::pair<Index, Index>, int> directed;
  std::set<std::array<Index, 3>> sets;
  std::vector<int> used(m.positions.size(), 0);
  for (const auto& t : m.triangles) {
    std::array<Index, 3> s = t;
    std::sort(s.begin(), s.end());
    if (!sets.insert(s).second) return "duplicate triangle";
    if (s[0] == s[1] || s[1] == s[2]) return "repeated vertex in a triangle";
    const Vec3 n =
        (m.positions[t[1]] - m.positions[t[0]]).cross(m.positions[t[2]] - m.positions[t[0]]);
    if (!(n.norm() > 1e-14)) return "zero-area triangle";
    for (int i = 0; i < 3; ++i) {
      if (++directed[{t[i], t[(i + 1) % 3]}] > 1) return "edge used twice in one direction";
      ++used[t[i]];
    }
  }
  for (int u : used)
    if (u == 0) return "unused vertex";
  // Vertex fans: link edges (x -> y) of the faces (v, x, y) must form one path or cycle.
  std::vector<std::map<Index, Index>> link(m.positions.size());
  for (const auto& t : m.triangles)
    for (int i = 0; i < 3; ++i) link[t[i]][t[(i + 1) % 3]] = t[(i + 2) % 3];
  for (std::size_t v = 0; v < link.size(); ++v) {
    const auto& l = link[v];
    std::set<Index> targets;
    for (const auto& [x, y] : l) targets.insert(y);
    Index start = l.begin()->first;
    int starts = 0;
    for (const auto& [x, y] : l)
      if (!targets.count(x)) start = x, ++starts;
    if (starts > 1) return "vertex with two fans";
    std::size_t steps = 0;
    Index x = start;
    while (l.count(x) && steps <= l.size()) {
      x = l.at(x);
      ++steps;
      if (x == start) break;
    }
    if (steps != l.size()) return "vertex with two fans";
  }
  return {};
}

void expect_guarantees(const TriangleMesh& input, const PipelineResult& r) {
  ASSERT_TRUE(r.remesh.has_value());
  ASSERT_TRUE(r.report.remesh.has_value());
  const TriangleMesh& out = *r.remesh;
  ASSERT_TRUE(r.report.triangulation.has_value());
  // The samples, then the vertices the remesh added (each at an M_sub vertex, radius 0).
  EXPECT_EQ(out.positions.size(), r.samples.size() + r.report.triangulation->added_vertices);
  const bool relaxed = r.report.options.triangulation.relax_iterations > 0;
  const bool snapped = r.report.options.triangulation.snap_to_features;
  for (std::size_t i = 0; i < r.samples.size(); ++i) {
    // Relaxation moves only smooth samples; otherwise vertex i is sample i, or, in quality
    // mode, a feature sample moved at most kSnapRings edges of M_sub onto the crease line.
    if (relaxed && r.samples.classes[i] == VertexClass::Smooth) continue;
    if (snapped) {
      ASSERT_LE((out.positions[i] - r.samples.positions[i]).norm(),
                kSnapRings * r.report.subdivided_longest_edge + 1e-12)
          << "vertex " << i << " moved too far from sample " << i;
      continue;
    }
    ASSERT_EQ(out.positions[i], r.samples.positions[i]) << "vertex " << i << " is not sample " << i;
  }
  ASSERT_EQ(r.remesh_vertices.size(), out.positions.size());
  EXPECT_EQ(r.remesh_vertices.positions, out.positions);
  for (std::size_t i = 0; i < r.samples.size(); ++i)
    ASSERT_EQ(r.remesh_vertices.classes[i], r.samples.classes[i]);
  for (std::size_t i = r.samples.size(); i < out.positions.size(); ++i)
    EXPECT_EQ(r.remesh_vertices.radii[i], 0.0) << "added vertex " << i;
  EXPECT_EQ(independent_check(out), "");
  const TopologyStats a = topology_stats(input), b = topology_stats(out);
  EXPECT_EQ(b.nonmanifold_edges, 0u);
  EXPECT_EQ(b.genus, a.genus);
  EXPECT_EQ(b.boundary_loops, a.boundary_loops);
  EXPECT_EQ(b.components, a.components);
  const RemeshQuality& q = *r.report.remesh;
  EXPECT_TRUE(q.meets_guarantees());
  EXPECT_GT(q.orientation_agreement, 0.9);
  EXPECT_EQ(q.output.genus, a.genus);
  if (a.boundary_loops == 0) {
    EXPECT_GT(signed_volume(out) * signed_volume(input), 0.0) << "orientation flipped";
  }
  EXPECT_GT(q.quality_min, 0.0);
  EXPECT_GT(q.quality_mean, 0.6);
}

struct ShapeCase {
  std::string shape;
  std::size_t n;
};

/// Test names of the parameterised shape suites: SHAPE_N.
std::string shape_case_name(const ::testing::TestParamInfo<ShapeCase>& c) {
  return c.param.shape + "_" + std::to_string(c.param.n);
}

/// How many of the face planes of the unit cube make_cube(1.0) (|x|, |y|, |z| = 0.5) p lies on:
/// 1 on a face, 2 on an edge, 3 at a corner.
int unit_cube_faces_on(const Vec3& p) {
  return (std::abs(std::abs(p.x()) - 0.5) < 1e-9) + (std::abs(std::abs(p.y()) - 0.5) < 1e-9) +
         (std::abs(std::abs(p.z()) - 0.5) < 1e-9);
}

class ShapeRemesh : public ::testing::TestWithParam<ShapeCase> {};

TEST_P(ShapeRemesh, ClosedManifoldSameGenusOrientedLikeInput) {
  const auto& [shape, n] = GetParam();
  const TriangleMesh mesh = make_shape(shape);
  const PipelineResult r = sample_mesh(mesh, remesh_options(n));
  SCOPED_TRACE(shape + " N=" + std::to_string(n));
  expect_guarantees(mesh, r);
  EXPECT_EQ(topology_stats(*r.remesh).boundary_loops, 0u);
  EXPECT_LT(r.report.remesh->hausdorff_percent, 3.0);
}

INSTANTIATE_TEST_SUITE_P(Shapes, ShapeRemesh,
                         ::testing::Values(ShapeCase{"cube", 300}, ShapeCase{"cube", 5000},
                                           ShapeCase{"torus", 300}, ShapeCase{"torus", 20000},
                                           ShapeCase{"plate2", 400}, ShapeCase{"plate2", 4000},
                                           ShapeCase{"plate5", 600}, ShapeCase{"plate5", 3000},
                                           ShapeCase{"sphere", 300}, ShapeCase{"sphere", 5000}),
                         shape_case_name);

TEST(Triangulation, EveryCubeEdgeIsAChainOfOutputEdges) {
  const TriangleMesh cube = make_cube(1.0);
  const PipelineResult r = sample_mesh(cube, remesh_options(600));
  ASSERT_TRUE(r.remesh.has_value());
  std::set<std::pair<Index, Index>> edges;
  for (const auto& t : r.remesh->triangles)
    for (int i = 0; i < 3; ++i) edges.insert(std::minmax(t[i], t[(i + 1) % 3]));
  const auto& p = r.samples.positions;
  int chains = 0;
  // An edge of the cube: axis `a` free, the two other coordinates at +-0.5.
  for (int a = 0; a < 3; ++a)
    for (double s1 : {-0.5, 0.5})
      for (double s2 : {-0.5, 0.5}) {
        const int b = (a + 1) % 3, c = (a + 2) % 3;
        std::vector<std::pair<double, Index>> on_edge;
        for (std::size_t i = 0; i < p.size(); ++i)
          if (std::abs(p[i][b] - s1) < 1e-9 && std::abs(p[i][c] - s2) < 1e-9)
            on_edge.emplace_back(p[i][a], static_cast<Index>(i));
        std::sort(on_edge.begin(), on_edge.end());
        ASSERT_GE(on_edge.size(), 3u) << "too few samples on a cube edge";
        EXPECT_NEAR(on_edge.front().first, -0.5, 1e-9) << "edge must start at a corner sample";
        EXPECT_NEAR(on_edge.back().first, 0.5, 1e-9) << "edge must end at a corner sample";
        bool chain = true;
        for (std::size_t k = 0; k + 1 < on_edge.size(); ++k)
          chain = chain && edges.count(std::minmax(on_edge[k].second, on_edge[k + 1].second));
        EXPECT_TRUE(chain) << "cube edge axis " << a << " at (" << s1 << ", " << s2
                           << ") is not a chain of output edges";
        chains += chain ? 1 : 0;
      }
  EXPECT_EQ(chains, 12);
  EXPECT_GE(r.report.triangulation->feature_edges, 12u * 3u);
}

TEST(Triangulation, OrientationFollowsAReversedInput) {
  TriangleMesh torus = make_shape("torus");
  for (auto& t : torus.triangles) std::swap(t[1], t[2]);
  ASSERT_LT(signed_volume(torus), 0.0);
  const PipelineResult r = sample_mesh(torus, remesh_options(800));
  ASSERT_TRUE(r.remesh.has_value());
  EXPECT_LT(signed_volume(*r.remesh), 0.0);
  EXPECT_GT(r.report.remesh->orientation_agreement, 0.9);
  EXPECT_EQ(independent_check(*r.remesh), "");
}

TEST(Triangulation, SameSeedSameRemesh) {
  const TriangleMesh mesh = make_shape("plate2");
  const PipelineResult a = sample_mesh(mesh, remesh_options(500, 7));
  const PipelineResult b = sample_mesh(mesh, remesh_options(500, 7));
  ASSERT_TRUE(a.remesh && b.remesh);
  EXPECT_EQ(a.remesh->triangles, b.remesh->triangles);
  EXPECT_EQ(a.remesh->positions, b.remesh->positions);
}

TEST(Triangulation, StageIsTimedAndReported) {
  std::vector<std::string> stages;
  PipelineOptions options = remesh_options(400);
  options.hooks.on_stage = [&](std::string_view stage, double) { stages.emplace_back(stage); };
  const PipelineResult r = sample_mesh(make_shape("sphere"), options);
  EXPECT_NE(std::find(stages.begin(), stages.end(), "triangulate"), stages.end());
  EXPECT_GT(r.report.timings.triangulate, 0.0);
  PipelineOptions off = remesh_options(400);
  off.triangulate = false;
  const PipelineResult none = sample_mesh(make_shape("sphere"), off);
  EXPECT_FALSE(none.remesh.has_value());
  EXPECT_FALSE(none.report.remesh.has_value());
  EXPECT_EQ(none.report.timings.triangulate, 0.0);
}

TEST(Triangulation, HooksReachTheStagesAndStayOutOfTheReport) {
  std::atomic<bool> raised{false};
  std::size_t lines = 0;
  PipelineOptions options = remesh_options(400);
  options.hooks.cancel = CancelFlag{&raised};
  options.hooks.on_progress = [&](std::string_view line) {
    lines += line.starts_with("remesh: the dual of") ? 1 : 0;
  };
  const PipelineResult r = sample_mesh(make_shape("sphere"), options);
  EXPECT_EQ(lines, 1u) << "the remesh's progress lines reach hooks.on_progress";
  // The report records settings only: no caller's flag or closure.
  EXPECT_EQ(r.report.options.sampling.cancel.flag, nullptr);
  EXPECT_EQ(r.report.options.classification.cancel.flag, nullptr);
  EXPECT_EQ(r.report.options.triangulation.cancel.flag, nullptr);
  EXPECT_FALSE(r.report.options.triangulation.on_progress);
  // The one token reaches the stages: raised, the run stops with Cancelled.
  raised = true;
  EXPECT_THROW((void)sample_mesh(make_shape("sphere"), options), Cancelled);
}

TEST(Triangulation, TooFewSamplesForTheHandlesGainVerticesAndKeepTheGenus) {
  // ~50 samples on a genus-5 plate: cells wrap around the holes; the remesh splits them (59
  // vertices added). At 30-40 samples, where the plate's four outer corners are classified as
  // corners (four normal groups: the disk spans both faces), the remesh does not close within
  // its added-vertex budget (docs/remesh.md).
  const TriangleMesh plate = make_shape("plate5");
  PipelineOptions off = remesh_options(50);
  off.triangulation.add_vertices = false;
  EXPECT_THROW(static_cast<void>(sample_mesh(plate, off)), Error)
      << "without added vertices ~50 samples should not close around 5 holes";
  const PipelineResult r = sample_mesh(plate, remesh_options(50));
  ASSERT_TRUE(r.remesh.has_value() && r.report.triangulation.has_value());
  EXPECT_GT(r.report.triangulation->added_vertices, 0u);
  EXPECT_EQ(r.remesh->positions.size(), r.samples.size() + r.report.triangulation->added_vertices);
  for (std::size_t i = 0; i < r.samples.size(); ++i)
    ASSERT_EQ(r.remesh->positions[i], r.samples.positions[i]);
  EXPECT_EQ(independent_check(*r.remesh), "");
  const TopologyStats t = topology_stats(*r.remesh);
  EXPECT_EQ(t.genus, 5);
  EXPECT_EQ(t.boundary_loops, 0u);
  EXPECT_EQ(t.nonmanifold_edges, 0u);
  EXPECT_GT(signed_volume(*r.remesh), 0.0);
}

TEST(Triangulation, FarTooFewSamplesFailOnceWithAnEstimateAndNoResampling) {
  const TriangleMesh plate = make_shape("plate5");
  PipelineOptions options = remesh_options(6);
  options.triangulation.max_insertion_rounds = 0;  // what a hopeless count looks like
  int sampled = 0;
  options.hooks.on_stage = [&](std::string_view stage, double) { sampled += stage == "sample"; };
  try {
    static_cast<void>(sample_mesh(plate, options));
    FAIL() << "a genus-5 plate cannot be triangulated with ~6 samples and no added vertices";
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ErrorCode::Usage);
    const std::string what = e.what();
    EXPECT_NE(what.find("needs an estimated ~"), std::string::npos) << what;
    EXPECT_NE(what.find("genus 5"), std::string::npos) << what;
    EXPECT_NE(what.find("raise -n"), std::string::npos) << what;
  }
  EXPECT_EQ(sampled, 1) << "the pipeline must not sample again to find a count";
}

/// A flat square grid (k x k cells of side 1/k) with the triangles whose centroid lies within
/// `hole` of the centre removed: two boundary loops, the inner one small.
TriangleMesh square_with_small_hole(int k, double hole) {
  TriangleMesh m;
  for (int j = 0; j <= k; ++j)
    for (int i = 0; i <= k; ++i) m.positions.emplace_back(double(i) / k, double(j) / k, 0.0);
  const auto at = [&](int i, int j) { return static_cast<Index>(j * (k + 1) + i); };
  const Vec3 centre(0.5, 0.5, 0.0);
  for (int j = 0; j < k; ++j)
    for (int i = 0; i < k; ++i)
      for (const Triangle& t : {Triangle{at(i, j), at(i + 1, j), at(i + 1, j + 1)},
                                Triangle{at(i, j), at(i + 1, j + 1), at(i, j + 1)}}) {
        const Vec3 c = (m.positions[t[0]] + m.positions[t[1]] + m.positions[t[2]]) / 3.0;
        if ((c - centre).norm() > hole) m.triangles.push_back(t);
      }
  return m;
}

TEST(Triangulation, ASmallBoundaryLoopGetsAtLeastThreeVertices) {
  const TriangleMesh input = repair_mesh(square_with_small_hole(60, 0.02), "square", {}).mesh;
  ASSERT_EQ(topology_stats(input).boundary_loops, 2u);
  // 60 samples: spacing about 0.15, so the sampler puts at most one on the 0.1-long hole.
  const PipelineResult r = sample_mesh(input, remesh_options(60, 3));
  expect_guarantees(input, r);
  // Independently: output boundary vertices within 0.05 of the centre (on the hole's loop).
  const TriangleMesh& out = *r.remesh;
  std::map<std::pair<Index, Index>, int> undirected;
  for (const auto& t : out.triangles)
    for (int i = 0; i < 3; ++i) ++undirected[std::minmax(t[i], t[(i + 1) % 3])];
  std::set<Index> on_hole;
  for (const auto& [e, count] : undirected)
    if (count == 1)
      for (Index v : {e.first, e.second})
        if ((out.positions[v] - Vec3(0.5, 0.5, 0.0)).norm() < 0.05) on_hole.insert(v);
  EXPECT_GE(on_hole.size(), 3u);
}

PipelineOptions relaxed_options(std::size_t n, int iterations) {
  PipelineOptions options = remesh_options(n);
  options.triangulation.relax_iterations = iterations;
  return options;
}

class RelaxedShapeRemesh : public ::testing::TestWithParam<ShapeCase> {};

TEST_P(RelaxedShapeRemesh, KeepsTheGuaranteesAndDoesNotLowerTheQuality) {
  const auto& [shape, n] = GetParam();
  const TriangleMesh mesh = make_shape(shape);
  const PipelineResult plain = sample_mesh(mesh, remesh_options(n));
  const PipelineResult r = sample_mesh(mesh, relaxed_options(n, 5));
  SCOPED_TRACE(shape + " N=" + std::to_string(n));
  expect_guarantees(mesh, r);
  ASSERT_TRUE(r.report.triangulation && plain.report.remesh);
  const TriangulationStats& s = *r.report.triangulation;
  EXPECT_FALSE(s.relax_dropped);
  EXPECT_GT(s.relaxed_vertices, r.samples.size() / 4) << "the relaxation moved few vertices";
  // The same samples, better shaped triangles.
  EXPECT_EQ(r.samples.positions, plain.samples.positions);
  const RemeshQuality &q = *r.report.remesh, &q0 = *plain.report.remesh;
  EXPECT_GT(q.quality_mean, q0.quality_mean + 0.01);
  EXPECT_GE(q.angle_min_deg, std::min(q0.angle_min_deg, 20.0) - 1e-9);
  EXPECT_LT(q.angle_below_30_percent, q0.angle_below_30_percent);
}

INSTANTIATE_TEST_SUITE_P(Shapes, RelaxedShapeRemesh,
                         ::testing::Values(ShapeCase{"cube", 1000}, ShapeCase{"torus", 2000},
                                           ShapeCase{"plate5", 1500}, ShapeCase{"sphere", 1000}),
                         shape_case_name);

TEST(Relaxation, CubeVerticesStayOnTheFacesAndTheEdgesAndCornersDoNotMove) {
  const PipelineResult r = sample_mesh(make_cube(1.0), relaxed_options(800, 5));
  ASSERT_TRUE(r.remesh.has_value());
  const auto& p = r.remesh->positions;
  std::size_t moved = 0;
  for (std::size_t i = 0; i < p.size(); ++i) {
    EXPECT_NEAR(p[i].cwiseAbs().maxCoeff(), 0.5, 1e-9) << "vertex " << i << " left the cube";
    const int on_faces = unit_cube_faces_on(p[i]);
    if (p[i] == r.samples.positions[i]) continue;
    ++moved;
    EXPECT_EQ(on_faces, 1) << "a vertex moved onto or along a cube edge: " << i;
  }
  EXPECT_GT(moved, p.size() / 3);
  // A moved vertex gets the remesh's normal there: a face normal of the cube.
  for (std::size_t i = 0; i < p.size(); ++i) {
    if (p[i] == r.samples.positions[i]) continue;
    EXPECT_NEAR(r.remesh_vertices.normals[i].cwiseAbs().maxCoeff(), 1.0, 1e-6) << i;
  }
}

PipelineOptions quality_options(std::size_t n) {
  PipelineOptions options = remesh_options(n);
  options.remesh_mode = RemeshMode::Quality;
  return options;
}

/// Smallest angle of each triangle in degrees, computed here (not by measure_remesh).
std::vector<double> smallest_angles(const TriangleMesh& m) {
  std::vector<double> out;
  for (const auto& t : m.triangles) {
    double smallest = 180.0;
    for (int i = 0; i < 3; ++i) {
      const Vec3 u = m.positions[t[(i + 1) % 3]] - m.positions[t[i]];
      const Vec3 v = m.positions[t[(i + 2) % 3]] - m.positions[t[i]];
      smallest = std::min(smallest, std::atan2(u.cross(v).norm(), u.dot(v)) * 180.0 / M_PI);
    }
    out.push_back(smallest);
  }
  return out;
}

double share_below(const std::vector<double>& values, double bound) {
  return static_cast<double>(
             std::count_if(values.begin(), values.end(), [&](double a) { return a < bound; })) /
         static_cast<double>(values.size());
}

class QualityShapeRemesh : public ::testing::TestWithParam<ShapeCase> {};

// Quality mode against the exact mode on the same shape: the guarantees, and triangles whose
// smallest angles are better, counted here from the positions.
TEST_P(QualityShapeRemesh, KeepsTheGuaranteesWithFewerThinTriangles) {
  const auto& [shape, n] = GetParam();
  const TriangleMesh mesh = make_shape(shape);
  const PipelineResult exact = sample_mesh(mesh, remesh_options(n));
  const PipelineResult r = sample_mesh(mesh, quality_options(n));
  SCOPED_TRACE(shape + " N=" + std::to_string(n));
  expect_guarantees(mesh, r);
  ASSERT_TRUE(exact.remesh && r.remesh);
  EXPECT_EQ(r.report.options.triangulation.relax_iterations, kQualityRelaxIterations);
  const std::vector<double> a = smallest_angles(*r.remesh), a0 = smallest_angles(*exact.remesh);
  // Fewer triangles under 30 degrees; the single smallest angle is not always larger (the
  // bracket's chamfer strips: 9.7 against 11.1 degrees at N = 1500).
  EXPECT_LE(share_below(a, 30.0), share_below(a0, 30.0));
  EXPECT_GE(r.report.remesh->quality_mean, exact.report.remesh->quality_mean);
  // Every corner stays a sample and a vertex.
  EXPECT_EQ(r.report.sample_classes[0], exact.report.sample_classes[0]);
}

INSTANTIATE_TEST_SUITE_P(Shapes, QualityShapeRemesh,
                         ::testing::Values(ShapeCase{"cube", 1000}, ShapeCase{"bracket", 1500},
                                           ShapeCase{"plate5", 1500}, ShapeCase{"torus", 2000}),
                         shape_case_name);

TEST(QualityRemesh, CubeFeatureVerticesLieOnItsEdgesAndTheTrianglesAreWellShaped) {
  const PipelineResult r = sample_mesh(make_cube(1.0), quality_options(1000));
  ASSERT_TRUE(r.remesh.has_value());
  const auto& p = r.remesh->positions;
  std::size_t corners = 0;
  for (std::size_t i = 0; i < r.samples.size(); ++i) {
    const VertexClass c = r.samples.classes[i];
    if (c == VertexClass::Smooth) continue;
    // The snap put every crease sample on a cube edge (two faces), every corner on a corner.
    EXPECT_GE(unit_cube_faces_on(p[i]), 2) << "feature vertex " << i << " is off the cube's edges";
    corners += c == VertexClass::Corner && unit_cube_faces_on(p[i]) == 3;
  }
  EXPECT_EQ(corners, 8u);
  const std::vector<double> a = smallest_angles(*r.remesh);
  EXPECT_GE(*std::min_element(a.begin(), a.end()), 20.0);
  EXPECT_LT(share_below(a, 30.0), 0.02);
  const PipelineResult again = sample_mesh(make_cube(1.0), quality_options(1000));
  EXPECT_EQ(again.remesh->positions, r.remesh->positions);
  EXPECT_EQ(again.remesh->triangles, r.remesh->triangles);
}

TEST(Relaxation, SameSeedSameRelaxedRemeshAndZeroPassesIsTheUnrelaxedOne) {
  const TriangleMesh mesh = make_shape("plate2");
  const PipelineResult a = sample_mesh(mesh, relaxed_options(600, 3));
  const PipelineResult b = sample_mesh(mesh, relaxed_options(600, 3));
  ASSERT_TRUE(a.remesh && b.remesh);
  EXPECT_EQ(a.remesh->triangles, b.remesh->triangles);
  EXPECT_EQ(a.remesh->positions, b.remesh->positions);
  const PipelineResult zero = sample_mesh(mesh, relaxed_options(600, 0));
  const PipelineResult plain = sample_mesh(mesh, remesh_options(600));
  ASSERT_TRUE(zero.remesh && plain.remesh);
  EXPECT_EQ(zero.remesh->positions, plain.remesh->positions);
  EXPECT_EQ(zero.remesh->triangles, plain.remesh->triangles);
  EXPECT_EQ(zero.report.triangulation->relaxed_vertices, 0u);
  EXPECT_EQ(zero.remesh_vertices.positions, zero.samples.positions);
  EXPECT_NE(a.remesh->positions, plain.remesh->positions);
}

TEST(MeasureRemesh, IdenticalMeshHasZeroDistanceAndKnownQuality) {
  const TriangleMesh cube = make_cube(1.0);
  const RemeshQuality q = measure_remesh(cube, cube);
  EXPECT_NEAR(q.hausdorff_percent, 0.0, 1e-9);
  // Right isosceles triangles: Q = 2 sqrt(3) (1/2) / ((2 + sqrt 2) / 2 * sqrt 2).
  const double expected = std::sqrt(3.0) / ((2.0 + std::sqrt(2.0)) / 2.0 * std::sqrt(2.0));
  EXPECT_NEAR(q.quality_min, expected, 1e-12);
  EXPECT_NEAR(q.quality_mean, expected, 1e-12);
  EXPECT_NEAR(q.angle_min_deg, 45.0, 1e-9);
  EXPECT_NEAR(q.angle_below_30_percent, 0.0, 1e-12);
  EXPECT_EQ(q.output.genus, 0);
  EXPECT_TRUE(q.meets_guarantees());
  EXPECT_NEAR(q.orientation_agreement, 1.0, 1e-12);
}

TEST(MeasureRemesh, ScaledCubeGivesTheCornerDistance) {
  const TriangleMesh cube = make_cube(1.0, 4);
  const TriangleMesh big = make_cube(1.1, 4);
  const RemeshQuality q = measure_remesh(cube, big);
  // Farthest point of the big cube from the unit cube: a corner, (0.05, 0.05, 0.05) away.
  const double corner = std::sqrt(3.0) * 0.05 / std::sqrt(3.0) * 100.0;
  EXPECT_NEAR(q.hausdorff_to_input_percent, corner, 1e-9);
  EXPECT_NEAR(q.hausdorff_to_remesh_percent, 0.05 / std::sqrt(3.0) * 100.0, 1e-9);
  EXPECT_NEAR(q.hausdorff_percent, corner, 1e-9);
}

TEST(MeasureRemesh, DetectsDuplicateDegenerateAndFlippedTriangles) {
  TriangleMesh cube = make_cube(1.0);
  TriangleMesh dup = cube;
  dup.triangles.push_back(dup.triangles.front());
  EXPECT_EQ(measure_remesh(cube, dup).duplicate_triangles, 1u);
  EXPECT_FALSE(measure_remesh(cube, dup).meets_guarantees());
  TriangleMesh flipped = cube;
  for (auto& t : flipped.triangles) std::swap(t[1], t[2]);
  EXPECT_LT(measure_remesh(cube, flipped).orientation_agreement, 0.1);
  EXPECT_FALSE(measure_remesh(cube, flipped).meets_guarantees());
  TriangleMesh one_flipped = cube;
  std::swap(one_flipped.triangles[0][1], one_flipped.triangles[0][2]);
  EXPECT_GT(measure_remesh(cube, one_flipped).inconsistent_edges, 0u);
  TriangleMesh degenerate = cube;
  degenerate.positions.push_back(0.5 * (cube.positions[0] + cube.positions[1]));
  degenerate.triangles.push_back({0, 1, static_cast<Index>(cube.positions.size())});
  EXPECT_EQ(measure_remesh(cube, degenerate).degenerate_triangles, 1u);
}

// The real meshes.

struct RealCase {
  std::string file;
  std::size_t n;
  long genus;         // expected (checked against topology_stats of the repaired input)
  std::size_t loops;  // boundary loops
};

class RealRemesh : public ::testing::TestWithParam<RealCase> {};

TEST_P(RealRemesh, KeepsTopologyAndGuarantees) {
  BLUENOISE_REQUIRE_SHARED_MESHES();
  const auto& c = GetParam();
  const auto path = shared_mesh(c.file);
  ASSERT_TRUE(std::filesystem::exists(path)) << path;
  const LoadedMesh loaded = read_mesh(path);
  const TriangleMesh input = repair_mesh(loaded.mesh, c.file, {}).mesh;
  const TopologyStats stats = topology_stats(input);
  ASSERT_EQ(stats.genus, c.genus) << "the input's genus is not what the test expects";
  ASSERT_EQ(stats.boundary_loops, c.loops);
  const PipelineResult r = sample_file(path, remesh_options(c.n));
  SCOPED_TRACE(c.file + " N=" + std::to_string(c.n));
  expect_guarantees(input, r);
  EXPECT_EQ(r.report.remesh->output.genus, c.genus);
  EXPECT_EQ(r.report.remesh->output.boundary_loops, c.loops);
  if (c.loops > 0) {
    // Output boundary vertices are samples on the input's boundary.
    std::map<std::pair<Index, Index>, int> use;
    for (const auto& t : r.remesh->triangles)
      for (int i = 0; i < 3; ++i) ++use[std::minmax(t[i], t[(i + 1) % 3])];
    std::set<Index> boundary_vertices;
    for (const auto& [e, k] : use)
      if (k == 1) boundary_vertices.insert({e.first, e.second});
    std::map<std::pair<Index, Index>, int> in_use;
    for (const auto& t : input.triangles)
      for (int i = 0; i < 3; ++i) ++in_use[std::minmax(t[i], t[(i + 1) % 3])];
    std::vector<std::pair<Vec3, Vec3>> in_boundary;
    for (const auto& [e, k] : in_use)
      if (k == 1) in_boundary.emplace_back(input.positions[e.first], input.positions[e.second]);
    const double tol = 1e-9 * bounding_box(input.positions).diagonal();
    std::size_t off_boundary = 0;
    for (Index v : boundary_vertices) {
      const Vec3& q = r.remesh->positions[v];
      double best = 1e300;
      for (const auto& [a, b] : in_boundary) {
        const double s = std::clamp((q - a).dot(b - a) / (b - a).squaredNorm(), 0.0, 1.0);
        best = std::min(best, (a + s * (b - a) - q).norm());
      }
      off_boundary += best > tol ? 1 : 0;
    }
    EXPECT_EQ(off_boundary, 0u) << "output boundary vertices off the input boundary";
    EXPECT_GE(boundary_vertices.size(), 3u);
  }
}

INSTANTIATE_TEST_SUITE_P(
    Shared, RealRemesh,
    ::testing::Values(RealCase{"socket.off", 1000, 7, 0}, RealCase{"socket.off", 10000, 7, 0},
                      RealCase{"rocker-arm.obj", 1000, 1, 0},
                      RealCase{"rocker-arm.obj", 10000, 1, 0}, RealCase{"fandisk.obj", 1000, 0, 0},
                      RealCase{"fandisk.obj", 10000, 0, 0}, RealCase{"eight.off", 1000, 2, 0},
                      RealCase{"3holes.off", 1000, 3, 0}, RealCase{"camelhead.off", 1000, 0, 1},
                      RealCase{"nefertiti.off", 1000, 0, 1},
                      // Seed 1 puts three samples on one straight crease segment of this coarse
                      // bunny, the outer two joined by a feature edge: a flat triangle the
                      // flips must straighten (it failed as "4 degenerate triangles" before).
                      RealCase{"bunny.off", 5000, 0, 0}),
    [](const ::testing::TestParamInfo<RealCase>& c) {
      std::string name = c.param.file.substr(0, c.param.file.find('.'));
      std::replace(name.begin(), name.end(), '-', '_');
      return name + "_" + std::to_string(c.param.n);
    });

TEST(Relaxation, FandiskAtThousandKeepsItsCreasesAndImprovesTheTriangles) {
  BLUENOISE_REQUIRE_SHARED_MESHES();
  const auto path = shared_mesh("fandisk.obj");
  const TriangleMesh input = repair_mesh(read_mesh(path).mesh, "fandisk.obj", {}).mesh;
  // The paper's classifier: FANDISK's creases as that classifier finds them, the set these
  // figures were measured on (the remesh's crease following is under test, not the classifier).
  PipelineOptions plain_options = remesh_options(1000), relaxed = relaxed_options(1000, 5);
  plain_options.classification = relaxed.classification = paper_classification();
  const PipelineResult plain = sample_file(path, plain_options);
  const PipelineResult r = sample_file(path, relaxed);
  expect_guarantees(input, r);
  ASSERT_TRUE(r.report.triangulation && plain.report.triangulation);
  EXPECT_GE(r.report.triangulation->feature_edges, r.report.sample_classes[1]);
  const RemeshQuality &q = *r.report.remesh, &q0 = *plain.report.remesh;
  EXPECT_GT(q.quality_mean, q0.quality_mean + 0.03);
  EXPECT_GT(q.angle_min_deg, q0.angle_min_deg);
  EXPECT_LT(q.angle_below_30_percent, q0.angle_below_30_percent);
  EXPECT_LE(q.hausdorff_percent, q0.hausdorff_percent * 1.1);
}

// The figures of docs/remesh.md ("Modes") with margins: the exact mode's thin triangles along
// FANDISK's creases come from crease samples twice as dense as their neighbours and off the
// crease line; quality mode removes both.
TEST(QualityRemesh, FandiskAtThousandHasFewThinTrianglesForEverySeed) {
  BLUENOISE_REQUIRE_SHARED_MESHES();
  const auto path = shared_mesh("fandisk.obj");
  const TriangleMesh input = repair_mesh(read_mesh(path).mesh, "fandisk.obj", {}).mesh;
  // The smallest angle is one triangle's: >= 20 degrees for 5 of the seeds 0-5 (16.6 for seed
  // 1), against 1.0-6.6 degrees in the exact mode.
  for (std::uint64_t seed : {0u, 1u, 2u}) {
    SCOPED_TRACE("seed " + std::to_string(seed));
    PipelineOptions options = quality_options(1000);
    options.sampling.seed = seed;
    const PipelineResult r = sample_file(path, options);
    expect_guarantees(input, r);
    const std::vector<double> a = smallest_angles(*r.remesh);
    EXPECT_GE(*std::min_element(a.begin(), a.end()), 15.0);
    EXPECT_LT(share_below(a, 30.0), 0.02);
    EXPECT_GT(r.report.remesh->quality_mean, 0.84);
    EXPECT_EQ(r.report.sample_classes[0], 22u);  // FANDISK's 22 corners
    EXPECT_LT(r.report.remesh->hausdorff_percent, 1.5);
  }
}

TEST(Triangulation, BeetleWithTwentyOneHolesRemeshesAtTwoThousand) {
  BLUENOISE_REQUIRE_SHARED_MESHES();
  // Its small holes and thin parts got cells that could not close at 8N; the added vertices
  // close them at the user's N.
  const auto path = shared_mesh("beetle.obj");
  const TriangleMesh input = repair_mesh(read_mesh(path).mesh, "beetle.obj", {}).mesh;
  const PipelineResult r = sample_file(path, remesh_options(2000, 0));
  expect_guarantees(input, r);
}

TEST(Triangulation, FandiskAtThousandKeepsItsCreases) {
  BLUENOISE_REQUIRE_SHARED_MESHES();
  // With the paper's classifier every sharp sample lies on a crease chain (the premise of the
  // count below); the scale-aware default also marks short isolated crease pieces.
  PipelineOptions options = remesh_options(1000);
  options.classification = paper_classification();
  const PipelineResult r = sample_file(shared_mesh("fandisk.obj"), options);
  ASSERT_TRUE(r.report.triangulation.has_value());
  // Every output edge joining two crease samples along a crease is protected: there are at
  // least as many as sharp samples (chains between corners).
  EXPECT_GE(r.report.triangulation->feature_edges, r.report.sample_classes[1]);
}

}  // namespace
}  // namespace bluenoise::testing
