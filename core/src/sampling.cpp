// SPDX-License-Identifier: MIT
#include "bluenoise/sampling.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <numbers>
#include <span>
#include <string>

#include "bluenoise/errors.h"

namespace bluenoise {
namespace {

/// splitmix64: a tiny, portable generator, so the shuffle is the same on every platform.
class Random {
 public:
  explicit Random(std::uint64_t seed) : state_(seed) {}
  std::uint64_t next() {
    std::uint64_t z = (state_ += 0x9E3779B97F4A7C15ULL);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
    return z ^ (z >> 31);
  }
  /// Uniform in [0, bound), unbiased (rejection).
  std::uint64_t below(std::uint64_t bound) {
    const std::uint64_t limit = -bound % bound;  // 2^64 mod bound
    for (;;) {
      const std::uint64_t r = next();
      if (r >= limit) return r % bound;
    }
  }

 private:
  std::uint64_t state_;
};

/// Corners, then sharp, then smooth vertices; each class shuffled (Fisher-Yates).
std::vector<Index> candidate_order(const Classification& classification, std::uint64_t seed) {
  std::vector<Index> order;
  order.reserve(classification.classes.size());
  Random random(seed);
  for (VertexClass cls : {VertexClass::Corner, VertexClass::Sharp, VertexClass::Smooth}) {
    const std::size_t begin = order.size();
    for (std::size_t v = 0; v < classification.classes.size(); ++v)
      if (classification.classes[v] == cls) order.push_back(static_cast<Index>(v));
    for (std::size_t i = order.size() - begin; i > 1; --i)
      std::swap(order[begin + i - 1], order[begin + random.below(i)]);
  }
  return order;
}

/// The region a conflict test looks at, with distances in the conflict metric: every vertex u
/// with d(v, u) < radius is listed (others may be too, with d >= radius).
class ConflictRegion {
 public:
  ConflictRegion(GeodesicSearch& search, ConflictMetric metric)
      : search_(search), metric_(metric) {}

  /// With `stop` (search metric only) the growth may end at the first vertex u with stop[u].
  std::span<const GeodesicSearch::Visit> around(Index v, double radius,
                                                const std::uint8_t* stop = nullptr) {
    if (metric_ == ConflictMetric::Chord) {
      search_.ball(v, radius);
    } else {
      search_.grow(v, radius, stop);
    }
    return search_.visited();
  }

  GeodesicSearch& search() { return search_; }

