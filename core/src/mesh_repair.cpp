// SPDX-License-Identifier: MIT
// Validation and repair of input meshes: weld, drop degenerate/duplicate triangles,
// make edges and vertices manifold, orient components, drop unreferenced vertices.
// Every step runs in a fixed order over indices, so the output is deterministic.
#include "bluenoise/mesh_repair.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <numeric>
#include <tuple>
#include <unordered_map>
#include <vector>

#include "bluenoise/errors.h"
#include "detail/mesh_tables.h"

namespace bluenoise {

namespace {

using detail::EdgeTable;
using detail::UnionFind;

constexpr std::uint32_t kNoCorner = 0xffffffffu;

/// Corner c = 3 * face + local stands for the edge from corner `local` to corner `local + 1`.
Index tail(const std::vector<Triangle>& tris, std::uint32_t c) { return tris[c / 3][c % 3]; }

// The welding grid: cells of the weld tolerance filled while the vertices are visited (a vertex
// is compared with the kept ones in the 27 cells around it). Not analysis.cpp's PointGrid,
// which is built once over a fixed point set and answers nearest-point queries ring by ring
// within clamped bounds; nor the STL reader's welder, which merges only identical positions.
// Nor detail::pack_cell's keys: a cell is the weld tolerance, which may be far below 2^-20 of
// the box, so a coordinate needs more than pack_cell's 21 bits.
struct CellKey {
  std::int64_t x, y, z;
  bool operator==(const CellKey&) const = default;
};
struct CellHash {
  std::size_t operator()(const CellKey& k) const {
    auto h = static_cast<std::uint64_t>(k.x) * 0x9e3779b97f4a7c15ULL;
    h ^= static_cast<std::uint64_t>(k.y) * 0xc2b2ae3d27d4eb4fULL + (h << 6) + (h >> 2);
    h ^= static_cast<std::uint64_t>(k.z) * 0x165667b19e3779f9ULL + (h << 6) + (h >> 2);
    return static_cast<std::size_t>(h);
  }
};

class Repairer {
 public:
  Repairer(const TriangleMesh& mesh, const std::string& name, const RepairOptions& options)
      : in_(mesh), name_(name), options_(options) {}

  RepairResult run() {
    report_.input_vertices = in_.positions.size();
    report_.input_triangles = in_.triangles.size();
    validate();
    if (in_.triangles.empty()) nothing_left("the file has no faces");
    weld();
    drop_degenerate();
    drop_duplicates();
    drop_nonmanifold_edge_faces();
    orient();
    split_nonmanifold_vertices();
    return finish();
  }

 private:
  [[noreturn]] void nothing_left(const std::string& reason) const {
    throw Error(ErrorCode::InvalidInput, "'" + name_ + "': nothing left to sample: " + reason);
  }

  void validate() const {
    const std::size_t nv = in_.positions.size();
    for (std::size_t t = 0; t < in_.triangles.size(); ++t)
      for (Index v : in_.triangles[t])
        if (v >= nv)
          throw Error(ErrorCode::InvalidInput, "'" + name_ + "': triangle " + std::to_string(t) +
                                                   " has vertex index " + std::to_string(v) +
                                                   " out of range [0, " + std::to_string(nv) + ")");
    // Beyond 1e150 squared lengths and areas overflow to infinity, and every later stage
    // (bounding box, sigma, radii) would fail with a message that no longer names the file.
    constexpr double kMaxCoordinate = 1e150;
    for (std::size_t v = 0; v < nv; ++v) {
      if (!in_.positions[v].allFinite())
        throw Error(ErrorCode::InvalidInput, "'" + name_ + "': vertex " + std::to_string(v) +
                                                 " has a non-finite coordinate");
      if (in_.positions[v].cwiseAbs().maxCoeff() > kMaxCoordinate)
        throw Error(ErrorCode::InvalidInput,
                    "'" + name_ + "': vertex " + std::to_string(v) +
                        " has a coordinate above 1e150 in magnitude (lengths would overflow)");
    }
    if (in_.triangles.size() > (kNoCorner - 1) / 3)
      throw Error(ErrorCode::InvalidInput, "'" + name_ + "': too many triangles");
  }

