// SPDX-License-Identifier: MIT
// Internal: one 64-bit hash key for a cell of a uniform 3D grid, shared by the grids in
// classification/ (bend-vertex neighbourhoods, dense-input cells) and radius.cpp (feature samples).
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>

namespace bluenoise::detail {

/// A grid cell's integer coordinates; each must lie in [-kCellBias, kCellBias) to be packed.
using GridCell = std::array<std::int64_t, 3>;

/// Cells per axis in [-2^20, 2^20): 21 bits each once biased, three axes in one 64-bit key.
inline constexpr std::int64_t kCellBias = std::int64_t{1} << 20;

/// The cell's key: x in bits 0..20, y in 21..41, z in 42..62, each biased by kCellBias.
[[nodiscard]] constexpr std::uint64_t pack_cell(const GridCell& c) {
  auto part = [](std::int64_t x) { return static_cast<std::uint64_t>(x + kCellBias); };
  return part(c[0]) | part(c[1]) << 21 | part(c[2]) << 42;
}

/// The cell holding a point whose coordinates are given in cell units, clamped one cell inside
/// the packable range so that its 26 neighbours can be packed too.
[[nodiscard]] inline GridCell clamped_cell(double x, double y, double z) {
  auto c = [](double u) {
    return std::clamp(static_cast<std::int64_t>(std::floor(u)), -kCellBias + 1, kCellBias - 2);
  };
  return {c(x), c(y), c(z)};
}

/// The cell whose key pack_cell returned.
[[nodiscard]] constexpr GridCell unpack_cell(std::uint64_t k) {
  auto part = [&](int shift) {
    return static_cast<std::int64_t>((k >> shift) & 0x1FFFFF) - kCellBias;
  };
  return {part(0), part(21), part(42)};
}

}  // namespace bluenoise::detail
