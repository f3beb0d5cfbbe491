// SPDX-License-Identifier: MIT
#include <gtest/gtest.h>
#include <oneapi/tbb/global_control.h>

#include <Eigen/Geometry>
#include <atomic>
#include <cmath>
#include <functional>
#include <limits>
#include <map>
#include <numbers>

#include "bluenoise/classification.h"
#include "bluenoise/mesh_topology.h"
#include "bluenoise/pipeline.h"
#include "bluenoise/radius.h"
#include "bluenoise/shapes.h"
#include "bluenoise/subdivision.h"

namespace bluenoise {
namespace {

struct Subdivided {
  TriangleMesh input;
  TriangleMesh sub;
};

Subdivided subdivide(const std::string& shape, double fraction = 0.02) {
  Subdivided s;
  s.input = make_shape(shape);
  const double h = fraction * bounding_box(s.input.positions).diagonal();
  s.sub = subdivide_midpoint(s.input, {.mode = SubdivisionMode::Auto, .max_edge_length = h}).mesh;
  return s;
}

/// Without r_min the default classifier votes at sigma = 1% of the diagonal (classification.h):
/// the clean generated shapes then have exact answers on a 2%-of-the-diagonal M_sub.
Classification classify(const TriangleMesh& mesh) {
  const VertexAdjacency adjacency(mesh);
  return classify_vertices(mesh, adjacency, {});
}

/// The known answer from the input's geometry: feature edges have a dihedral angle above 30
/// degrees; a point is sharp when it lies on a feature edge, a corner when it is an input vertex
/// with three or more feature edges.
class FeatureTruth {
 public:
  explicit FeatureTruth(const TriangleMesh& input) : input_(input) {
    std::map<std::pair<Index, Index>, std::vector<std::size_t>> faces;
    for (std::size_t t = 0; t < input.triangles.size(); ++t)
      for (int i = 0; i < 3; ++i) {
        const auto e = std::minmax(input.triangles[t][i], input.triangles[t][(i + 1) % 3]);
        faces[{e.first, e.second}].push_back(t);
      }
    std::vector<int> feature_degree(input.positions.size(), 0);
    for (const auto& [e, f] : faces) {
      if (f.size() != 2) continue;
      const double c = triangle_normal(input, f[0]).dot(triangle_normal(input, f[1]));
      if (c < std::cos(30.0 * std::numbers::pi / 180.0)) {
        edges_.push_back(e);
        ++feature_degree[e.first];
        ++feature_degree[e.second];
      }
    }
    for (std::size_t v = 0; v < input.positions.size(); ++v)
      if (feature_degree[v] >= 3) corners_.push_back(input.positions[v]);
  }

  [[nodiscard]] VertexClass expected(const Vec3& p) const {
    for (const Vec3& c : corners_)
      if ((p - c).norm() < 1e-12) return VertexClass::Corner;
    for (const auto& [a, b] : edges_) {
      const Vec3 &u = input_.positions[a], &v = input_.positions[b];
      const double s = std::clamp((p - u).dot(v - u) / (v - u).squaredNorm(), 0.0, 1.0);
      if ((p - (u + s * (v - u))).norm() < 1e-12) return VertexClass::Sharp;
    }
    return VertexClass::Smooth;
  }
  [[nodiscard]] std::size_t corner_count() const { return corners_.size(); }