  /// rep_[v]: the vertex v is merged into (itself when kept). Only referenced vertices take part.
  void weld() {
    const std::size_t nv = in_.positions.size();
    std::vector<bool> referenced(nv, false);
    for (const auto& t : in_.triangles)
      for (Index v : t) referenced[v] = true;
    std::vector<Index> used;
    for (std::size_t v = 0; v < nv; ++v)
      if (referenced[v]) used.push_back(static_cast<Index>(v));
    box_.min = box_.max = in_.positions[used.front()];
    for (Index v : used) {
      box_.min = box_.min.cwiseMin(in_.positions[v]);
      box_.max = box_.max.cwiseMax(in_.positions[v]);
    }
    diagonal_ = box_.diagonal();

    rep_.resize(nv);
    std::iota(rep_.begin(), rep_.end(), Index{0});
    const double eps = options_.weld_tolerance * diagonal_;
    if (options_.weld_tolerance > 0.0 && eps > 0.0 && diagonal_ / eps < 1e15) {
      weld_within(used, eps);
    } else {
      weld_exact(used);
    }
    for (Index v : used)
      if (rep_[v] != v) ++report_.welded_vertices;
  }

  void weld_exact(const std::vector<Index>& used) {
    struct Point {
      std::array<double, 3> xyz;
      Index v;
    };
    std::vector<Point> points(used.size());
    for (std::size_t i = 0; i < used.size(); ++i) {
      const Vec3& q = in_.positions[used[i]];
      points[i] = {{q.x(), q.y(), q.z()}, used[i]};
    }
    std::sort(points.begin(), points.end(), [](const Point& x, const Point& y) {
      return std::tie(x.xyz, x.v) < std::tie(y.xyz, y.v);
    });
    for (std::size_t i = 1; i < points.size(); ++i)
      if (points[i].xyz == points[i - 1].xyz) rep_[points[i].v] = rep_[points[i - 1].v];
  }

  /// Greedy in index order: a vertex joins the lowest-index kept vertex within eps.
  void weld_within(const std::vector<Index>& order, double eps) {
    const auto& p = in_.positions;
    std::unordered_map<CellKey, std::vector<Index>, CellHash> grid;
    grid.reserve(order.size());
    auto cell_of = [&](const Vec3& q) {
      const Vec3 c = ((q - box_.min) / eps).array().floor();
      return CellKey{static_cast<std::int64_t>(c.x()), static_cast<std::int64_t>(c.y()),
                     static_cast<std::int64_t>(c.z())};
    };
    for (Index v : order) {
      const CellKey c = cell_of(p[v]);
      Index best = v;
      for (std::int64_t dx = -1; dx <= 1; ++dx)
        for (std::int64_t dy = -1; dy <= 1; ++dy)
          for (std::int64_t dz = -1; dz <= 1; ++dz) {
            const auto it = grid.find({c.x + dx, c.y + dy, c.z + dz});
            if (it == grid.end()) continue;
            for (Index r : it->second)
              if (r < best && (p[r] - p[v]).norm() <= eps) best = r;
          }
      rep_[v] = best;
      if (best == v) grid[c].push_back(v);
    }
  }

  void drop_degenerate() {
    const double threshold = std::pow(options_.degenerate_area_tolerance * diagonal_, 2);
    const auto& p = in_.positions;
    tris_.reserve(in_.triangles.size());
    for (const auto& t : in_.triangles) {
      const Triangle r{rep_[t[0]], rep_[t[1]], rep_[t[2]]};
      if (r[0] == r[1] || r[1] == r[2] || r[0] == r[2]) {
        ++report_.degenerate_triangles;
        continue;
      }
      const double area = 0.5 * (p[r[1]] - p[r[0]]).cross(p[r[2]] - p[r[0]]).norm();
      if (!(area > 0.0) || area < threshold) {
        ++report_.degenerate_triangles;
        continue;
      }
      tris_.push_back(r);
    }
    if (tris_.empty())
      nothing_left("all " + std::to_string(in_.triangles.size()) +
                   " triangles are degenerate (zero area)");
  }

