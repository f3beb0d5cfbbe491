// SPDX-License-Identifier: MIT
// Internal: nearest points on triangle meshes, for the remesh measures (Hausdorff distance,
// orientation; remesh/hausdorff.cpp) and the remesh relaxation (projection back onto M_sub;
// remesh/relax.cpp).
#pragma once

#include <Eigen/Geometry>
#include <cstdint>
#include <limits>
#include <vector>

#include "bluenoise/mesh.h"

namespace bluenoise::detail {

/// Closest point on triangle (a, b, c) to p (Ericson, Real-Time Collision Detection 5.1.5).
[[nodiscard]] Vec3 closest_on_triangle(const Vec3& p, const Vec3& a, const Vec3& b, const Vec3& c);

/// AABB tree over a mesh's triangles for nearest-point queries. Immutable after construction;
/// keeps a reference to the mesh, which must outlive it. Queries are thread-safe.
class TriangleTree {
 public:
  explicit TriangleTree(const TriangleMesh& mesh);

  struct Hit {
    double squared_distance = std::numeric_limits<double>::infinity();
    std::uint32_t face = 0;
    Vec3 point = Vec3::Zero();  ///< the nearest point, on triangle `face`
  };

  /// The nearest point of the mesh to p (squared_distance infinite for an empty mesh).
  [[nodiscard]] Hit nearest(const Vec3& p) const;

 private:
  struct Node {
    Eigen::AlignedBox3d box;
    std::uint32_t first = 0;  // leaf: first triangle in order_; inner: left child (right = +1)
    std::uint32_t count = 0;  // leaf: triangles; inner: 0
  };

  void build_into(std::uint32_t slot, std::uint32_t begin, std::uint32_t end);

  const TriangleMesh& mesh_;
  std::vector<std::uint32_t> order_;
  std::vector<Vec3> centroids_;
  std::vector<Node> nodes_;
};

}  // namespace bluenoise::detail
