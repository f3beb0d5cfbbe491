// SPDX-License-Identifier: MIT
// The unit cube [-0.5, 0.5]^3 as 8 vertices and 12 outward triangles, and the exact truth of
// its samples: corners at the corners, sharp samples on the edges, smooth ones on the faces
// with the face's normal. Used by the Eigen and OpenMesh adapter tests.
#pragma once

#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <set>

namespace bluenoise::testing {

inline constexpr std::array<std::array<double, 3>, 8> kCubeVertices = {{{-0.5, -0.5, -0.5},
                                                                        {0.5, -0.5, -0.5},
                                                                        {0.5, 0.5, -0.5},
                                                                        {-0.5, 0.5, -0.5},
                                                                        {-0.5, -0.5, 0.5},
                                                                        {0.5, -0.5, 0.5},
                                                                        {0.5, 0.5, 0.5},
                                                                        {-0.5, 0.5, 0.5}}};
// Counter-clockwise seen from outside.
inline constexpr std::array<std::array<int, 3>, 12> kCubeFaces = {{{0, 2, 1},
                                                                   {0, 3, 2},
                                                                   {4, 5, 6},
                                                                   {4, 6, 7},
                                                                   {0, 1, 5},
                                                                   {0, 5, 4},
                                                                   {2, 3, 7},
                                                                   {2, 7, 6},
                                                                   {1, 2, 6},
                                                                   {1, 6, 5},
                                                                   {3, 0, 4},
                                                                   {3, 4, 7}}};

/// Checks sample i of a cube sampling: p position, n normal, c class (0 corner, 1 sharp,
/// 2 smooth), r radius. `corners` collects the corner samples' positions (rounded).
inline void expect_cube_sample(const std::array<double, 3>& p, const std::array<double, 3>& n,
                               int c, double r, std::set<std::array<long, 3>>& corners) {
  constexpr double kEps = 1e-9;
  int on_faces = 0;  // coordinates at +-0.5: 3 at a corner, 2 on an edge, 1 inside a face
  int axis = -1;
  for (int k = 0; k < 3; ++k) {
    EXPECT_LE(std::abs(p[k]), 0.5 + kEps);
    if (std::abs(std::abs(p[k]) - 0.5) < kEps) {
      ++on_faces;
      axis = k;
    }
  }
  EXPECT_GT(r, 0.0);
  EXPECT_NEAR(std::hypot(n[0], n[1], n[2]), 1.0, 1e-6);
  switch (c) {
    case 0:
      EXPECT_EQ(on_faces, 3) << "corner sample off the cube's corners";
      corners.insert({std::lround(2 * p[0]), std::lround(2 * p[1]), std::lround(2 * p[2])});
      break;
    case 1:
      EXPECT_EQ(on_faces, 2) << "sharp sample off the cube's edges";
      break;
    case 2:
      ASSERT_EQ(on_faces, 1) << "smooth sample on an edge or corner";
      for (int k = 0; k < 3; ++k)
        EXPECT_NEAR(n[k], k == axis ? std::copysign(1.0, p[axis]) : 0.0, 1e-6) << "normal";
      break;
    default:
      ADD_FAILURE() << "class " << c;
  }
}

}  // namespace bluenoise::testing