  /// Keeps the first of several triangles over the same vertex set, whatever their orientation.
  void drop_duplicates() {
    // Bucket by the smallest vertex, then sort each bucket by (middle, largest, face).
    struct Entry {
      std::uint64_t rest;  // middle << 32 | largest
      std::uint32_t face;
      bool operator<(const Entry& o) const {
        return std::tie(rest, face) < std::tie(o.rest, o.face);
      }
    };
    const std::size_t nv = in_.positions.size();
    std::vector<std::size_t> start(nv + 1, 0);
    std::vector<Triangle> sorted(tris_.size());
    for (std::size_t f = 0; f < tris_.size(); ++f) {
      sorted[f] = tris_[f];
      std::sort(sorted[f].begin(), sorted[f].end());
      ++start[sorted[f][0] + 1];
    }
    std::partial_sum(start.begin(), start.end(), start.begin());
    std::vector<Entry> bucket(tris_.size());
    std::vector<std::size_t> fill(start.begin(), start.end() - 1);
    for (std::size_t f = 0; f < tris_.size(); ++f)
      bucket[fill[sorted[f][0]]++] = {(std::uint64_t{sorted[f][1]} << 32) | sorted[f][2],
                                      static_cast<std::uint32_t>(f)};
    std::vector<bool> keep(tris_.size(), true);
    for (std::size_t v = 0; v < nv; ++v) {
      const auto first = bucket.begin() + static_cast<std::ptrdiff_t>(start[v]);
      const auto last = bucket.begin() + static_cast<std::ptrdiff_t>(start[v + 1]);
      std::sort(first, last);
      for (auto it = first; it != last; ++it)
        if (it != first && it->rest == (it - 1)->rest) keep[it->face] = false;
    }
    report_.duplicate_triangles = compact_triangles(keep);
  }

  /// Makes every edge have at most two faces. Greedy in face order, in two rounds: first a face
  /// is kept only if on each of its edges it is the first face or the second one running the
  /// edge the other way (consistent orientation); then the remaining faces are kept where their
  /// edges still have room. Faces whose edges all have at most two faces are always kept.
  /// Fills twin_ for the kept faces.
  void drop_nonmanifold_edge_faces() {
    const EdgeTable groups = detail::build_edge_table(tris_, in_.positions.size());
    const std::size_t nf = tris_.size();
    std::vector<std::uint32_t> edge_of(3 * nf);
    for (std::size_t g = 0; g < groups.size(); ++g)
      for (std::size_t k = groups.group_begin[g]; k < groups.group_begin[g + 1]; ++k)
        edge_of[groups.corners[k]] = static_cast<std::uint32_t>(g);
    std::vector<std::uint8_t> count(groups.size(), 0);
    std::vector<std::uint32_t> first(groups.size(), kNoCorner);
    std::vector<bool> keep(nf, false);
    for (int round = 0; round < 2; ++round)
      for (std::uint32_t f = 0; f < nf; ++f) {
        if (keep[f]) continue;
        bool fits = true;
        for (std::uint32_t c = 3 * f; c < 3 * f + 3 && fits; ++c) {
          const std::uint32_t e = edge_of[c];
          fits = count[e] == 0 ||
                 (count[e] == 1 && (round == 1 || tail(tris_, first[e]) != tail(tris_, c)));
        }
        if (!fits) continue;
        keep[f] = true;
        for (std::uint32_t c = 3 * f; c < 3 * f + 3; ++c) {
          const std::uint32_t e = edge_of[c];
          if (count[e]++ == 0) first[e] = c;
        }
      }
    // Twins of the kept faces, in the numbering after compaction.
    std::vector<std::uint32_t> new_face(nf, kNoCorner);
    std::uint32_t kept = 0;
    for (std::uint32_t f = 0; f < nf; ++f)
      if (keep[f]) new_face[f] = kept++;
    twin_.assign(3 * std::size_t{kept}, kNoCorner);
    for (std::size_t g = 0; g < groups.size(); ++g) {
      std::array<std::uint32_t, 2> pair{kNoCorner, kNoCorner};
      int n = 0;
      for (std::size_t k = groups.group_begin[g]; k < groups.group_begin[g + 1]; ++k) {
        const std::uint32_t c = groups.corners[k];
        if (keep[c / 3]) pair[n++] = 3 * new_face[c / 3] + c % 3;
      }
      if (n == 2) {
        twin_[pair[0]] = pair[1];
        twin_[pair[1]] = pair[0];
      }
    }
    report_.nonmanifold_edge_triangles = compact_triangles(keep);
  }

