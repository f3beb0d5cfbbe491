// SPDX-License-Identifier: MIT
// The Poisson-disk guarantee checked against the true surface, not against the sampler: two
// samples s, t are at least max(R(s), R(t)) apart along the input's surface, for every mode.
//
// Which direction makes each check sound:
// - A LOWER bound L <= geodesic with L >= max(R) PROVES the pair is fine: the chord |s - t| (on
//   any surface), the unrolled distance on a developable tube (exact), the Euclidean distance on
//   a flat convex domain (exact).
// - An UPPER bound U >= geodesic with U < max(R) PROVES a violation: the plane-section path on a
//   convex mesh, the shortest edge path on a finer refinement (both are paths on the surface).
//   These find violations independently of any argument about the sampler, but miss those
//   smaller than their own overestimate.
// - Where the chord is below max(R) (the two sides of a thin wall, of an acute edge), the pair
//   is certified by a breadth-first search written here: from one of the two samples, no vertex
//   chain of M_sub within the Euclidean ball of radius max(R) + longest edge joins them, so no
//   surface path shorter than max(R) does (docs/sampling.md).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <functional>
#include <numbers>
#include <queue>
#include <string>
#include <vector>

#include "bluenoise/mesh_io.h"
#include "bluenoise/mesh_repair.h"
#include "bluenoise/pipeline.h"
#include "bluenoise/shapes.h"
#include "bluenoise/subdivision.h"
#include "test_support.h"

