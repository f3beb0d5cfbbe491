// SPDX-License-Identifier: MIT
// Generated test shapes. Every face is built separately and welded by exact coordinates, so
// shared boundaries are computed with identical arithmetic on both sides (no epsilon welding).
#include "bluenoise/shapes.h"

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
#include "bluenoise/subdivision.h"
#include "shape_builder.h"

namespace bluenoise {
namespace {

using shape_detail::fail_usage;
using shape_detail::kPi;
using shape_detail::MeshBuilder;
using shape_detail::require_at_least;
using shape_detail::require_positive;
using shape_detail::subdivide;
using Vec2 = shape_detail::Vec2;

}  // namespace

TriangleMesh make_cube(double size, int n) {
  require_positive(size, "cube size");
  require_at_least(n, 1, "cube subdivisions");
  const double h = size / 2;
  std::vector<double> g(n + 1);  // symmetric and exact at the ends
  for (int i = 0; i <= n; ++i) g[i] = static_cast<double>(2 * i - n) / n * h;
  MeshBuilder mesh;
  for (int axis = 0; axis < 3; ++axis) {
    const int u = (axis + 1) % 3;
    const int v = (axis + 2) % 3;
    for (const int side : {0, n}) {
      Vec3 outward = Vec3::Zero();
      outward[axis] = side == 0 ? -1.0 : 1.0;
      auto at = [&](int i, int j) {
        Vec3 p;
        p[axis] = g[side];
        p[u] = g[i];
        p[v] = g[j];
        return mesh.vertex(p);
      };
      for (int j = 0; j < n; ++j)
        for (int i = 0; i < n; ++i)
          mesh.quad(at(i, j), at(i + 1, j), at(i + 1, j + 1), at(i, j + 1), outward);
    }
  }
  return mesh.take();
}

TriangleMesh make_icosphere(int levels, double radius) {
  require_at_least(levels, 0, "icosphere levels");
  if (levels > 10)
    fail_usage("icosphere levels must be at most 10 (got " + std::to_string(levels) + ")");
  require_positive(radius, "icosphere radius");
  const double t = (1.0 + std::sqrt(5.0)) / 2.0;
  TriangleMesh mesh;
  mesh.positions = {{-1, t, 0},  {1, t, 0},  {-1, -t, 0}, {1, -t, 0}, {0, -1, t},  {0, 1, t},
                    {0, -1, -t}, {0, 1, -t}, {t, 0, -1},  {t, 0, 1},  {-t, 0, -1}, {-t, 0, 1}};
  for (Vec3& p : mesh.positions) p = p.normalized() * radius;
  mesh.triangles = {{0, 11, 5}, {0, 5, 1},  {0, 1, 7},   {0, 7, 10}, {0, 10, 11},
                    {1, 5, 9},  {5, 11, 4}, {11, 10, 2}, {10, 7, 6}, {7, 1, 8},
                    {3, 9, 4},  {3, 4, 2},  {3, 2, 6},   {3, 6, 8},  {3, 8, 9},
                    {4, 9, 5},  {2, 4, 11}, {6, 2, 10},  {8, 6, 7},  {9, 8, 1}};
  for (int level = 0; level < levels; ++level) {
    MeshBuilder next;  // welds each edge midpoint shared by two triangles
    for (const Triangle& tri : mesh.triangles) {
      std::array<Vec3, 3> p;
      std::array<Vec3, 3> mid;
      for (int k = 0; k < 3; ++k) p[k] = mesh.positions[tri[k]];
      for (int k = 0; k < 3; ++k) mid[k] = ((p[k] + p[(k + 1) % 3]) * 0.5).normalized() * radius;
      std::array<Index, 3> a;
      std::array<Index, 3> b;
      for (int k = 0; k < 3; ++k) a[k] = next.vertex(p[k]);
      for (int k = 0; k < 3; ++k) b[k] = next.vertex(mid[k]);
      next.triangle(a[0], b[0], b[2], p[0]);
      next.triangle(a[1], b[1], b[0], p[1]);
      next.triangle(a[2], b[2], b[1], p[2]);
      next.triangle(b[0], b[1], b[2], mid[0] + mid[1] + mid[2]);
    }
    mesh = next.take();
  }
  if (levels == 0) {
    MeshBuilder oriented;  // orient the base icosahedron outward as well
    for (const Triangle& tri : mesh.triangles) {
      const Vec3 c = mesh.positions[tri[0]] + mesh.positions[tri[1]] + mesh.positions[tri[2]];
      oriented.triangle(oriented.vertex(mesh.positions[tri[0]]),
                        oriented.vertex(mesh.positions[tri[1]]),
                        oriented.vertex(mesh.positions[tri[2]]), c);
    }
    mesh = oriented.take();
  }
  return mesh;
}

TriangleMesh make_cylinder(double radius, double height, int segments, int rings) {
  require_positive(radius, "cylinder radius");
  require_positive(height, "cylinder height");
  require_at_least(segments, 3, "cylinder segments");
  require_at_least(rings, 1, "cylinder rings");
  std::vector<Vec2> rim(segments);
  for (int j = 0; j < segments; ++j) {
    const double angle = 2 * kPi * j / segments;
    rim[j] = Vec2(radius * std::cos(angle), radius * std::sin(angle));
  }
  const std::vector<double> zs = subdivide(-height / 2, height / 2, rings);
  MeshBuilder mesh;
  auto at = [&](int j, double z) {
    return mesh.vertex(Vec3(rim[j % segments].x(), rim[j % segments].y(), z));
  };
  for (int i = 0; i < rings; ++i) {
    for (int j = 0; j < segments; ++j) {
      const double angle = 2 * kPi * (j + 0.5) / segments;
      mesh.quad(at(j, zs[i]), at(j + 1, zs[i]), at(j + 1, zs[i + 1]), at(j, zs[i + 1]),
                Vec3(std::cos(angle), std::sin(angle), 0.0));
    }
  }
  for (const double z : {zs.front(), zs.back()}) {
    const Index centre = mesh.vertex(Vec3(0.0, 0.0, z));
    const Vec3 outward(0.0, 0.0, z < 0 ? -1.0 : 1.0);
    for (int j = 0; j < segments; ++j) mesh.triangle(centre, at(j, z), at(j + 1, z), outward);
  }
  return mesh.take();
}

TriangleMesh make_torus(double major_radius, double minor_radius, int nu, int nv) {
  require_positive(minor_radius, "torus minor radius");
  if (!(major_radius > minor_radius) || !std::isfinite(major_radius))
    fail_usage("torus major radius must exceed the minor radius");
  require_at_least(nu, 3, "torus nu");
  require_at_least(nv, 3, "torus nv");
  MeshBuilder mesh;
  auto point = [&](int i, int j) {
    const double u = 2 * kPi * (i % nu) / nu;
    const double v = 2 * kPi * (j % nv) / nv;
    const double ring = major_radius + minor_radius * std::cos(v);
    return Vec3(ring * std::cos(u), ring * std::sin(u), minor_radius * std::sin(v));
  };
  for (int i = 0; i < nu; ++i) {
    for (int j = 0; j < nv; ++j) {
      const Vec3 c = (point(i, j) + point(i + 1, j) + point(i + 1, j + 1) + point(i, j + 1)) / 4;
      const Vec3 core = major_radius * Vec3(c.x(), c.y(), 0.0).normalized();
      mesh.quad(mesh.vertex(point(i, j)), mesh.vertex(point(i + 1, j)),
                mesh.vertex(point(i + 1, j + 1)), mesh.vertex(point(i, j + 1)), c - core);
    }
  }
  return mesh.take();
}

TriangleMesh make_filleted_cube(double fillet_radius, double size, int n, int fillet_segments) {
  require_positive(size, "cube size");
  const double h = size / 2;
  const double r = fillet_radius;
  if (!(r > 0.0) || !(r < h))
    fail_usage("fillet radius must be in (0, size / 2) (got " + std::to_string(r) + ")");
  require_at_least(n, 1, "cube subdivisions");
  require_at_least(fillet_segments, 1, "fillet segments");
  std::vector<double> g = subdivide(-h, -h + r, fillet_segments);
  const std::vector<double> mid = subdivide(-h + r, h - r, n);
  g.insert(g.end(), mid.begin() + 1, mid.end());
  for (int i = 1; i <= fillet_segments; ++i) g.push_back(-g[fillet_segments - i]);
  const int m = static_cast<int>(g.size()) - 1;
  auto rounded = [&](const Vec3& p) {
    const Vec3 c = p.cwiseMax(-(h - r)).cwiseMin(h - r);
    const Vec3 d = p - c;
    return Vec3(c + r * d / d.norm());
  };
  MeshBuilder mesh;
  for (int axis = 0; axis < 3; ++axis) {
    const int u = (axis + 1) % 3;
    const int v = (axis + 2) % 3;
    for (const double side : {-h, h}) {
      auto at = [&](int i, int j) {
        Vec3 p;
        p[axis] = side;
        p[u] = g[i];
        p[v] = g[j];
        return rounded(p);
      };
      for (int j = 0; j < m; ++j)
        for (int i = 0; i < m; ++i) {
          const Vec3 centre = at(i, j) + at(i + 1, j + 1);
          mesh.quad(mesh.vertex(at(i, j)), mesh.vertex(at(i + 1, j)), mesh.vertex(at(i + 1, j + 1)),
                    mesh.vertex(at(i, j + 1)), centre);
        }
    }
  }
  return mesh.take();
}

TriangleMesh make_cone(double radius, double height, int segments, int rings) {
  require_positive(radius, "cone radius");
  require_positive(height, "cone height");
  require_at_least(segments, 3, "cone segments");
  require_at_least(rings, 1, "cone rings");
  MeshBuilder mesh;
  const Vec3 apex(0, 0, height);
  auto ring_point = [&](int ring, int k, double z_of_ring) {  // ring 0 = centre
    const double t = static_cast<double>(ring) / rings;
    const double a = 2.0 * kPi * (k % segments) / segments;
    return Vec3(t * radius * std::cos(a), t * radius * std::sin(a), z_of_ring);
  };
  for (int k = 0; k < segments; ++k) {
    for (int ring = 0; ring < rings; ++ring) {
      const double t0 = static_cast<double>(ring) / rings,
                   t1 = static_cast<double>(ring + 1) / rings;
      // side: from the apex (ring 0) down to the rim
      const Vec3 a0 = ring_point(ring, k, height * (1 - t0)),
                 a1 = ring_point(ring, k + 1, height * (1 - t0));
      const Vec3 b0 = ring_point(ring + 1, k, height * (1 - t1)),
                 b1 = ring_point(ring + 1, k + 1, height * (1 - t1));
      const Vec3 out = (b0 + b1) - Vec3(0, 0, 2.0 * height * (1 - t1)) + Vec3(0, 0, 0.5 * radius);
      if (ring == 0) {
        mesh.triangle(mesh.vertex(apex), mesh.vertex(b0), mesh.vertex(b1), out);
      } else {
        mesh.quad(mesh.vertex(a0), mesh.vertex(b0), mesh.vertex(b1), mesh.vertex(a1), out);
      }
      // base at z = 0
      const Vec3 c0 = ring_point(ring, k, 0.0), c1 = ring_point(ring, k + 1, 0.0);
      const Vec3 d0 = ring_point(ring + 1, k, 0.0), d1 = ring_point(ring + 1, k + 1, 0.0);
      const Vec3 down(0, 0, -1);
      if (ring == 0) {
        mesh.triangle(mesh.vertex(c0), mesh.vertex(d0), mesh.vertex(d1), down);
      } else {
        mesh.quad(mesh.vertex(c0), mesh.vertex(d0), mesh.vertex(d1), mesh.vertex(c1), down);
      }
    }
  }
  return mesh.take();
}

TriangleMesh make_saddle(double k, int n) {
  require_at_least(n, 2, "saddle subdivisions");
  const std::vector<double> g = subdivide(-1.0, 1.0, n);
  MeshBuilder mesh;
  auto at = [&](int i, int j) {
    return mesh.vertex(Vec3(g[i], g[j], k * (g[i] * g[i] - g[j] * g[j])));
  };
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < n; ++i)
      mesh.quad(at(i, j), at(i + 1, j), at(i + 1, j + 1), at(i, j + 1), Vec3(0, 0, 1));
  return mesh.take();
}