  /// Removes the triangles not kept, preserving order; returns how many went.
  std::size_t compact_triangles(const std::vector<bool>& keep) {
    std::size_t out = 0;
    for (std::size_t f = 0; f < tris_.size(); ++f)
      if (keep[f]) tris_[out++] = tris_[f];
    const std::size_t dropped = tris_.size() - out;
    tris_.resize(out);
    return dropped;
  }

  /// Breadth-first over edges; each component takes the orientation that flips fewest faces,
  /// then closed orientable components are turned so their signed volume is positive.
  void orient() {
    const std::vector<std::uint32_t>& twin = twin_;
    const std::size_t nf = tris_.size();
    std::vector<bool> visited(nf, false);
    std::vector<bool> flip(nf, false);
    std::vector<std::uint32_t> component;
    for (std::size_t seed = 0; seed < nf; ++seed) {
      if (visited[seed]) continue;
      component.clear();
      component.push_back(static_cast<std::uint32_t>(seed));
      visited[seed] = true;
      bool orientable = true;
      bool closed = true;
      for (std::size_t q = 0; q < component.size(); ++q) {
        const std::uint32_t f = component[q];
        for (std::uint32_t i = 0; i < 3; ++i) {
          const std::uint32_t c = 3 * f + i;
          const std::uint32_t t = twin[c];
          if (t == kNoCorner) {
            closed = false;
            continue;
          }
          const std::uint32_t g = t / 3;
          // As stored, the two faces agree when they run the shared edge in opposite directions.
          const bool agree = tail(tris_, c) != tail(tris_, t);
          const bool want_flip = flip[f] != !agree;
          if (!visited[g]) {
            visited[g] = true;
            flip[g] = want_flip;
            component.push_back(g);
          } else if (flip[g] != want_flip) {
            orientable = false;  // Moebius-like: leave the conflict, never revisit
          }
        }
      }
      const auto flips = static_cast<std::size_t>(std::count_if(
          component.begin(), component.end(), [&](std::uint32_t f) { return flip[f]; }));
      if (2 * flips > component.size())
        for (std::uint32_t f : component) flip[f] = !flip[f];
      if (closed && orientable && signed_volume(component, flip) < 0.0)
        for (std::uint32_t f : component) flip[f] = !flip[f];
    }
    // Flipping (a, b, c) to (a, c, b) maps the edges of corners 0, 1, 2 to corners 2, 1, 0.
    auto moved = [&](std::uint32_t c) { return flip[c / 3] ? c - c % 3 + (2 - c % 3) : c; };
    std::vector<std::uint32_t> new_twin(twin.size(), kNoCorner);
    for (std::uint32_t c = 0; c < twin.size(); ++c)
      if (twin[c] != kNoCorner) new_twin[moved(c)] = moved(twin[c]);
    twin_ = std::move(new_twin);
    for (std::size_t f = 0; f < nf; ++f)
      if (flip[f]) {
        std::swap(tris_[f][1], tris_[f][2]);
        ++report_.flipped_triangles;
      }
  }

  double signed_volume(const std::vector<std::uint32_t>& faces,
                       const std::vector<bool>& flip) const {
    const auto& p = in_.positions;
    const Vec3 origin = p[tris_[faces.front()][0]];
    double volume = 0.0;
    for (std::uint32_t f : faces) {
      const Triangle& t = tris_[f];
      const Vec3 a = p[t[0]] - origin;
      Vec3 b = p[t[1]] - origin;
      Vec3 c = p[t[2]] - origin;
      if (flip[f]) std::swap(b, c);
      volume += a.dot(b.cross(c));
    }
    return volume / 6.0;
  }