namespace bluenoise {
namespace {

struct Mode {
  std::string name;
  FeatureMode features = FeatureMode::Classify;
  Geodesic geodesic = Geodesic::Fmm;
  CountMode count = CountMode::Approximate;
};

const std::vector<Mode>& all_modes() {
  static const std::vector<Mode> modes = {
      {"fmm classified", FeatureMode::Classify, Geodesic::Fmm, CountMode::Approximate},
      {"fmm uniform", FeatureMode::Uniform, Geodesic::Fmm, CountMode::Approximate},
      {"dijkstra classified", FeatureMode::Classify, Geodesic::Dijkstra, CountMode::Approximate},
      {"dijkstra uniform", FeatureMode::Uniform, Geodesic::Dijkstra, CountMode::Approximate},
      {"exact classified", FeatureMode::Classify, Geodesic::Fmm, CountMode::Exact},
      {"exact uniform", FeatureMode::Uniform, Geodesic::Fmm, CountMode::Exact},
  };
  return modes;
}

PipelineResult run(const TriangleMesh& mesh, std::size_t n, std::uint64_t seed, const Mode& mode) {
  PipelineOptions options;
  options.sampling.target_samples = n;
  options.sampling.seed = seed;
  options.sampling.geodesic = mode.geodesic;
  options.sampling.count = mode.count;
  options.features = mode.features;
  return sample_mesh(mesh, options);
}

/// A pair of samples whose chord is below `factor` times their conflict radius.
struct Pair {
  std::size_t s, t;
  double limit;  ///< max(R(s), R(t))
};

std::vector<Pair> close_pairs(const SampleSet& samples, double factor) {
  std::vector<Pair> pairs;
  for (std::size_t i = 0; i < samples.size(); ++i)
    for (std::size_t j = 0; j < samples.size(); ++j) {
      if (i == j) continue;
      const double limit = std::max(samples.radii[i], samples.radii[j]);
      if ((samples.positions[i] - samples.positions[j]).norm() < factor * limit)
        pairs.push_back({i, j, limit});
    }
  return pairs;
}

/// Length of the plane section through s, t and the origin, from s to t the short way round:
/// on a convex mesh around the origin, a path on the surface, so >= the geodesic distance.
double plane_section_length(const TriangleMesh& mesh, const Vec3& s, const Vec3& t) {
  const Vec3 normal = s.cross(t);
  const Vec3 e1 = s.normalized();
  const Vec3 e2 = normal.cross(s).normalized();
  const double end = std::atan2(t.dot(e2), t.dot(e1));
  std::vector<std::pair<double, Vec3>> crossings;
  for (const auto& tri : mesh.triangles)
    for (int k = 0; k < 3; ++k) {
      const Vec3& a = mesh.positions[tri[k]];
      const Vec3& b = mesh.positions[tri[(k + 1) % 3]];
      const double da = normal.dot(a), db = normal.dot(b);
      if ((da > 0) == (db > 0) || da == db) continue;
      const Vec3 p = a + (b - a) * (da / (da - db));
      const double angle = std::atan2(p.dot(e2), p.dot(e1));
      if (angle > 0 && angle < end) crossings.emplace_back(angle, p);
    }
  std::sort(crossings.begin(), crossings.end(),
            [](const auto& x, const auto& y) { return x.first < y.first; });
  double length = 0;
  Vec3 last = s;
  for (const auto& [angle, p] : crossings) {
    length += (p - last).norm();
    last = p;
  }
  return length + (t - last).norm();
}

/// An open tube: a regular `segments`-gon prism of circumradius r from z = 0 to z = height,
/// without caps. It unrolls isometrically onto a flat strip with period = its perimeter.
TriangleMesh make_open_prism(int segments, double r, double height, int rings) {
  TriangleMesh m;
  for (int j = 0; j <= rings; ++j)
    for (int i = 0; i < segments; ++i) {
      const double a = 2 * std::numbers::pi * i / segments;
      m.positions.emplace_back(r * std::cos(a), r * std::sin(a), height * j / rings);
    }
  auto id = [segments](int i, int j) { return static_cast<Index>(j * segments + i % segments); };
  for (int j = 0; j < rings; ++j)
    for (int i = 0; i < segments; ++i) {
      m.triangles.push_back({id(i, j), id(i + 1, j), id(i + 1, j + 1)});
      m.triangles.push_back({id(i, j), id(i + 1, j + 1), id(i, j + 1)});
    }
  return m;
}

/// Exact geodesic distance on make_open_prism's surface: unroll each point to (arc length
/// along the polygon, z) and take the shortest of the straight lines to t and its two lifts.
double prism_distance(int segments, double r, const Vec3& s, const Vec3& t) {
  const double side = 2 * r * std::sin(std::numbers::pi / segments);
  const double perimeter = segments * side;
  auto unroll = [&](const Vec3& p) {
    double a = std::atan2(p.y(), p.x());
    if (a < 0) a += 2 * std::numbers::pi;
    const int i = std::min(segments - 1, static_cast<int>(a / (2 * std::numbers::pi / segments)));
    const double a0 = 2 * std::numbers::pi * i / segments;
    const Vec3 corner(r * std::cos(a0), r * std::sin(a0), p.z());
    return std::pair{i * side + (p - corner).norm(), p.z()};
  };
  const auto [us, vs] = unroll(s);
  const auto [ut, vt] = unroll(t);
  double best = GeodesicSearch::kInfinity;
  for (int k = -1; k <= 1; ++k) best = std::min(best, std::hypot(ut - us + k * perimeter, vt - vs));
  return best;
}

/// A flat square [0, 1]^2 in z = 0 (two triangles, split `levels` times): a convex planar domain,
/// where the geodesic distance is the Euclidean one.
TriangleMesh make_square(int levels) {
  TriangleMesh m;
  m.positions = {{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0}};
  m.triangles = {{0, 1, 2}, {0, 2, 3}};
  return subdivide_midpoint(m, {.mode = SubdivisionMode::Uniform, .levels = levels}).mesh;
}

TEST(PoissonGuarantee, FlatSquareExactEuclidean) {
  const TriangleMesh square = make_square(3);
  for (const Mode& mode : all_modes())
    for (std::uint64_t seed : {1u, 2u, 3u}) {
      const SampleSet s = run(square, 400, seed, mode).samples;
      ASSERT_GT(s.size(), 200u) << mode.name;
      EXPECT_TRUE(close_pairs(s, 1.0).empty()) << mode.name << " seed " << seed;
    }
}

TEST(PoissonGuarantee, SpherePlaneSectionAndChord) {
  // The sets: the generated sphere, N = 2000, seeds 1 and 2. Every pair's chord (a lower
  // bound of the geodesic) is at least max(R); and, independently, no pair's plane-section path
  // (an upper bound) is shorter than max(R): the check that found the old metric's violations.
  const TriangleMesh sphere = make_shape("sphere");
  for (const Mode& mode : all_modes())
    for (std::uint64_t seed : {1u, 2u}) {
      const SampleSet s = run(sphere, 2000, seed, mode).samples;
      ASSERT_GT(s.size(), 1500u) << mode.name;
      EXPECT_TRUE(close_pairs(s, 1.0).empty()) << mode.name << " seed " << seed;
      std::size_t checked = 0;
      for (const Pair& p : close_pairs(s, 1.1)) {
        const double upper = plane_section_length(sphere, s.positions[p.s], s.positions[p.t]);
        EXPECT_GE(upper * (1 + 1e-12), (s.positions[p.s] - s.positions[p.t]).norm());
        EXPECT_GE(upper, p.limit) << mode.name << " seed " << seed;
        ++checked;
      }
      EXPECT_GT(checked, 100u) << mode.name;  // the pairs near the limit are many
    }
}

TEST(PoissonGuarantee, ThePlaneSectionCheckCatchesThePaperMetric) {
  // The detector has teeth: with the paper's test (graph distances on M_sub, which overestimate)
  // the plane section proves many pairs closer than max(R) along the surface.
  const TriangleMesh sphere = make_shape("sphere");
  PipelineOptions options;
  options.sampling.target_samples = 2000;
  options.sampling.seed = 1;
  options.sampling.geodesic = Geodesic::Dijkstra;
  options.sampling.conflict = ConflictMetric::Search;
  const SampleSet s = sample_mesh(sphere, options).samples;
  std::size_t violations = 0;
  for (const Pair& p : close_pairs(s, 1.0))
    violations += plane_section_length(sphere, s.positions[p.s], s.positions[p.t]) < p.limit;
  EXPECT_GT(violations, 100u);
}

TEST(PoissonGuarantee, OpenTubeExactUnrolledDistance) {
  const int segments = 24;
  const double r = 0.5;
  const TriangleMesh tube = make_open_prism(segments, r, 1.5, 6);
  for (const Mode& mode : all_modes())
    for (std::uint64_t seed : {1u, 2u}) {
      const SampleSet s = run(tube, 600, seed, mode).samples;
      ASSERT_GT(s.size(), 300u) << mode.name;
      double worst = GeodesicSearch::kInfinity;
      for (const Pair& p : close_pairs(s, 1.5))
        worst = std::min(worst,
                         prism_distance(segments, r, s.positions[p.s], s.positions[p.t]) / p.limit);
      EXPECT_GE(worst * (1 + 1e-12), 1.0) << mode.name << " seed " << seed;  // rounding
      EXPECT_LT(worst, 1.5) << mode.name;  // close pairs exist: the check is not empty
    }
}

TEST(PoissonGuarantee, ConvexCylinderPlaneSection) {
  // The closed cylinder is convex around its centre: the plane section through two samples and
  // the origin is a surface path (upper bound), also across the rims.
  const TriangleMesh cylinder = make_shape("cylinder");
  for (const Mode& mode : all_modes()) {
    const SampleSet s = run(cylinder, 800, 4, mode).samples;
    for (const Pair& p : close_pairs(s, 1.1))
      EXPECT_GE(plane_section_length(cylinder, s.positions[p.s], s.positions[p.t]), p.limit)
          << mode.name;
    EXPECT_TRUE(close_pairs(s, 1.0).empty()) << mode.name;
  }
}

/// Shortest edge path between M_sub vertices on `fine` (a refinement of M_sub: a path on the
/// surface, so an upper bound of the geodesic), from `source` up to `radius`.
std::vector<double> edge_paths(const TriangleMesh& fine, const std::vector<std::vector<Index>>& nbr,
                               Index source, double radius) {
  std::vector<double> d(fine.positions.size(), GeodesicSearch::kInfinity);
  using E = std::pair<double, Index>;
  std::priority_queue<E, std::vector<E>, std::greater<>> q;
  d[source] = 0;
  q.emplace(0, source);
  while (!q.empty()) {
    const auto [du, u] = q.top();
    q.pop();
    if (du > d[u] || du > radius) continue;
    for (Index w : nbr[u]) {
      const double nd = du + (fine.positions[w] - fine.positions[u]).norm();
      if (nd < d[w]) d[w] = nd, q.emplace(nd, w);
    }
  }
  return d;
}

/// Whether a chain of edges of `mesh` joins a to b through vertices w with
/// |w - a| < radius + (longest edge at w): if not, no surface path shorter than radius does.
bool joined_within_ball(const TriangleMesh& mesh, const std::vector<std::vector<Index>>& nbr,
                        const std::vector<double>& longest, Index a, Index b, double radius) {
  std::vector<Index> queue = {a};
  std::vector<std::uint8_t> seen(mesh.positions.size(), 0);
  seen[a] = 1;
  for (std::size_t k = 0; k < queue.size(); ++k) {
    if (queue[k] == b) return true;
    for (Index w : nbr[queue[k]])
      if (!seen[w] && (mesh.positions[w] - mesh.positions[a]).norm() < radius + longest[w]) {
        seen[w] = 1;
        queue.push_back(w);
      }
  }
  return false;
}

std::vector<std::vector<Index>> neighbours(const TriangleMesh& m) {
  std::vector<std::vector<Index>> nbr(m.positions.size());
  for (const auto& t : m.triangles)
    for (int i = 0; i < 3; ++i) {
      nbr[t[i]].push_back(t[(i + 1) % 3]);
      nbr[t[(i + 1) % 3]].push_back(t[i]);
    }
  return nbr;
}

TEST(PoissonGuarantee, CadPartsAgainstAFinerMeshAndTheBallCertificate) {
  // Thin walls and acute creases: pairs may be close in space yet far along the surface. Uniform
  // subdivision makes M_sub's vertices (the samples) vertices of a 2-level finer refinement too.
  std::vector<std::pair<std::string, TriangleMesh>> parts = {{"bracket", make_shape("bracket")},
                                                             {"plate3", make_shape("plate3")}};
  if (!testing::shared_mesh_dir().empty())
    parts.emplace_back("fandisk",
                       repair_mesh(read_mesh(testing::shared_mesh("fandisk.obj")).mesh, "f").mesh);
  for (const auto& [name, input] : parts) {
    const TriangleMesh sub =
        subdivide_midpoint(input, {.mode = SubdivisionMode::Uniform, .levels = 1}).mesh;
    const TriangleMesh fine =
        subdivide_midpoint(sub, {.mode = SubdivisionMode::Uniform, .levels = 2}).mesh;
    const auto sub_nbr = neighbours(sub);
    const auto fine_nbr = neighbours(fine);
    std::vector<double> longest(sub.positions.size(), 0.0);
    for (std::size_t v = 0; v < sub.positions.size(); ++v)
      for (Index w : sub_nbr[v])
        longest[v] = std::max(longest[v], (sub.positions[w] - sub.positions[v]).norm());
    std::uint64_t seed = 0;
    for (const Mode& mode : all_modes()) {
      ++seed;  // a different seed per mode: several seeds over the modes, at a test's cost
      PipelineOptions options;
      options.sampling = {
          .target_samples = 500, .seed = seed, .count = mode.count, .geodesic = mode.geodesic};
      options.features = mode.features;
      options.subdivision = SubdivisionMode::Uniform;
      options.subdivision_levels = 1;
      const SampleSet s = sample_mesh(input, options).samples;
      std::vector<Index> at(s.size());
      for (std::size_t i = 0; i < s.size(); ++i) {
        const auto it = std::find(sub.positions.begin(), sub.positions.end(), s.positions[i]);
        ASSERT_NE(it, sub.positions.end()) << "sample " << i << " is not an M_sub vertex";
        at[i] = static_cast<Index>(it - sub.positions.begin());
        ASSERT_EQ(fine.positions[at[i]], s.positions[i]);  // refinement keeps vertices first
      }
      const double r_max = *std::max_element(s.radii.begin(), s.radii.end());
      for (std::size_t i = 0; i < s.size(); ++i) {
        const auto upper = edge_paths(fine, fine_nbr, at[i], 1.2 * r_max);
        for (std::size_t j = 0; j < s.size(); ++j) {
          if (i == j) continue;
          const double limit = std::max(s.radii[i], s.radii[j]);
          EXPECT_GE(upper[at[j]], limit) << name << " " << mode.name << " " << i << "-" << j;
          // Either side's ball failing to join them proves geodesic >= limit.
          if ((s.positions[i] - s.positions[j]).norm() < limit) {
            EXPECT_FALSE(joined_within_ball(sub, sub_nbr, longest, at[i], at[j], limit) &&
                         joined_within_ball(sub, sub_nbr, longest, at[j], at[i], limit))
                << name << " " << mode.name << " samples " << i << ", " << j;
          }
        }
      }
    }
  }
}

}  // namespace
}  // namespace bluenoise