TriangleMesh make_blob(int levels) {
  TriangleMesh mesh = make_icosphere(levels, 1.0);
  for (Vec3& p : mesh.positions)
    p *= 1.0 + 0.15 * std::sin(2.0 * p.x()) * std::sin(3.0 * p.y()) * std::cos(p.z());
  return mesh;
}

void add_gaussian_noise(TriangleMesh& mesh, double fraction, std::uint64_t seed) {
  const double sd = fraction * bounding_box(mesh.positions).diagonal();
  std::uint64_t state = seed;
  auto uniform = [&] {  // splitmix64 -> (0, 1)
    std::uint64_t z = (state += 0x9E3779B97F4A7C15ULL);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
    z ^= z >> 31;
    return (static_cast<double>(z >> 11) + 0.5) * 0x1.0p-53;
  };
  for (Vec3& p : mesh.positions)
    for (int axis = 0; axis < 3; ++axis)
      p[axis] += sd * std::sqrt(-2.0 * std::log(uniform())) * std::cos(2.0 * kPi * uniform());
}

std::vector<std::string> shape_names() {
  std::vector<std::string> names{"cube", "sphere", "cylinder", "torus"};
  for (int k = 1; k <= 9; ++k) names.push_back("plate" + std::to_string(k));
  names.emplace_back("bracket");
  return names;
}

