// SPDX-License-Identifier: MIT
// Curvature-adaptive radius (paper section 5) and geodesic dart throwing on the vertices of
// M_sub (paper step 3), with an exact-count mode (docs/design.md §2.4-§2.6).
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <vector>

#include "bluenoise/classification.h"
#include "bluenoise/errors.h"
#include "bluenoise/geodesic.h"
#include "bluenoise/mesh.h"
#include "bluenoise/mesh_topology.h"
#include "bluenoise/radius.h"

namespace bluenoise {

enum class CountMode {
  Approximate,  ///< one maximal pass, as in the paper: the count lands near N
  Exact,        ///< exactly N samples: one maximal pass at a slightly larger radius, then
                ///< farthest-point insertion into the largest gaps
};

/// How dart throwing decides that two vertices conflict (docs/sampling.md has the proofs).
enum class ConflictMetric {
  /// Certified (default): u and v conflict when the chord |u - v| < max(R(u), R(v)), tested
  /// among the vertices of v's surface ball (GeodesicSearch::ball), which holds every vertex
  /// within geodesic distance max(R) of v. The chord never exceeds the geodesic distance, so any
  /// two samples are at least max(R(s), R(t)) apart along the true surface (M_sub lies on the
  /// input's surface), exactly; across a thin wall the far side is not in the ball unless the
  /// surface joins it within the ball. SamplingOptions::geodesic only steers exact mode's
  /// insertion order.
  Chord,
  /// The search's own distance on the edges of M_sub (SamplingOptions::geodesic), as in the
  /// paper: samples are max(R) apart in that metric, measured from each sample of a pair.
  /// `dijkstra` overestimates geodesics (up to ~15%, so true distances can be that much
  /// shorter); `fmm` errs either way by a few percent.
  Search,
};

/// The paper's alpha is 0.65; with accurate geodesics that gives ~1.2-1.5 N samples, so the
/// defaults are calibrated to land near N (bench/results/alpha_calibration.md has the counts):
/// with classification (features shrink the radius and add samples) and without.
inline constexpr double kPaperAlpha = 0.65;
inline constexpr double kDefaultAlpha = 0.77;
inline constexpr double kDefaultUniformAlpha = 0.72;

struct SamplingOptions {
  std::size_t target_samples = 1000;  ///< N, >= 1
  std::uint64_t seed = 0;
  CountMode count = CountMode::Approximate;
  Geodesic geodesic = Geodesic::Fmm;
  ConflictMetric conflict = ConflictMetric::Chord;
  double alpha = kDefaultAlpha;
  /// C_min = C_max per class (corner, sharp, smooth): the paper's 0, -8, -6.
  std::array<double, 3> c = {0.0, -8.0, -6.0};
  /// Polled inside dart throwing and, by the pipeline, between stages (throws Cancelled).
  CancelFlag cancel{};
};

struct SamplingResult {
  SampleSet samples;
  std::vector<Index> vertices;  ///< the M_sub vertex of each sample
  double r_min = 0.0;           ///< R_min = alpha * sqrt(|M| / (pi N))
  std::size_t trials = 0;       ///< darts thrown (region growths started)
  std::size_t passes = 0;       ///< dart-throwing passes (exact mode may need more than one)
  std::size_t inserted = 0;     ///< exact mode: samples added by farthest-point insertion
  double radius_scale = 1.0;    ///< radii written = radius_scale * R(v) (exact mode < or > 1)
  std::array<std::size_t, 3> counts{};  ///< samples per class
};

/// (minimum_radius() and vertex_radii(), the radius field, are in radius.h.)

/// Dart throwing on the vertices of `mesh` (M_sub): corners, then sharp, then smooth vertices,
/// each class in a random order drawn from the seed. Two samples s, t are at least
/// max(R(s), R(t)) apart (radii as reported, so in exact mode radius_scale * R) in the
/// conflict metric: with ConflictMetric::Chord along the true surface, without tolerance; and
/// the result is maximal: every vertex is a sample or conflicts with one.
/// Every corner is a sample: a corner's radius is capped just below the geodesic distance to
/// the nearest other corner (the sample's radius field reports the capped value). Exception:
/// exact mode with N at most the number of corners, where corners compete like other vertices.
/// Sequential and deterministic: same inputs and seed give the same samples.
/// Throws Error(Usage) when exact mode asks for more samples than M_sub has vertices.
[[nodiscard]] SamplingResult sample_surface(const TriangleMesh& mesh,
                                            const VertexAdjacency& adjacency,
                                            const Classification& classification,
                                            const SamplingOptions& options);

/// sample_surface() for several passes over one M_sub (the pipeline's count corrections): what
/// does not depend on N or alpha (M_sub's area, the radius field at R_min = 1, the candidate
/// order, the search's buffers and edge lengths) is computed once, at construction. sample()
/// gives the same result as sample_surface() with the same options; the seed, metric and c must
/// be those given at construction (Error(Internal) otherwise). `mesh`, `adjacency` and
/// `classification` must outlive the Sampler.
class Sampler {
 public:
  Sampler(const TriangleMesh& mesh, const VertexAdjacency& adjacency,
          const Classification& classification, const SamplingOptions& options);
  /// With the radius field at R_min = 1 given: vertex_radii(classification, 1.0, options.c).
  /// The caller may then free classification.eigenvalues first (the pipeline does: they are
  /// 12 B per M_sub vertex, and nothing else reads them).
  Sampler(const TriangleMesh& mesh, const VertexAdjacency& adjacency,
          const Classification& classification, std::vector<double> unit_radii,
          const SamplingOptions& options);
  [[nodiscard]] SamplingResult sample(const SamplingOptions& options);
  /// The radius field at `r_min`: the same doubles as vertex_radii(classification, r_min, c),
  /// from the field at R_min = 1 computed once.
  [[nodiscard]] std::vector<double> radii(double r_min) const;
  [[nodiscard]] double area() const { return area_; }
  /// The candidate order: corners, then sharp, then smooth vertices, each class shuffled.
  [[nodiscard]] const std::vector<Index>& order() const { return order_; }

 private:
  const TriangleMesh& mesh_;
  const VertexAdjacency& adjacency_;
  const Classification& classification_;
  SamplingOptions fixed_;
  double area_;
  std::vector<double> unit_radii_;
  double max_unit_radius_;
  std::vector<Index> order_;
  GeodesicSearch search_;
  std::vector<std::uint8_t> taken_;
};

}  // namespace bluenoise
