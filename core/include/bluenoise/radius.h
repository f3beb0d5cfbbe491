// SPDX-License-Identifier: MIT
// The sample radius field (paper section 5) and its normalisation so that one approximate
// dart-throwing pass lands near the requested count N (docs/classification.md, "Counts").
#pragma once

#include <algorithm>
#include <array>
#include <cstddef>
#include <vector>

#include "bluenoise/classification.h"
#include "bluenoise/mesh.h"
#include "bluenoise/mesh_topology.h"

namespace bluenoise {

/// R_min = alpha * sqrt(area / (pi * n)).
[[nodiscard]] double minimum_radius(double area, std::size_t n, double alpha);

/// R(v) = R_min (exp(C lambda2) + exp(C lambda3)), C = c[class of v] (the paper's C_min = C_max).
[[nodiscard]] std::vector<double> vertex_radii(const Classification& classification, double r_min,
                                               const std::array<double, 3>& c);

/// Packing constant of a maximal dart-throwing pass: a region of area A where the conflict
/// radius is R receives kAreaPacking * A / R^2 samples (bench/run_count_calibration.sh measures
/// it on the generated sphere and cube: 0.65 in bench/results/count_calibration.md; random
/// sequential adsorption of disks of radius R/2 jams at coverage 0.547, i.e. 0.70 / R^2, without
/// the restriction to vertices). Creases are not modelled by a constant but simulated (below):
/// on a subdivided crease the sharp vertices form bands two or three vertices wide, so a length
/// summed from their edges overstated the crease length ~2.5x (FANDISK, N = 1000).
inline constexpr double kAreaPacking = 0.66;

/// Expected count of one approximate pass as a function of alpha, for the radius field
/// alpha * sqrt(|M| / (pi N)) * f(v): E(alpha) = area_term / alpha^2 + length_term / alpha +
/// corners. The area term: smooth vertices' area (a third of their faces') at kAreaPacking / R^2.
/// The 1 / alpha term: the crease samples of a simulated feature phase at alpha = 1 (corners,
/// then sharp vertices in the pass's order, with the chord for the distance), less the area
/// term of the smooth vertices within max(R) of one of them (the strip along the creases where
/// no smooth sample fits; its width scales as alpha). Measured on the shared meshes this halves
/// the first pass's miss on CAD parts at small N (docs/classification.md, "Counts").
struct CountModel {
  double area_term = 0.0;
  double length_term = 0.0;
  double corners = 0.0;
  [[nodiscard]] double expected(double alpha) const {
    return area_term / (alpha * alpha) + length_term / alpha + corners;
  }
  /// -d log(E - corners) / d log(alpha): between 1 (creases only) and 2 (area only).
  [[nodiscard]] double exponent(double alpha) const {
    const double a = area_term / (alpha * alpha), b = length_term / alpha;
    return a + b > 0.0 ? std::clamp((2.0 * a + b) / (a + b), 1.0, 3.0) : 2.0;
  }
};

/// `radii`: the radius field at alpha = 1 (vertex_radii() with R_min = minimum_radius(area, N, 1));
/// `order`: the pass's candidate order (Sampler::order()).
[[nodiscard]] CountModel count_model(const TriangleMesh& mesh, const VertexAdjacency& adjacency,
                                     const Classification& classification,
                                     const std::vector<double>& radii,
                                     const std::vector<Index>& order);

/// The alpha with model.expected(alpha) = target (the positive root of the quadratic in
/// 1 / alpha). When the corners alone reach the target, the alpha of the area and length terms
/// giving one sample.
[[nodiscard]] double alpha_for_count(const CountModel& model, double target);

/// Approximate mode with the default alpha redoes the pass, at most kCountCorrections times,
/// while it lands further than kCountTolerance from N: alpha *= (count / N)^(1/p), at most a
/// factor 2 per step, with p from
/// CountModel::exponent() the first time and from the last two passes after that (a secant
/// step); the pass closest to N is kept. Three corrections: the first guess can be off by 2x on
/// feature-rich parts (plate5 at N = 1000: 458), where two secant steps still overshoot.
inline constexpr double kCountTolerance = 0.03;
inline constexpr int kCountCorrections = 3;

}  // namespace bluenoise