 private:
  const TriangleMesh& input_;
  std::vector<std::pair<Index, Index>> edges_;
  std::vector<Vec3> corners_;
};

/// Every M_sub vertex gets exactly the class the geometry says.
void expect_classes_match_geometry(const std::string& shape) {
  const Subdivided s = subdivide(shape);
  const Classification c = classify(s.sub);
  const FeatureTruth truth(s.input);
  std::size_t mismatches = 0;
  for (std::size_t v = 0; v < s.sub.positions.size(); ++v) {
    const VertexClass want = truth.expected(s.sub.positions[v]);
    if (c.classes[v] != want && ++mismatches <= 5)
      ADD_FAILURE() << shape << ": vertex " << v << " at " << s.sub.positions[v].transpose()
                    << " is class " << int(c.classes[v]) << ", expected " << int(want)
                    << " (lambda " << c.eigenvalues[v][0] << ", " << c.eigenvalues[v][1] << ", "
                    << c.eigenvalues[v][2] << ")";
  }
  EXPECT_EQ(mismatches, 0u) << shape;
  EXPECT_EQ(c.counts[0], truth.corner_count()) << shape;
}

// An input far finer than the voting scale (here sigma = 10 edges): the large disk is integrated
// at one representative per cell of sigma / 4 (a handful of vertices each), the rest take its
// values. The classes must still be the geometry's, vertex by vertex.
TEST(Classification, DenseInputMatchesItsGeometry) {
  for (const std::string shape : {"cube"}) {
    const TriangleMesh input = make_shape(shape);
    const double diagonal = bounding_box(input.positions).diagonal();
    const TriangleMesh sub = subdivide_midpoint(input, {.mode = SubdivisionMode::Auto,
                                                        .max_edge_length = 0.008 * diagonal})
                                 .mesh;
    ClassificationOptions options;
    options.sigma = 0.08 * diagonal;
    const Classification c = classify_vertices(sub, VertexAdjacency(sub), options);
    const FeatureTruth truth(input);
    std::size_t mismatches = 0;
    for (std::size_t v = 0; v < sub.positions.size(); ++v)
      if (c.classes[v] != truth.expected(sub.positions[v]) && ++mismatches <= 5)
        ADD_FAILURE() << shape << ": vertex at " << sub.positions[v].transpose() << " is class "
                      << int(c.classes[v]) << ", expected "
                      << int(truth.expected(sub.positions[v]));
    EXPECT_EQ(mismatches, 0u) << shape << " (" << sub.positions.size() << " vertices)";
    EXPECT_EQ(c.counts[0], truth.corner_count()) << shape;
  }
}

TEST(Classification, RaisedCancelFlagStopsTheParallelLoops) {
  const Subdivided s = subdivide("cube");
  const VertexAdjacency adjacency(s.sub);
  const std::atomic<bool> raised{true};
  ClassificationOptions options;
  options.cancel = CancelFlag{&raised};
  EXPECT_THROW((void)classify_vertices(s.sub, adjacency, options), Cancelled);
  EXPECT_THROW((void)vote_tensors(s.sub, adjacency, s.sub.positions.size(), 0.05, options),
               Cancelled);
}

TEST(Classification, CubeHasEightCornersTwelveSharpEdgesSmoothFaces) {
  const Subdivided s = subdivide("cube");
  const Classification c = classify(s.sub);
  ASSERT_EQ(c.counts[0], 8u);
  for (std::size_t v = 0; v < s.sub.positions.size(); ++v) {
    const Vec3& p = s.sub.positions[v];
    int on_faces = 0;  // how many of the cube's face planes p lies on
    for (int k = 0; k < 3; ++k) on_faces += std::abs(std::abs(p[k]) - 0.5) < 1e-12;
    const VertexClass want = on_faces == 3   ? VertexClass::Corner
                             : on_faces == 2 ? VertexClass::Sharp
                                             : VertexClass::Smooth;
    ASSERT_EQ(c.classes[v], want) << "vertex at " << p.transpose();
  }
}

TEST(Classification, CylinderHasTwoSharpCirclesAndNoCorner) {
  const Subdivided s = subdivide("cylinder");
  const Classification c = classify(s.sub);
  EXPECT_EQ(c.counts[0], 0u);
  std::size_t rim = 0;
  for (std::size_t v = 0; v < s.sub.positions.size(); ++v) {
    const Vec3& p = s.sub.positions[v];
    const bool on_rim = std::abs(std::abs(p.z()) - 0.5) < 1e-12 && p.head<2>().norm() > 0.5 - 1e-3;
    rim += on_rim;
    ASSERT_EQ(c.classes[v], on_rim ? VertexClass::Sharp : VertexClass::Smooth)
        << "vertex at " << p.transpose() << " lambda2 " << c.eigenvalues[v][1];
  }
  EXPECT_GT(rim, 128u);
}

TEST(Classification, SmoothShapesHaveNoFeatures) {
  for (const std::string shape : {"sphere", "torus"}) {
    const Subdivided s = subdivide(shape);
    const Classification c = classify(s.sub);
    EXPECT_EQ(c.counts[0], 0u) << shape;
    EXPECT_EQ(c.counts[1], 0u) << shape;
    EXPECT_EQ(c.counts[2], s.sub.positions.size()) << shape;
  }
}

TEST(Classification, PlatesMatchTheirGeometry) {
  expect_classes_match_geometry("plate1");
  expect_classes_match_geometry("plate2");
  expect_classes_match_geometry("plate5");
}

TEST(Classification, BracketMatchesItsGeometry) { expect_classes_match_geometry("bracket"); }

TEST(Classification, EigenvaluesAreNormalisedAndOrdered) {
  const Subdivided s = subdivide("bracket");
  const Classification c = classify(s.sub);
  for (const auto& ev : c.eigenvalues) {
    EXPECT_NEAR(ev[0] + ev[1] + ev[2], 1.0, 1e-6);  // stored in single precision
    EXPECT_GE(ev[0], ev[1]);
    EXPECT_GE(ev[1], ev[2]);
    EXPECT_GE(ev[2], 0.0);
  }
}

TEST(Classification, SameResultWithOneOrTwoThreads) {
  const Subdivided s = subdivide("bracket");
  Classification one, two;
  {
    tbb::global_control limit(tbb::global_control::max_allowed_parallelism, 1);
    one = classify(s.sub);
  }
  {
    tbb::global_control limit(tbb::global_control::max_allowed_parallelism, 2);
    two = classify(s.sub);
  }
  EXPECT_EQ(one.classes, two.classes);
  EXPECT_EQ(one.eigenvalues, two.eigenvalues);
}

TEST(Classification, SigmaIsALengthNotARingCount) {
  // Two subdivision densities, same sigma: the cube's classes stay exact on both.
  for (double fraction : {0.04, 0.01}) {
    const Subdivided s = subdivide("cube", fraction);
    const Classification c = classify(s.sub);
    EXPECT_EQ(c.counts[0], 8u) << fraction;
    EXPECT_NEAR(c.sigma, 0.01 * std::sqrt(3.0), 1e-12);
  }
}

}  // namespace
}  // namespace bluenoise

