// SPDX-License-Identifier: MIT
// Internal: the unit of length of the point-set measurements (analysis.cpp, spectrum.cpp).
#pragma once

#include <cmath>
#include <cstddef>

namespace bluenoise::detail {

/// Hexagonal-packing spacing 2 sqrt(|M| / (2 sqrt(3) n)): the distance between neighbours of n
/// points packed hexagonally on a surface of area |M| (QualityReport::spacing).
[[nodiscard]] inline double hexagonal_spacing(double area, std::size_t n) {
  return 2.0 * std::sqrt(area / (2.0 * std::sqrt(3.0) * static_cast<double>(n)));
}

}  // namespace bluenoise::detail
