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

namespace bluenoise {
namespace {

using Vec2 = Eigen::Vector2d;
constexpr double kPi = std::numbers::pi;

[[noreturn]] void fail_usage(const std::string& message) { throw Error(ErrorCode::Usage, message); }

[[noreturn]] void fail_internal(const std::string& message) {
  throw Error(ErrorCode::Internal, "shape generator: " + message);
}

void require_positive(double value, const char* what) {
  if (!(value > 0.0) || !std::isfinite(value))
    fail_usage(std::string(what) + " must be positive and finite (got " + std::to_string(value) +
               ")");
}

void require_at_least(int value, int minimum, const char* what) {
  if (value < minimum)
    fail_usage(std::string(what) + " must be at least " + std::to_string(minimum) + " (got " +
               std::to_string(value) + ")");
}

int rounded_count(double value) { return std::max(1, static_cast<int>(std::lround(value))); }

// n + 1 values from a to b; the ends are exact.
std::vector<double> subdivide(double a, double b, int n) {
  std::vector<double> values(n + 1);
  for (int i = 0; i <= n; ++i) values[i] = a + (b - a) * i / n;
  values.front() = a;
  values.back() = b;
  return values;
}

// n + 1 points from a to b; the ends are exact and a coordinate that is constant stays exact.
std::vector<Vec2> subdivide(const Vec2& a, const Vec2& b, int n) {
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

// Prismatic parts (plate, bracket): a planar profile in the (x, z) plane, meshed with structured
// quad blocks, is extruded along y over [0, 1]. A through-hole crosses two parallel faces of the
// extrusion; around it each face gets a square cell (side 1, spanning the full width) whose
// boundary points are radially joined to the hole circle by rings of quads.

constexpr double kHalf = 0.5;  // half the width, and half a hole cell's side

// Offsets of the points on one side of a hole cell: o[0] = -1/2 .. o[m] = 1/2, the radial
// projections of m + 1 equally spaced angles in [-45, 45] degrees.
struct CellLayout {
  int m = 8;  // segments / 4
  std::vector<double> offsets;
};

CellLayout make_cell_layout(int segments, const char* shape) {
  if (segments < 8 || segments % 4 != 0)
    fail_usage(std::string(shape) + " segments must be a multiple of 4 and at least 8 (got " +
               std::to_string(segments) + ")");
  CellLayout layout;
  layout.m = segments / 4;
  const int m = layout.m;
  layout.offsets.resize(m + 1);
  for (int k = 1; k < m; ++k) layout.offsets[k] = kHalf * std::tan(kPi / 4 * (2.0 * k - m) / m);
  layout.offsets.front() = -kHalf;
  layout.offsets.back() = kHalf;
  return layout;
}

// Coordinates from s0 to s1 along one side of the profile: cells (one per centre, in increasing
// order) with their offsets, and uniform strips of spacing about 1/m in between.
std::vector<double> arm_coords(double s0, double s1, const std::vector<double>& centres,
                               const CellLayout& layout) {
  std::vector<double> values{s0};
  auto strip_to = [&](double end) {
    const double start = values.back();
    if (end < start) fail_internal("hole cells overlap or leave the face");
    if (end == start) return;
    const std::vector<double> strip =
        subdivide(start, end, rounded_count((end - start) * layout.m));
    values.insert(values.end(), strip.begin() + 1, strip.end());
  };
  for (const double c : centres) {
    strip_to(c + layout.offsets.front());
    for (int k = 1; k <= layout.m; ++k) values.push_back(c + layout.offsets[k]);
  }
  strip_to(s1);
  return values;
}

std::vector<Vec2> points_at_z(const std::vector<double>& xs, double z) {
  std::vector<Vec2> points;
  for (const double x : xs) points.emplace_back(x, z);
  return points;
}

std::vector<Vec2> points_at_x(double x, const std::vector<double>& zs) {
  std::vector<Vec2> points;
  for (const double z : zs) points.emplace_back(x, z);
  return points;
}

// A planar quad mesh in (x, z), quads counter-clockwise, points welded by exact coordinates.
class Profile {
 public:
  // A structured block bounded by bottom (p00 -> p10), top (p01 -> p11), left (p00 -> p01) and
  // right (p10 -> p11). Boundary points are used as given (so neighbours sharing a side pass the
  // same points); interior points blend them (Coons patch).
  void add_block(const std::vector<Vec2>& bottom, const std::vector<Vec2>& top,
                 const std::vector<Vec2>& left, const std::vector<Vec2>& right) {
    if (bottom.size() != top.size() || left.size() != right.size() || bottom.size() < 2 ||
        left.size() < 2 || bottom.front() != left.front() || bottom.back() != right.front() ||
        top.front() != left.back() || top.back() != right.back())
      fail_internal("inconsistent profile block");
    const int nu = static_cast<int>(bottom.size()) - 1;
    const int nv = static_cast<int>(left.size()) - 1;
    std::vector<Index> ids((nu + 1) * (nv + 1));
    auto id = [&](int i, int j) -> Index& { return ids[j * (nu + 1) + i]; };
    for (int j = 0; j <= nv; ++j) {
      for (int i = 0; i <= nu; ++i) {
        Vec2 p;
        if (j == 0) {
          p = bottom[i];
        } else if (j == nv) {
          p = top[i];
        } else if (i == 0) {
          p = left[j];
        } else if (i == nu) {
          p = right[j];
        } else {
          const double u = static_cast<double>(i) / nu;
          const double v = static_cast<double>(j) / nv;
          p = (1 - v) * bottom[i] + v * top[i] + (1 - u) * left[j] + u * right[j] -
              ((1 - u) * (1 - v) * bottom.front() + u * (1 - v) * bottom.back() +
               (1 - u) * v * top.front() + u * v * top.back());
        }
        id(i, j) = point(p);
      }
    }
    for (int j = 0; j < nv; ++j)
      for (int i = 0; i < nu; ++i)
        add_quad({id(i, j), id(i + 1, j), id(i + 1, j + 1), id(i, j + 1)});
  }

  [[nodiscard]] const std::vector<Vec2>& points() const { return points_; }
  [[nodiscard]] const std::vector<std::array<Index, 4>>& quads() const { return quads_; }

  // Directed boundary edges (interior on the left), in a deterministic order.
  [[nodiscard]] std::vector<std::pair<Index, Index>> boundary_edges() const {
    std::map<std::pair<Index, Index>, int> uses;
    for (const auto& q : quads_)
      for (int k = 0; k < 4; ++k)
        if (++uses[{q[k], q[(k + 1) % 4]}] > 1) fail_internal("profile quads overlap");
    std::vector<std::pair<Index, Index>> edges;
    for (const auto& q : quads_)
      for (int k = 0; k < 4; ++k)
        if (!uses.contains({q[(k + 1) % 4], q[k]})) edges.emplace_back(q[k], q[(k + 1) % 4]);
    return edges;
  }

 private:
  Index point(const Vec2& p) {
    const std::array<double, 2> key{p.x() + 0.0, p.y() + 0.0};
    const auto [it, inserted] = index_.try_emplace(key, static_cast<Index>(points_.size()));
    if (inserted) points_.emplace_back(key[0], key[1]);
    return it->second;
  }

  void add_quad(std::array<Index, 4> q) {
    double area2 = 0.0;
    for (int k = 0; k < 4; ++k) {
      const Vec2& a = points_[q[k]];
      const Vec2& b = points_[q[(k + 1) % 4]];
      area2 += a.x() * b.y() - b.x() * a.y();
    }
    if (area2 == 0.0) fail_internal("degenerate profile quad");
    if (area2 < 0.0) std::swap(q[1], q[3]);
    quads_.push_back(q);
  }

  std::map<std::array<double, 2>, Index> index_;
  std::vector<Vec2> points_;
  std::vector<std::array<Index, 4>> quads_;
};

// A round hole along profile coordinate `axis` (0 = x, 1 = z) through the faces at plane0 and
// plane1, centred at `centre` in the other profile coordinate and at y = 1/2.
struct Hole {
  int axis = 1;
  double centre = 0.0;
  double plane0 = 0.0;
  double plane1 = 0.0;
  double radius = 0.3;
};

class PrismBuilder {
 public:
  PrismBuilder(const Profile& profile, const CellLayout& layout, std::vector<Hole> holes)
      : profile_(profile), layout_(layout), holes_(std::move(holes)) {
    ys_ = arm_coords(0.0, 2 * kHalf, {kHalf}, layout_);
  }

  TriangleMesh build() {
    add_sides();
    add_walls();
    for (const Hole& hole : holes_) add_hole(hole);
    return mesh_.take();
  }

 private:
  static int axis3(int profile_axis) { return profile_axis == 0 ? 0 : 2; }

  Index lift(Index profile_point, double y) {
    const Vec2& p = profile_.points()[profile_point];
    return mesh_.vertex(Vec3(p.x(), y, p.y()));
  }

  // The two faces y = 0 and y = 1 are the profile itself.
  void add_sides() {
    for (const double y : {ys_.front(), ys_.back()}) {
      const Vec3 outward(0.0, y == ys_.front() ? -1.0 : 1.0, 0.0);
      for (const auto& q : profile_.quads())
        mesh_.quad(lift(q[0], y), lift(q[1], y), lift(q[2], y), lift(q[3], y), outward);
    }
  }

  [[nodiscard]] bool in_hole_cell(const Vec2& a, const Vec2& b) const {
    for (const Hole& h : holes_) {
      const int u = 1 - h.axis;
      if (a[h.axis] != b[h.axis] || (a[h.axis] != h.plane0 && a[h.axis] != h.plane1)) continue;
      if (std::min(a[u], b[u]) >= h.centre - kHalf && std::max(a[u], b[u]) <= h.centre + kHalf)
        return true;
    }
    return false;
  }

  // Every boundary edge of the profile sweeps a column of quads over the rows ys_, except where
  // a hole cell covers it.
  void add_walls() {
    for (const auto& [i, j] : profile_.boundary_edges()) {
      const Vec2& a = profile_.points()[i];
      const Vec2& b = profile_.points()[j];
      if (in_hole_cell(a, b)) continue;
      const Vec3 outward(b.y() - a.y(), 0.0, a.x() - b.x());
      for (std::size_t k = 0; k + 1 < ys_.size(); ++k)
        mesh_.quad(lift(i, ys_[k]), lift(j, ys_[k]), lift(j, ys_[k + 1]), lift(i, ys_[k + 1]),
                   outward);
    }
  }

  // Point j (counter-clockwise around the cell, 4m in all) of ring `ring` (0 = hole circle,
  // rings = cell square) on the plane at `plane`. The square points coincide exactly with the
  // profile and row coordinates; circle points do not depend on the plane.
  [[nodiscard]] Vec3 cell_point(const Hole& h, int j, int ring, int rings, double plane) const {
    const int m = layout_.m;
    const std::vector<double>& o = layout_.offsets;
    const int k = j % m;
    // (du, dv) on the right, top, left and bottom sides, each walked counter-clockwise.
    const std::array<std::array<double, 2>, 4> sides{
        {{kHalf, o[k]}, {o[m - k], kHalf}, {-kHalf, o[m - k]}, {o[k], -kHalf}}};
    const auto [du, dv] = sides[j / m];
    double u = h.centre + du;
    double v = kHalf + dv;
    if (ring < rings) {
      const double len = std::hypot(du, dv);
      const double cu = h.centre + h.radius * du / len;
      const double cv = kHalf + h.radius * dv / len;
      const double t = static_cast<double>(ring) / rings;
      u = ring == 0 ? cu : cu + (u - cu) * t;
      v = ring == 0 ? cv : cv + (v - cv) * t;
    }
    Vec3 p;
    p[axis3(h.axis)] = plane;
    p[axis3(1 - h.axis)] = u;
    p[1] = v;
    return p;
  }

  void add_hole(const Hole& h) {
    const int n = 4 * layout_.m;
    const double circle_spacing = 2 * kPi * h.radius / n;
    const double square_spacing = 1.0 / layout_.m;
    const int rings = rounded_count((kHalf - h.radius) / (0.5 * (circle_spacing + square_spacing)));
    // The cell on each of the two faces.
    for (const double plane : {h.plane0, h.plane1}) {
      Vec3 outward = Vec3::Zero();
      outward[axis3(h.axis)] = plane == h.plane0 ? -1.0 : 1.0;
      for (int r = 0; r < rings; ++r) {
        for (int j = 0; j < n; ++j) {
          const int j1 = (j + 1) % n;
          mesh_.quad(mesh_.vertex(cell_point(h, j, r, rings, plane)),
                     mesh_.vertex(cell_point(h, j1, r, rings, plane)),
                     mesh_.vertex(cell_point(h, j1, r + 1, rings, plane)),
                     mesh_.vertex(cell_point(h, j, r + 1, rings, plane)), outward);
        }
      }
    }
    // The cylindrical wall, facing the hole axis.
    const std::vector<double> planes =
        subdivide(h.plane0, h.plane1, rounded_count((h.plane1 - h.plane0) / circle_spacing));
    Vec3 axis_point = Vec3::Zero();
    axis_point[axis3(1 - h.axis)] = h.centre;
    axis_point[1] = kHalf;
    for (std::size_t l = 0; l + 1 < planes.size(); ++l) {
      for (int j = 0; j < n; ++j) {
        const int j1 = (j + 1) % n;
        const Vec3 a = cell_point(h, j, 0, rings, planes[l]);
        const Vec3 b = cell_point(h, j1, 0, rings, planes[l]);
        Vec3 outward = axis_point - 0.5 * (a + b);
        outward[axis3(h.axis)] = 0.0;
        mesh_.quad(mesh_.vertex(a), mesh_.vertex(b),
                   mesh_.vertex(cell_point(h, j1, 0, rings, planes[l + 1])),
                   mesh_.vertex(cell_point(h, j, 0, rings, planes[l + 1])), outward);
      }
    }
  }

  const Profile& profile_;
  const CellLayout& layout_;
  std::vector<Hole> holes_;
  std::vector<double> ys_;
  MeshBuilder mesh_;
};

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

TriangleMesh make_plate_with_holes(int holes, double thickness, int segments) {
  require_at_least(holes, 0, "plate holes");
  require_positive(thickness, "plate thickness");
  const CellLayout layout = make_cell_layout(segments, "plate");
  const double length = std::max(2.0, holes + 1.0);
  std::vector<double> centres;
  std::vector<Hole> hole_specs;
  for (int i = 1; i <= holes; ++i) {
    centres.push_back(i);
    hole_specs.push_back({.axis = 1,
                          .centre = static_cast<double>(i),
                          .plane0 = 0.0,
                          .plane1 = thickness,
                          .radius = 0.3});
  }
  const std::vector<double> xs = arm_coords(0.0, length, centres, layout);
  const std::vector<double> zs = subdivide(0.0, thickness, rounded_count(thickness * layout.m));
  Profile profile;
  profile.add_block(points_at_z(xs, 0.0), points_at_z(xs, thickness), points_at_x(0.0, zs),
                    points_at_x(length, zs));
  return PrismBuilder(profile, layout, std::move(hole_specs)).build();
}

TriangleMesh make_bracket(int segments) {
  const CellLayout layout = make_cell_layout(segments, "bracket");
  // Profile in (x, z): base x in [0, 2], z in [0, t]; flange x in [0, t], z in [0, 1.75].
  // 45-degree chamfers on the base's top end edge and the flange's top outer edge.
  const double t = 0.25;
  const double length = 2.0;
  const double height = 1.75;
  const double c = 0.125;
  const double base_end = length - c;
  const double flange_end = height - c;
  const double base_hole = 1.125;  // x of the vertical hole through the base
  const double flange_hole = 1.0;  // z of the horizontal hole through the flange
  const int nt = rounded_count(t * layout.m);
  const int nc = rounded_count(c * std::sqrt(2.0) * layout.m);
  const std::vector<double> ts = subdivide(0.0, t, nt);
  const std::vector<double> base_xs = arm_coords(t, base_end, {base_hole}, layout);
  const std::vector<double> flange_zs = arm_coords(t, flange_end, {flange_hole}, layout);

  Profile profile;
  // Heel: the square where base and flange meet.
  profile.add_block(points_at_z(ts, 0.0), points_at_z(ts, t), points_at_x(0.0, ts),
                    points_at_x(t, ts));
  // Base arm and its chamfered end.
  profile.add_block(points_at_z(base_xs, 0.0), points_at_z(base_xs, t), points_at_x(t, ts),
                    points_at_x(base_end, ts));
  profile.add_block(subdivide(Vec2(base_end, 0.0), Vec2(length, 0.0), nc),
                    subdivide(Vec2(base_end, t), Vec2(length, t - c), nc),
                    points_at_x(base_end, ts),
                    subdivide(Vec2(length, 0.0), Vec2(length, t - c), nt));
  // Flange arm and its chamfered end.
  profile.add_block(points_at_z(ts, t), points_at_z(ts, flange_end), points_at_x(0.0, flange_zs),
                    points_at_x(t, flange_zs));
  profile.add_block(points_at_z(ts, flange_end), subdivide(Vec2(c, height), Vec2(t, height), nt),
                    subdivide(Vec2(0.0, flange_end), Vec2(c, height), nc),
                    subdivide(Vec2(t, flange_end), Vec2(t, height), nc));

  std::vector<Hole> holes{
      {.axis = 1, .centre = base_hole, .plane0 = 0.0, .plane1 = t, .radius = 0.25},
      {.axis = 0, .centre = flange_hole, .plane0 = 0.0, .plane1 = t, .radius = 0.25}};
  return PrismBuilder(profile, layout, std::move(holes)).build();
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