namespace bluenoise {
namespace {

/// M_sub of a shape as the pipeline builds it for N samples, classified with the defaults.
struct AtCount {
  TriangleMesh sub;
  Classification c;
  double r_min = 0.0;
};

AtCount classify_at(const TriangleMesh& input, std::size_t n) {
  AtCount a;
  a.r_min = minimum_radius(surface_area(input), n, kDefaultAlpha);
  a.sub = subdivide_midpoint(input, {.mode = SubdivisionMode::Auto,
                                     .max_edge_length = kAutoEdgeFraction * a.r_min})
              .mesh;
  ClassificationOptions options;
  options.r_min = a.r_min;
  a.c = classify_vertices(a.sub, VertexAdjacency(a.sub), options);
  return a;
}

// M_sub's tensors read through a TensorField (one midpoint level: each new vertex's two sources;
// more levels: interpolated into the field) classify exactly as tensors interpolated here, level
// by level, and stored per M_sub vertex.
TEST(TensorField, ClassifiesLikeTensorsInterpolatedPerVertex) {
  const TriangleMesh vote = make_shape("bracket");
  const double sigma = 0.03 * bounding_box(vote.positions).diagonal();
  const ClassificationOptions options;
  for (int levels : {1, 2}) {
    const SubdividedMesh sub =
        subdivide_midpoint(vote, {.mode = SubdivisionMode::Uniform, .levels = levels});
    const VertexAdjacency vote_adjacency(vote), adjacency(sub.mesh);
    const std::size_t n = vote.positions.size();
    const VoteTensors tensors = vote_tensors(vote, vote_adjacency, n, sigma, options);
    VoteTensors stored = tensors;
    for (const auto& [a, b] : sub.parents) {
      stored.large.push_back(SymmetricTensor::mean(stored.large[a], stored.large[b]));
      stored.small.push_back(SymmetricTensor::mean(stored.small[a], stored.small[b]));
      stored.spread.push_back(0.5f * (stored.spread[a] + stored.spread[b]));
      stored.corner_spread.push_back(0.5f * (stored.corner_spread[a] + stored.corner_spread[b]));
    }
    TensorField field = extend_to_midpoints(tensors, n, sub.parents);
    EXPECT_EQ(field.sources.size(), levels == 1 ? sub.mesh.positions.size() : 0u);
    const Classification viewed =
        classify_vertices(sub.mesh, adjacency, std::move(field), sigma, options);
    const Classification copied =
        classify_vertices(sub.mesh, adjacency, {std::move(stored), {}}, sigma, options);
    EXPECT_GT(viewed.counts[0] + viewed.counts[1], 0u) << levels;
    EXPECT_EQ(viewed.classes, copied.classes) << levels;
    EXPECT_EQ(viewed.eigenvalues, copied.eigenvalues) << levels;
  }
}

TEST(ScaleAware, FilletsBelowTheSpacingAreCreasesAboveAreSmooth) {
  for (std::size_t n : {1000u}) {
    const double r_min = minimum_radius(6.0, n, kDefaultAlpha);  // area of the unit cube
    // r / R_min = 0.1 and 0.2 are creases along the whole of the 12 edges (the large-scale
    // normals form two tight groups); the transition lies between 0.2 and 0.3 (measured), so
    // 0.5, 2 and 5 are smooth. Feature vertices can only fall as the fillet grows.
    double previous = std::numeric_limits<double>::infinity();
    for (double ratio : {0.1, 0.2, 0.5, 2.0, 5.0}) {
      const AtCount a = classify_at(make_filleted_cube(ratio * r_min), n);
      const double sharp = static_cast<double>(a.c.counts[1] + a.c.counts[0]);
      // A crease along the 12 edges (length ~12) has ~12 / h_sub vertices.
      const double crease_vertices = 12.0 / (kAutoEdgeFraction * a.r_min);
      if (ratio < 0.25)
        EXPECT_GT(sharp, 0.8 * crease_vertices) << "N " << n << " r/R_min " << ratio;
      else
        EXPECT_EQ(sharp, 0.0) << "N " << n << " r/R_min " << ratio;
      EXPECT_LE(sharp, previous) << "N " << n << " r/R_min " << ratio;
      previous = sharp;
    }
  }
}

TEST(ScaleAware, CoarseSmoothShapesHaveNoFeatures) {
  for (const char* shape : {"coarse-sphere", "coarse-torus", "blob"})
    for (std::size_t n : {1000u, 2000u, 8000u}) {
      const AtCount a = classify_at(make_shape(shape), n);
      EXPECT_EQ(a.c.counts[0], 0u) << shape << " N " << n;
      EXPECT_EQ(a.c.counts[1], 0u) << shape << " N " << n;
    }
}

TEST(ScaleAware, ConeTipIsTheOnlyCornerAndTheRimIsACrease) {
  for (std::size_t n : {1000u, 3000u}) {
    const AtCount a = classify_at(make_cone(), n);
    ASSERT_EQ(a.c.counts[0], 1u) << "N " << n;
    for (std::size_t v = 0; v < a.sub.positions.size(); ++v) {
      const Vec3& p = a.sub.positions[v];
      if (a.c.classes[v] == VertexClass::Corner) {
        EXPECT_LT((p - Vec3(0, 0, 1)).norm(), a.r_min) << p.transpose();
      }
      const bool rim = std::abs(p.z()) < 1e-12 && std::abs(p.head<2>().norm() - 0.5) < 1e-9;
      if (rim) {
        EXPECT_EQ(a.c.classes[v], VertexClass::Sharp) << p.transpose();
      }
    }
  }
}

TEST(ScaleAware, SaddleVertexIsSmooth) {
  for (std::size_t n : {500u, 2000u}) {
    const AtCount a = classify_at(make_saddle(), n);
    for (std::size_t v = 0; v < a.sub.positions.size(); ++v) {
      const Vec3& p = a.sub.positions[v];
      if (std::max(std::abs(p.x()), std::abs(p.y())) < 0.6) {
        ASSERT_EQ(a.c.classes[v], VertexClass::Smooth) << "N " << n << " at " << p.transpose();
      }
    }
  }
}

TEST(ScaleAware, SigmaFollowsRMinAndThePaperPresetUsesTheDiagonal) {
  const AtCount a = classify_at(make_cube(), 1000);
  EXPECT_NEAR(a.c.sigma, 2.0 * a.r_min, 1e-12);
  EXPECT_NEAR(a.c.sigma_small, 0.5 * a.r_min, 1e-12);
  ClassificationOptions paper = paper_classification();
  paper.r_min = a.r_min;
  EXPECT_NEAR(resolve_sigma(paper, std::sqrt(3.0)), 0.01 * std::sqrt(3.0), 1e-15);
}

}  // namespace
}  // namespace bluenoise