namespace {

/// The number after ':' in "name:number", or fail_usage.
double shape_parameter(const std::string& name, std::size_t colon) {
  const std::string text = name.substr(colon + 1);
  std::size_t used = 0;
  double value = 0.0;
  try {
    value = std::stod(text, &used);
  } catch (const std::exception&) {
    used = 0;
  }
  if (used == 0 || used != text.size() || !std::isfinite(value))
    fail_usage("shape '" + name + "': '" + text + "' is not a number");
  return value;
}

TriangleMesh make_plain_shape(const std::string& name) {
  if (name == "cube") return make_cube();
  if (name == "sphere") return make_icosphere(3);
  if (name == "cylinder") return make_cylinder();
  if (name == "torus") return make_torus();
  if (name == "bracket") return make_bracket();
  if (name == "coarse-sphere") return make_icosphere(2);
  if (name == "coarse-torus") return make_torus(1.0, 0.35, 24, 16);
  if (name == "blob") return make_blob(2);
  if (name == "cone") return make_cone();
  if (name == "saddle") return make_saddle();
  if (name.size() == 6 && name.starts_with("plate") && name[5] >= '1' && name[5] <= '9')
    return make_plate_with_holes(name[5] - '0');
  std::string known;
  for (const std::string& n : shape_names()) known += (known.empty() ? "" : ", ") + n;
  fail_usage("unknown shape '" + name + "'; known: " + known +
             ", coarse-sphere, coarse-torus, blob, cone, saddle, filleted-cube:R, "
             "cube-noise:F, bracket-noise:F, plateK-noise:F");
}

}  // namespace

TriangleMesh make_shape(const std::string& name) {
  const std::size_t colon = name.find(':');
  if (colon == std::string::npos) return make_plain_shape(name);
  const double value = shape_parameter(name, colon);
  const std::string base = name.substr(0, colon);
  if (base == "filleted-cube") return make_filleted_cube(value);
  if (base.ends_with("-noise")) {
    const std::string plain = base.substr(0, base.size() - 6);
    if (plain != "cube" && plain != "bracket" && !plain.starts_with("plate"))
      fail_usage("shape '" + name + "': noise is for cube, bracket and plate1..plate9");
    if (!(value >= 0.0) || value > 0.1)
      fail_usage("shape '" + name + "': the noise fraction must be in [0, 0.1]");
    TriangleMesh mesh = make_plain_shape(plain);
    const double h = 0.01 * bounding_box(mesh.positions).diagonal();
    mesh = subdivide_midpoint(mesh, {.mode = SubdivisionMode::Auto, .max_edge_length = h}).mesh;
    add_gaussian_noise(mesh, value);
    return mesh;
  }
  fail_usage("shape '" + name + "': only filleted-cube:R and NAME-noise:F take a parameter");
}

}  // namespace bluenoise
