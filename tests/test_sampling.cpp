// SPDX-License-Identifier: MIT
#include <gtest/gtest.h>

#include <functional>
#include <queue>

#include "bluenoise/classification.h"
#include "bluenoise/errors.h"
#include "bluenoise/mesh_topology.h"
#include "bluenoise/sampling.h"
#include "bluenoise/shapes.h"
#include "bluenoise/subdivision.h"

namespace bluenoise {
namespace {

struct SampledShape {
  TriangleMesh sub;
  VertexAdjacency adjacency;
  Classification classification;
};

SampledShape make_setup(const std::string& shape, std::size_t n, bool features = true) {
  const TriangleMesh input = make_shape(shape);
  const double r_min = minimum_radius(surface_area(input), n, kDefaultAlpha);
  TriangleMesh sub =
      subdivide_midpoint(input, {.mode = SubdivisionMode::Auto, .max_edge_length = 0.5 * r_min})
          .mesh;
  VertexAdjacency adjacency(sub);
  Classification c = features ? classify_vertices(sub, adjacency, {})
                              : uniform_classification(sub.positions.size());
  return {std::move(sub), std::move(adjacency), std::move(c)};
}

/// Dijkstra on the edges written independently of the library: distances from `source` to
/// every vertex within `radius`.
std::vector<double> reference_dijkstra(const TriangleMesh& m, Index source, double radius) {
  std::vector<std::vector<Index>> nbr(m.positions.size());
  for (const auto& t : m.triangles)
    for (int i = 0; i < 3; ++i)
      nbr[t[i]].push_back(t[(i + 1) % 3]), nbr[t[(i + 1) % 3]].push_back(t[i]);
  std::vector<double> d(m.positions.size(), 1e300);
  using E = std::pair<double, Index>;
  std::priority_queue<E, std::vector<E>, std::greater<>> q;
  d[source] = 0;
  q.emplace(0, source);
  while (!q.empty()) {
    auto [du, u] = q.top();
    q.pop();
    if (du > d[u] || du > radius) continue;
    for (Index w : nbr[u]) {
      const double nd = du + (m.positions[w] - m.positions[u]).norm();
      if (nd < d[w]) d[w] = nd, q.emplace(nd, w);
    }
  }
  return d;
}

/// R(v) per M_sub vertex, with each sample's radius as the sampler reports it.
std::vector<double> radii_of(const SampledShape& s, const SamplingResult& r,
                             const SamplingOptions& o) {
  auto radii = vertex_radii(s.classification, r.r_min, o.c);
  for (std::size_t i = 0; i < r.vertices.size(); ++i) radii[r.vertices[i]] = r.samples.radii[i];
  return radii;
}

TEST(Sampling, PaperMetricConflictRuleAndMaximalityUnderIndependentDijkstra) {
  // ConflictMetric::Search with Dijkstra is the paper's test: graph distances on M_sub.
  const SampledShape s = make_setup("bracket", 300);
  const SamplingOptions o{.target_samples = 300,
                          .seed = 3,
                          .geodesic = Geodesic::Dijkstra,
                          .conflict = ConflictMetric::Search};
  const SamplingResult r = sample_surface(s.sub, s.adjacency, s.classification, o);
  const auto radii = radii_of(s, r, o);
  const double r_max = *std::max_element(radii.begin(), radii.end());
  std::vector<std::uint8_t> is_sample(s.sub.positions.size(), 0);
  for (Index v : r.vertices) is_sample[v] = 1;
  std::vector<std::uint8_t> blocked(s.sub.positions.size(), 0);
  for (Index a : r.vertices) {
    const auto d = reference_dijkstra(s.sub, a, r_max * 1.01);
    for (Index b : r.vertices)
      if (b != a) {
        ASSERT_GE(d[b] * (1 + 1e-12), std::max(radii[a], radii[b]));
      }
    for (std::size_t v = 0; v < d.size(); ++v)
      if (d[v] < std::max(radii[a], radii[v])) blocked[v] = 1;
  }
  // Maximal: every vertex is a sample or in conflict with one.
  for (std::size_t v = 0; v < blocked.size(); ++v)
    ASSERT_TRUE(is_sample[v] || blocked[v]) << "vertex " << v << " could still be a sample";
}

/// Every pair of samples has a chord (a lower bound of the surface distance) of at least
/// max(R(s), R(t)), and every other vertex has a sample within a chord of max(R(v), R(s)).
void expect_chord_rule_and_maximality(const SampledShape& s, const SamplingResult& r,
                                      const std::vector<double>& radii) {
  const auto& p = s.sub.positions;
  std::vector<std::uint8_t> blocked(p.size(), 0);
  for (Index a : r.vertices) {
    blocked[a] = 1;
    for (Index b : r.vertices)
      if (b != a) {
        ASSERT_GE((p[a] - p[b]).norm(), std::max(radii[a], radii[b])) << a << " " << b;
      }
    for (std::size_t v = 0; v < p.size(); ++v)
      if ((p[v] - p[a]).norm() < std::max(radii[a], radii[v])) blocked[v] = 1;
  }
  for (std::size_t v = 0; v < blocked.size(); ++v)
    ASSERT_TRUE(blocked[v]) << "vertex " << v << " could still be a sample";
}

TEST(Sampling, ChordMetricKeepsTheRadiusExactlyAndIsMaximal) {
  // plate2 at N = 400: every wall is thicker than the largest radius, so no pair is close in
  // space but far along the surface, and the chord rule applies to all pairs.
  const SampledShape s = make_setup("plate2", 400);
  for (Geodesic g : {Geodesic::Fmm, Geodesic::Dijkstra}) {
    const SamplingOptions o{.target_samples = 400, .seed = 5, .geodesic = g};
    const SamplingResult r = sample_surface(s.sub, s.adjacency, s.classification, o);
    expect_chord_rule_and_maximality(s, r, radii_of(s, r, o));
  }
}

TEST(Sampling, ExactModeKeepsTheConflictRuleAtTheReportedRadii) {
  const SampledShape s = make_setup("bracket", 800);
  const SamplingOptions o{.target_samples = 800, .seed = 2, .count = CountMode::Exact};
  const SamplingResult r = sample_surface(s.sub, s.adjacency, s.classification, o);
  ASSERT_EQ(r.samples.size(), 800u);
  const auto& p = s.sub.positions;
  for (std::size_t i = 0; i < r.vertices.size(); ++i)
    for (std::size_t j = i + 1; j < r.vertices.size(); ++j)
      ASSERT_GE((p[r.vertices[i]] - p[r.vertices[j]]).norm(),
                std::max(r.samples.radii[i], r.samples.radii[j]))
          << i << " " << j;
}

TEST(Sampling, CubeCornersAreSamplesExactly) {
  const SampledShape s = make_setup("cube", 500);
  for (std::uint64_t seed : {0u, 1u, 2u}) {
    const SamplingResult r =
        sample_surface(s.sub, s.adjacency, s.classification, {.target_samples = 500, .seed = seed});
    EXPECT_EQ(r.counts[0], 8u);
    std::size_t corners_hit = 0;
    for (const Vec3& p : r.samples.positions)
      corners_hit += (p.cwiseAbs() - Vec3::Constant(0.5)).norm() < 1e-12;
    EXPECT_EQ(corners_hit, 8u) << "seed " << seed;
  }
}

TEST(Sampling, CornersFirstThenSharpThenSmooth) {
  const SampledShape s = make_setup("bracket", 500);
  const SamplingResult r =
      sample_surface(s.sub, s.adjacency, s.classification, {.target_samples = 500});
  int last = 0;
  for (VertexClass c : r.samples.classes) {
    EXPECT_GE(int(c), last);
    last = int(c);
  }
  EXPECT_GT(r.counts[0], 0u);
  EXPECT_GT(r.counts[1], 0u);
}

TEST(Sampling, SameSeedSameSamplesDifferentSeedDifferent) {
  const SampledShape s = make_setup("bracket", 400);
  const SamplingOptions o{.target_samples = 400, .seed = 11};
  const auto a = sample_surface(s.sub, s.adjacency, s.classification, o);
  const auto b = sample_surface(s.sub, s.adjacency, s.classification, o);
  SamplingOptions other = o;
  other.seed = 12;
  const auto c = sample_surface(s.sub, s.adjacency, s.classification, other);
  EXPECT_EQ(a.vertices, b.vertices);
  EXPECT_EQ(a.samples.radii, b.samples.radii);
  EXPECT_NE(a.vertices, c.vertices);
}

TEST(Sampling, UniformModeUsesTwiceRMinEverywhere) {
  const SampledShape s = make_setup("sphere", 500, /*features=*/false);
  const auto r = sample_surface(s.sub, s.adjacency, s.classification, {.target_samples = 500});
  for (double radius : r.samples.radii) EXPECT_DOUBLE_EQ(radius, 2.0 * r.r_min);
  EXPECT_EQ(r.counts[2], r.samples.size());
}

TEST(Sampling, ApproximateCountLandsNearTarget) {
  for (const std::string shape : {"sphere", "torus", "bracket"}) {
    const SampledShape s = make_setup(shape, 1000);
    const auto r = sample_surface(s.sub, s.adjacency, s.classification, {.target_samples = 1000});
    EXPECT_GT(r.samples.size(), 850u) << shape;
    EXPECT_LT(r.samples.size(), 1150u) << shape;
  }
}

TEST(Sampling, ExactModeGivesExactlyN) {
  for (std::size_t n : {50u, 333u, 2000u}) {
    const SampledShape s = make_setup("bracket", n);
    for (std::uint64_t seed : {1u, 2u}) {
      const auto r = sample_surface(s.sub, s.adjacency, s.classification,
                                    {.target_samples = n, .seed = seed, .count = CountMode::Exact});
      EXPECT_EQ(r.samples.size(), n) << "seed " << seed;
      EXPECT_GE(r.passes, 1u);
      // No vertex twice.
      auto v = r.vertices;
      std::sort(v.begin(), v.end());
      EXPECT_EQ(std::adjacent_find(v.begin(), v.end()), v.end());
    }
  }
}

TEST(Sampling, ExactModeWithFewerSamplesThanCorners) {
  // 8 corners, N = 5: the corners cannot all be kept, and the count is still exact.
  const SampledShape s = make_setup("cube", 5);
  for (std::uint64_t seed : {0u, 1u, 2u}) {
    const auto r = sample_surface(s.sub, s.adjacency, s.classification,
                                  {.target_samples = 5, .seed = seed, .count = CountMode::Exact});
    EXPECT_EQ(r.samples.size(), 5u) << "seed " << seed;
  }
}

TEST(Sampling, ExactModeRefusesMoreSamplesThanVertices) {
  const SampledShape s = make_setup("cube", 10);
  EXPECT_THROW((void)sample_surface(
                   s.sub, s.adjacency, s.classification,
                   {.target_samples = s.sub.positions.size() + 1, .count = CountMode::Exact}),
               Error);
}

}  // namespace
}  // namespace bluenoise
