// SPDX-License-Identifier: MIT
// Generated prismatic parts (plate with holes, bracket): a planar profile in the (x, z) plane
// extruded along y, with round holes. Faces are welded by exact coordinates (shape_builder.h).
#include <algorithm>
#include <array>
#include <cmath>
#include <string>
#include <utility>
#include <vector>

#include "bluenoise/shapes.h"
#include "shape_builder.h"

namespace bluenoise {
namespace {

using shape_detail::fail_internal;
using shape_detail::fail_usage;
using shape_detail::kPi;
using shape_detail::MeshBuilder;
using shape_detail::require_at_least;
using shape_detail::require_positive;
using shape_detail::rounded_count;
using shape_detail::subdivide;
using Vec2 = shape_detail::Vec2;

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

}  // namespace bluenoise