  /// The corners around one vertex joined through shared edges form its fans; every fan after
  /// the first (in corner order) gets its own copy of the vertex.
  void split_nonmanifold_vertices() {
    const std::vector<std::uint32_t>& twin = twin_;
    const std::size_t nc = 3 * tris_.size();
    UnionFind fans(nc);
    auto corner_of = [&](std::uint32_t face, Index v) {
      const Triangle& t = tris_[face];
      return 3 * face + (t[0] == v ? 0u : t[1] == v ? 1u : 2u);
    };
    for (std::uint32_t c = 0; c < nc; ++c) {
      const std::uint32_t t = twin[c];
      if (t == kNoCorner || t < c) continue;
      const std::uint32_t f = c / 3;
      const std::uint32_t g = t / 3;
      const std::uint32_t next = 3 * f + (c % 3 + 1) % 3;
      fans.unite(c, corner_of(g, tail(tris_, c)));
      fans.unite(next, corner_of(g, tail(tris_, next)));
    }
    std::vector<Index> vertex_of_fan(nc, kNoCorner);
    std::vector<bool> taken(in_.positions.size(), false);
    for (std::uint32_t c = 0; c < nc; ++c) {
      const std::size_t root = fans.find(c);
      Index& v = tris_[c / 3][c % 3];
      if (vertex_of_fan[root] == kNoCorner) {
        if (!taken[v]) {
          taken[v] = true;
          vertex_of_fan[root] = v;
        } else {
          vertex_of_fan[root] = static_cast<Index>(in_.positions.size() + copies_.size());
          copies_.push_back(v);
          ++report_.nonmanifold_vertices_split;
        }
      }
      v = vertex_of_fan[root];
    }
  }

  RepairResult finish() {
    const std::size_t nv = in_.positions.size();
    std::vector<Index> new_index(nv + copies_.size(), kNoCorner);
    for (const auto& t : tris_)
      for (Index v : t) new_index[v] = 0;
    RepairResult result;
    auto& out = result.mesh;
    for (std::size_t v = 0; v < nv; ++v)
      if (new_index[v] != kNoCorner) {
        new_index[v] = static_cast<Index>(out.positions.size());
        out.positions.push_back(in_.positions[v]);
      }
    report_.unreferenced_vertices = nv - report_.welded_vertices - out.positions.size();
    for (std::size_t k = 0; k < copies_.size(); ++k) {
      new_index[nv + k] = static_cast<Index>(out.positions.size());
      out.positions.push_back(in_.positions[copies_[k]]);
    }
    out.triangles = std::move(tris_);
    for (auto& t : out.triangles)
      for (Index& v : t) v = new_index[v];

    UnionFind uf(out.positions.size());
    for (const auto& t : out.triangles) {
      uf.unite(t[0], t[1]);
      uf.unite(t[0], t[2]);
    }
    for (std::size_t v = 0; v < out.positions.size(); ++v)
      if (uf.find(v) == v) ++report_.components;
    report_.output_vertices = out.positions.size();
    report_.output_triangles = out.triangles.size();
    result.report = report_;
    return result;
  }

  const TriangleMesh& in_;
  const std::string& name_;
  const RepairOptions& options_;
  RepairReport report_;
  BoundingBox box_;
  double diagonal_ = 0.0;
  std::vector<Index> rep_;
  std::vector<Triangle> tris_;
  std::vector<std::uint32_t> twin_;  // opposite corner across each corner's edge, or kNoCorner
  std::vector<Index> copies_;        // original vertex of each split copy
};

}  // namespace

RepairResult repair_mesh(const TriangleMesh& mesh, const std::string& name,
                         const RepairOptions& options) {
  return Repairer(mesh, name, options).run();
}

}  // namespace bluenoise
