// SPDX-License-Identifier: MIT
// Internal: what the shape generators share (shapes.cpp, shapes_prism.cpp): argument checks,
// exact subdivision of segments and the welding mesh builder.
#pragma once

#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <cmath>
#include <map>
#include <numbers>
#include <string>
#include <utility>
#include <vector>

#include "bluenoise/errors.h"
#include "bluenoise/mesh.h"

namespace bluenoise::shape_detail {

using Vec2 = Eigen::Vector2d;
inline constexpr double kPi = std::numbers::pi;

[[noreturn]] inline void fail_usage(const std::string& message) {
  throw Error(ErrorCode::Usage, message);
}

[[noreturn]] inline void fail_internal(const std::string& message) {
  throw Error(ErrorCode::Internal, "shape generator: " + message);
}

inline void require_positive(double value, const char* what) {
  if (!(value > 0.0) || !std::isfinite(value))
    fail_usage(std::string(what) + " must be positive and finite (got " + std::to_string(value) +
               ")");
}

inline void require_at_least(int value, int minimum, const char* what) {
  if (value < minimum)
    fail_usage(std::string(what) + " must be at least " + std::to_string(minimum) + " (got " +
               std::to_string(value) + ")");
}

inline int rounded_count(double value) { return std::max(1, static_cast<int>(std::lround(value))); }

// n + 1 values from a to b; the ends are exact.
inline std::vector<double> subdivide(double a, double b, int n) {
  std::vector<double> values(n + 1);
  for (int i = 0; i <= n; ++i) values[i] = a + (b - a) * i / n;
  values.front() = a;
  values.back() = b;
  return values;
}

// n + 1 points from a to b; the ends are exact and a coordinate that is constant stays exact.
inline std::vector<Vec2> subdivide(const Vec2& a, const Vec2& b, int n) {
  const std::vector<double> xs = subdivide(a.x(), b.x(), n);
  const std::vector<double> ys = subdivide(a.y(), b.y(), n);
  std::vector<Vec2> points(n + 1);
  for (int i = 0; i <= n; ++i) points[i] = Vec2(xs[i], ys[i]);
  return points;
}

// Collects triangles. Vertices with identical coordinates are welded; each triangle is oriented
// so that its normal points along the outward direction it is given.
class MeshBuilder {
 public:
  Index vertex(const Vec3& p) {
    const std::array<double, 3> key{p.x() + 0.0, p.y() + 0.0, p.z() + 0.0};  // -0 -> +0
    const auto [it, inserted] = index_.try_emplace(key, static_cast<Index>(mesh_.positions.size()));
    if (inserted) mesh_.positions.emplace_back(key[0], key[1], key[2]);
    return it->second;
  }

  void triangle(Index a, Index b, Index c, const Vec3& outward) {
    const auto& p = mesh_.positions;
    const double side = (p[b] - p[a]).cross(p[c] - p[a]).dot(outward);
    if (a == b || b == c || c == a || side == 0.0) fail_internal("degenerate triangle");
    mesh_.triangles.push_back(side > 0.0 ? Triangle{a, b, c} : Triangle{a, c, b});
  }

  // a, b, c, d in cyclic order; split along the shorter diagonal.
  void quad(Index a, Index b, Index c, Index d, const Vec3& outward) {
    const auto& p = mesh_.positions;
    if ((p[a] - p[c]).squaredNorm() <= (p[b] - p[d]).squaredNorm()) {
      triangle(a, b, c, outward);
      triangle(a, c, d, outward);
    } else {
      triangle(a, b, d, outward);
      triangle(b, c, d, outward);
    }
  }

  TriangleMesh take() { return std::move(mesh_); }

 private:
  std::map<std::array<double, 3>, Index> index_;
  TriangleMesh mesh_;
};

}  // namespace bluenoise::shape_detail