 private:
  GeodesicSearch& search_;
  ConflictMetric metric_;
};

/// One maximal dart-throwing pass with radii scale * R(v).
struct Pass {
  std::vector<Index> samples;
  std::size_t trials = 0;
};

/// The paper's trial, each dart reaching only its own radius: v (not yet covered) is rejected
/// when a sample s has d(v, s) < R(v); otherwise it is accepted and every u with d(v, u) < R(v)
/// becomes covered. A pair thus conflicts when d < max(R(s), R(t)): the larger radius is tested
/// from its own side. A rejected dart only removes v itself.
Pass throw_darts(ConflictRegion& region, const std::vector<Index>& order,
                 const std::vector<double>& radii, std::vector<std::uint8_t>& taken,
                 const CancelFlag& cancel) {
  Pass pass;
  std::vector<std::uint8_t> covered(radii.size(), 0);
  std::fill(taken.begin(), taken.end(), 0);
  for (Index v : order) {
    if (covered[v]) continue;
    if ((++pass.trials & 255u) == 0) cancel.check();
    const double radius = radii[v];
    const auto visits = region.around(v, radius, taken.data());
    const bool conflict = std::any_of(visits.begin(), visits.end(), [&](const auto& visit) {
      return taken[visit.vertex] && visit.distance < radius;
    });
    covered[v] = 1;
    if (conflict) continue;
    taken[v] = 1;
    pass.samples.push_back(v);
    for (const auto& [u, d] : visits)
      if (d < radius) covered[u] = 1;
  }
  return pass;
}

/// For each corner with another corner within `reach`, the distance (conflict metric) to the
/// nearest other corner (either direction), as (corner, distance) in vertex order. Sparse: a
/// vector over M_sub would be 8 B per vertex at the sampling stage's memory peak.
using CornerGaps = std::vector<std::pair<Index, double>>;
CornerGaps corner_gaps(ConflictRegion& region, const Classification& classification, double reach) {
  std::vector<Index> corners;
  for (std::size_t v = 0; v < classification.classes.size(); ++v)
    if (classification.classes[v] == VertexClass::Corner) corners.push_back(static_cast<Index>(v));
  std::vector<double> gap(corners.size(), GeodesicSearch::kInfinity);
  auto rank = [&](Index c) {
    return static_cast<std::size_t>(std::lower_bound(corners.begin(), corners.end(), c) -
                                    corners.begin());
  };
  for (std::size_t i = 0; i < corners.size(); ++i) {
    const Index c = corners[i];
    for (const auto& [u, d] : region.around(c, reach)) {
      if (u == c || classification.classes[u] != VertexClass::Corner || !(d < reach)) continue;
      gap[i] = std::min(gap[i], d);
      gap[rank(u)] = std::min(gap[rank(u)], d);
    }
  }
  CornerGaps gaps;
  for (std::size_t i = 0; i < corners.size(); ++i)
    if (gap[i] < GeodesicSearch::kInfinity) gaps.emplace_back(corners[i], gap[i]);
  return gaps;
}

/// The radius of a pass, scale * R(v) with R(v) = r_min * unit_radius(v), except that a corner's
/// radius never reaches the nearest other corner: every corner of the input is a sample, and the
/// conflict rule still holds between corners.
double capped_radius(double scale, double r_min, double unit_radius, double gap) {
  return std::min(scale * (r_min * unit_radius), gap * (1.0 - 1e-9));
}

std::vector<double> scaled_radii(const std::vector<double>& unit_radii, double r_min,
                                 const CornerGaps& gaps, double scale) {
  std::vector<double> scaled(unit_radii.size());
  for (std::size_t v = 0; v < unit_radii.size(); ++v) scaled[v] = scale * (r_min * unit_radii[v]);
  for (const auto& [v, gap] : gaps) scaled[v] = capped_radius(scale, r_min, unit_radii[v], gap);
  return scaled;
}

/// Farthest-point insertion until `target` samples: each step adds the vertex v with the largest
/// key(v) = min over samples s of d(v, s) / max(R(v), R(s)), the distance relative to the
/// conflict radius. A multi-source distance field with its Voronoi owners o(v) gives the upper
/// bound d(v, o(v)) / max(R(v), R(o(v))); the heap holds upper bounds, and the top vertex's
/// exact key is computed by one local search before it is accepted (lazy greedy). Returns the
/// smallest key used.
double insert_farthest(ConflictRegion& region, const std::vector<double>& radii, std::size_t target,
                       std::vector<Index>& samples, std::vector<std::uint8_t>& taken,
                       const CancelFlag& cancel) {
  GeodesicSearch& search = region.search();
  const double r_max = *std::max_element(radii.begin(), radii.end());
  std::vector<double> field(radii.size(), GeodesicSearch::kInfinity);
  std::vector<Index> owner(radii.size(), 0);
  search.relax_field(samples, field, &owner);
  auto upper_bound = [&](Index v) { return field[v] / std::max(radii[v], radii[owner[v]]); };
  using Entry = std::pair<double, Index>;
  std::vector<Entry> heap;
  heap.reserve(radii.size());
  for (std::size_t v = 0; v < radii.size(); ++v)
    if (!taken[v]) heap.emplace_back(upper_bound(static_cast<Index>(v)), static_cast<Index>(v));
  std::make_heap(heap.begin(), heap.end());
  auto push = [&](double key, Index v) {
    heap.emplace_back(key, v);
    std::push_heap(heap.begin(), heap.end());
  };
  double smallest = GeodesicSearch::kInfinity;
  std::size_t steps = 0;
  while (samples.size() < target && !heap.empty()) {
    if ((++steps & 1023u) == 0) cancel.check();
    std::pop_heap(heap.begin(), heap.end());
    const auto [bound, v] = heap.back();
    heap.pop_back();
    if (taken[v]) continue;
    if (const double now = upper_bound(v); now < bound) {  // the field dropped since
      push(now, v);
      continue;
    }
    // Exact key in the conflict metric: only samples within bound * r_max can lower it below
    // the bound (with the chord metric, the others are that far along the surface).
    double key = bound;
    for (const auto& [u, d] : region.around(v, bound * r_max))
      if (taken[u]) key = std::min(key, d / std::max(radii[v], radii[u]));
    if (!heap.empty() && key < heap.front().first) {
      push(key, v);
      continue;
    }
    smallest = std::min(smallest, key);
    taken[v] = 1;
    samples.push_back(v);
    const Index source[] = {v};
    search.relax_field(source, field, &owner);
  }
  return smallest;
}

Vec3 vertex_normal(const TriangleMesh& mesh, const VertexAdjacency& adjacency, Index v) {
  Vec3 sum = Vec3::Zero();
  for (Index f : adjacency.triangles(v)) {
    const auto& [a, b, c] = mesh.triangles[f];
    sum += (mesh.positions[b] - mesh.positions[a]).cross(mesh.positions[c] - mesh.positions[a]);
  }
  const double norm = sum.norm();
  return norm > 0.0 ? Vec3(sum / norm) : Vec3::Zero();
}

}  // namespace

SamplingResult sample_surface(const TriangleMesh& mesh, const VertexAdjacency& adjacency,
                              const Classification& classification,
                              const SamplingOptions& options) {
  return Sampler(mesh, adjacency, classification, options).sample(options);
}

Sampler::Sampler(const TriangleMesh& mesh, const VertexAdjacency& adjacency,
                 const Classification& classification, const SamplingOptions& options)
    : Sampler(mesh, adjacency, classification, vertex_radii(classification, 1.0, options.c),
              options) {}

Sampler::Sampler(const TriangleMesh& mesh, const VertexAdjacency& adjacency,
                 const Classification& classification, std::vector<double> unit_radii,
                 const SamplingOptions& options)
    : mesh_(mesh),
      adjacency_(adjacency),
      classification_(classification),
      fixed_(options),
      area_(surface_area(mesh)),
      unit_radii_(std::move(unit_radii)),
      max_unit_radius_(
          unit_radii_.empty() ? 0.0 : *std::max_element(unit_radii_.begin(), unit_radii_.end())),
      order_(candidate_order(classification, options.seed)),
      search_(mesh, adjacency, options.geodesic),
      taken_(mesh.positions.size(), 0) {
  if (unit_radii_.size() != mesh.positions.size())
    throw Error(ErrorCode::Internal, "Sampler: one radius per vertex expected");
}

std::vector<double> Sampler::radii(double r_min) const {
  // r_min * (R / R_min at R_min = 1) is r_min * (exp + exp), as vertex_radii() computes it.
  std::vector<double> radii(unit_radii_.size());
  for (std::size_t v = 0; v < radii.size(); ++v) radii[v] = r_min * unit_radii_[v];
  return radii;
}

SamplingResult Sampler::sample(const SamplingOptions& options) {
  if (options.seed != fixed_.seed || options.c != fixed_.c || options.geodesic != fixed_.geodesic ||
      options.conflict != fixed_.conflict)
    throw Error(ErrorCode::Internal, "Sampler::sample: seed, metric or c changed");
  const std::size_t n_vertices = mesh_.positions.size();
  const std::size_t target = options.target_samples;
  if (target == 0) throw Error(ErrorCode::Usage, "the target sample count must be at least 1");
  if (!(options.alpha > 0.0)) throw Error(ErrorCode::Usage, "alpha must be positive");
  if (options.count == CountMode::Exact && target > n_vertices)
    throw Error(ErrorCode::Usage, "exact mode asks for " + std::to_string(target) +
                                      " samples but M_sub has only " + std::to_string(n_vertices) +
                                      " vertices; use a finer --subdivision");
  SamplingResult result;
  result.r_min = minimum_radius(area_, target, options.alpha);
  const double r_min = result.r_min;
  const Classification& classification = classification_;
  const TriangleMesh& mesh = mesh_;
  const std::vector<Index>& order = order_;
  ConflictRegion region(search_, options.conflict);
  std::vector<std::uint8_t>& taken = taken_;

  // Exact mode starts ~4% above the calibrated radius so one pass lands a little under N,
  // then fills the largest gaps. A pass that still overshoots is redone at a larger radius.
  // When N is smaller than the number of corners, the corners cannot all be kept: they then
  // compete under the ordinary conflict rule (no cap).
  const bool exact = options.count == CountMode::Exact;
  double scale = exact ? 1.04 : 1.0;
  // r_min * max(unit radius) is the largest radius: multiplying by r_min > 0 keeps the order.
  CornerGaps gaps = corner_gaps(region, classification, 2.0 * (r_min * max_unit_radius_));
  if (exact && classification.counts[0] >= target) gaps.clear();
  Pass pass = throw_darts(region, order, scaled_radii(unit_radii_, r_min, gaps, scale), taken,
                          options.cancel);
  result.trials = pass.trials;
  result.passes = 1;
  if (exact) {
    while (pass.samples.size() > target) {
      if (result.passes == 64)
        throw Error(ErrorCode::Internal,
                    "exact mode did not converge to " + std::to_string(target) + " samples");
      if (result.passes == 8) gaps.clear();
      scale *=
          1.02 * std::sqrt(static_cast<double>(pass.samples.size()) / static_cast<double>(target));
      pass = throw_darts(region, order, scaled_radii(unit_radii_, r_min, gaps, scale), taken,
                         options.cancel);
      result.trials += pass.trials;
      ++result.passes;
    }
    const std::size_t before = pass.samples.size();
    const double ratio =
        insert_farthest(region, radii(r_min), target, pass.samples, taken, options.cancel);
    result.inserted = pass.samples.size() - before;
    // The smallest key is a quotient chord / max(R); scaling R by it can round one ulp above the
    // chord, so the written scale stays a relative 1e-12 below it (the rule then holds in double).
    result.radius_scale = std::min(scale, ratio * (1.0 - 1e-12));
  }

  result.vertices = std::move(pass.samples);
  SampleSet& s = result.samples;
  for (Index v : result.vertices) {
    const auto gap = std::lower_bound(gaps.begin(), gaps.end(), std::pair{v, 0.0});
    s.positions.push_back(mesh.positions[v]);
    s.normals.push_back(vertex_normal(mesh, adjacency_, v));
    s.classes.push_back(classification.classes[v]);
    s.radii.push_back(capped_radius(
        result.radius_scale, r_min, unit_radii_[v],
        gap != gaps.end() && gap->first == v ? gap->second : GeodesicSearch::kInfinity));
    ++result.counts[static_cast<std::size_t>(classification.classes[v])];
  }
  return result;
}

}  // namespace bluenoise