namespace bluenoise {
namespace {

// The cluster statistics against distributions whose two-means split is known in closed form.
std::vector<std::pair<double, double>> samples_of(const std::function<double(double)>& quantile,
                                                  int count) {
  std::vector<std::pair<double, double>> out;
  for (int i = 0; i < count; ++i) out.emplace_back(quantile((i + 0.5) / count), 1.0);
  return out;
}

/// The standard normal quantile by bisection on Phi(x) = erfc(-x / sqrt 2) / 2.
double normal_quantile(double u) {
  double lo = -10.0, hi = 10.0;
  for (int i = 0; i < 100; ++i) {
    const double mid = 0.5 * (lo + hi);
    (0.5 * std::erfc(-mid / std::sqrt(2.0)) < u ? lo : hi) = mid;
  }
  return 0.5 * (lo + hi);
}

TEST(ClusterSpread, TwoTightGroupsAreZeroAndContinuousSpreadsAreNot) {
  // Two equal deltas at +-0.7 rad: no spread at all.
  auto deltas = samples_of([](double u) { return u < 0.5 ? -0.7 : 0.7; }, 200);
  EXPECT_NEAR(cluster_spread(deltas), 0.0, 1e-12);
  // Uniform on [-1, 1]: cut at 0, means +-1/2, within-group std 1/sqrt(12): 1/sqrt(12) / 1.
  auto uniform = samples_of([](double u) { return 2.0 * u - 1.0; }, 4000);
  EXPECT_NEAR(cluster_spread(uniform), 1.0 / std::sqrt(12.0), 2e-3);
  // A Gaussian: means +-sqrt(2/pi), within variance 1 - 2/pi.
  auto gaussian = samples_of(normal_quantile, 20000);
  EXPECT_NEAR(cluster_spread(gaussian),
              std::sqrt(1.0 - 2.0 / std::numbers::pi) / (2.0 * std::sqrt(2.0 / std::numbers::pi)),
              5e-3);
  // Off-plane spread counts as within-group spread: deltas at +-0.5 with an rms 0.1 out of plane.
  auto off = samples_of([](double u) { return u < 0.5 ? -0.5 : 0.5; }, 100);
  EXPECT_NEAR(cluster_spread(off, 100 * 0.01), 0.1, 1e-9);
}

Vec3 from_angles(double polar, double azimuth) {
  return {std::sin(polar) * std::cos(azimuth), std::sin(polar) * std::sin(azimuth),
          std::cos(polar)};
}

TEST(CornerSpread, CornersAndConesMeetAtAPointCapsCreasesAndNoiseDoNot) {
  using Normals = std::vector<std::pair<Vec3, double>>;
  const Normals cube{{Vec3::UnitX(), 1.0}, {Vec3::UnitY(), 1.0}, {Vec3::UnitZ(), 1.0}};
  EXPECT_LT(corner_spread(cube), 1e-9);
  // An unequal corner: three faces of different weights and inclinations, still three points.
  const Normals skew{{Vec3(1, 0, 0.2).normalized(), 1.0},
                     {Vec3(0, 1, 0.5).normalized(), 2.0},
                     {Vec3(-1, -1, 1).normalized(), 0.5}};
  EXPECT_LT(corner_spread(skew), 1e-9);
  Normals cone, cap;
  for (int i = 0; i < 60; ++i)
    cone.emplace_back(from_angles(0.6, 2 * std::numbers::pi * i / 60), 1.0);
  EXPECT_LT(corner_spread(cone), 1e-9);
  // A cap: normals over a disk of polar angles (a rounded tip).
  for (int i = 0; i < 20; ++i)
    for (int j = 0; j < 40; ++j)
      cap.emplace_back(from_angles(1.2 * (i + 0.5) / 20, 2 * std::numbers::pi * j / 40),
                       (i + 0.5) / 20);  // area element ~ polar angle
  EXPECT_GT(corner_spread(cap), 0.25);
  // A crease: two groups, equally inclined from their mean, but not all around it.
  Normals crease;
  for (int i = 0; i < 50; ++i) {
    crease.emplace_back(from_angles(0.7 + 0.01 * (i % 5), 0.0), 1.0);
    crease.emplace_back(from_angles(0.7 + 0.01 * (i % 5), std::numbers::pi), 1.0);
  }
  EXPECT_GT(corner_spread(crease), 0.25);
}

}  // namespace
}  // namespace bluenoise
