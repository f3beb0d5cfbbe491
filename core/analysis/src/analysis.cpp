// SPDX-License-Identifier: MIT
#include "bluenoise/analysis.h"

#include <oneapi/tbb/blocked_range.h>
#include <oneapi/tbb/enumerable_thread_specific.h>
#include <oneapi/tbb/parallel_for.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <bit>
#include <cctype>
#include <charconv>
#include <cmath>
#include <cstring>
#include <fstream>
#include <limits>
#include <numbers>
#include <optional>
#include <span>
#include <sstream>
#include <string>
#include <string_view>
#include <tuple>
#include <unordered_map>
#include <utility>

#include "bluenoise/errors.h"
#include "bluenoise/mesh_topology.h"
#include "bluenoise/subdivision.h"
#include "spacing.h"

namespace bluenoise {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
/// A point is "on" a feature edge or "at" a corner within this fraction of the diagonal.
constexpr double kOnFeatureFraction = 1e-6;
/// Pairs are searched up to this multiple of the larger radius (QualityReport::radius_ratio_min).
constexpr double kRadiusSearch = 1.2;
/// Coverage sweeps are bounded at this many spacings (a larger coverage falls back to one
/// unbounded sweep); maximal Poisson-disk sets stay below ~1, peers' sets near 1.1.
constexpr double kCoverageCap = 1.5;
/// First nearest-neighbour search radius, in spacings; multiplied by 4 while nothing is found.
constexpr double kFirstSearch = 3.0;

// ---- Uniform hash grid -----------------------------------------------------------------------

/// Points bucketed in cubic cells of one size; cells are found through a hash map of packed
/// integer coordinates, so memory is proportional to the number of non-empty cells. Built once
/// over a fixed point set for nearest-point and box queries; the repair's welding grid
/// (mesh_repair.cpp) is filled while it is searched and only looks one cell around.
class PointGrid {
 public:
  PointGrid(const std::vector<Vec3>& points, double cell) : points_(points) {
    const BoundingBox box = bounding_box(points);
    origin_ = box.min;
    const double extent = (box.max - box.min).maxCoeff();
    // Keep every coordinate below 2^20 cells so three fit in a 64-bit key.
    cell_ = std::max({cell, extent / double(1 << 20), 1e-300});
    for (int a = 0; a < 3; ++a)
      dims_[a] = static_cast<long>(std::floor((box.max[a] - box.min[a]) / cell_)) + 1;
    std::vector<std::pair<std::uint64_t, Index>> keyed(points.size());
    for (std::size_t i = 0; i < points.size(); ++i)
      keyed[i] = {key(coords(points[i])), static_cast<Index>(i)};
    std::sort(keyed.begin(), keyed.end());
    order_.resize(keyed.size());
    cells_.reserve(keyed.size());
    for (std::size_t i = 0; i < keyed.size(); ++i) {
      order_[i] = keyed[i].second;
      if (i == 0 || keyed[i].first != keyed[i - 1].first)
        cells_.emplace(keyed[i].first, std::pair<Index, Index>{Index(i), Index(i)});
      cells_[keyed[i].first].second = static_cast<Index>(i + 1);
    }
  }

  /// Nearest point to q other than `exclude` (pass an out-of-range index to exclude nothing).
  /// Returns (index, distance); distance is infinity when there is no other point.
  [[nodiscard]] std::pair<Index, double> nearest(const Vec3& q, Index exclude) const {
    const auto c = coords(q);
    Index best = exclude;
    double best_d2 = kInf;
    const long max_ring = std::max({dims_[0], dims_[1], dims_[2]}) + 1;
    for (long r = 0; r <= max_ring; ++r) {
      // A ring with more cells than the grid has non-empty ones: scanning every point is cheaper.
      const auto ring_cells = static_cast<double>(2 * r + 1) * double(2 * r + 1) * 6.0;
      if (ring_cells > static_cast<double>(cells_.size()) + 64.0) {
        for (std::size_t p = 0; p < points_.size(); ++p) {
          const double d2 = (points_[p] - q).squaredNorm();
          if (p != exclude && d2 < best_d2) {
            best_d2 = d2;
            best = static_cast<Index>(p);
          }
        }
        break;
      }
      for (long i = c[0] - r; i <= c[0] + r; ++i)
        for (long j = c[1] - r; j <= c[1] + r; ++j) {
          const bool side = i == c[0] - r || i == c[0] + r || j == c[1] - r || j == c[1] + r;
          for (long k = c[2] - r; k <= c[2] + r; k += (side || r == 0) ? 1 : 2 * r)
            scan_cell({i, j, k}, [&](Index p) {
              if (p == exclude) return;
              const double d2 = (points_[p] - q).squaredNorm();
              if (d2 < best_d2) {
                best_d2 = d2;
                best = p;
              }
            });
        }
      // Points in rings > r are at least r cells away from any point of q's cell.
      const double reach = static_cast<double>(r) * cell_;
      if (best_d2 <= reach * reach) break;
    }
    return {best, std::sqrt(best_d2)};
  }

  /// Calls f(index) for every point in the cells overlapping the box [lo, hi].
  template <class F>
  void for_each_in_box(const Vec3& lo, const Vec3& hi, F&& f) const {
    const auto a = coords(lo), b = coords(hi);
    for (long i = a[0]; i <= b[0]; ++i)
      for (long j = a[1]; j <= b[1]; ++j)
        for (long k = a[2]; k <= b[2]; ++k) scan_cell({i, j, k}, f);
  }

 private:
  [[nodiscard]] std::array<long, 3> coords(const Vec3& p) const {
    std::array<long, 3> c{};
    for (int a = 0; a < 3; ++a) {
      const double x = std::floor((p[a] - origin_[a]) / cell_);
      c[a] = static_cast<long>(std::clamp(x, -1.0, double(dims_[a])));
    }
    return c;
  }
  [[nodiscard]] static std::uint64_t key(const std::array<long, 3>& c) {
    // Offset by 1 so the clamped -1 is representable; 21 bits per axis.
    return (std::uint64_t(c[0] + 1) << 42) | (std::uint64_t(c[1] + 1) << 21) |
           std::uint64_t(c[2] + 1);
  }
  template <class F>
  void scan_cell(const std::array<long, 3>& c, F&& f) const {
    for (int a = 0; a < 3; ++a)
      if (c[a] < -1 || c[a] > dims_[a]) return;
    const auto it = cells_.find(key(c));
    if (it == cells_.end()) return;
    for (Index i = it->second.first; i < it->second.second; ++i) f(order_[i]);
  }

  const std::vector<Vec3>& points_;
  Vec3 origin_ = Vec3::Zero();
  double cell_ = 1.0;
  std::array<long, 3> dims_{};
  std::vector<Index> order_;
  std::unordered_map<std::uint64_t, std::pair<Index, Index>> cells_;
};

double point_segment_distance(const Vec3& p, const Vec3& a, const Vec3& b, double* t_out) {
  const Vec3 ab = b - a;
  const double len2 = ab.squaredNorm();
  const double t = len2 > 0.0 ? std::clamp((p - a).dot(ab) / len2, 0.0, 1.0) : 0.0;
  if (t_out != nullptr) *t_out = t;
  return (p - (a + t * ab)).norm();
}

// ---- Sharp features --------------------------------------------------------------------------

struct FeatureEdge {
  Index a, b;
};

/// Feature edges of the input: dihedral angle above the threshold (and boundary edges if asked).
std::vector<FeatureEdge> feature_edges(const TriangleMesh& mesh, const QualityOptions& options) {
  struct HalfEdge {
    Index lo, hi;
    std::uint32_t face;
    bool operator<(const HalfEdge& o) const {
      return std::tie(lo, hi, face) < std::tie(o.lo, o.hi, o.face);
    }
  };
  std::vector<HalfEdge> half;
  half.reserve(mesh.triangles.size() * 3);
  for (std::size_t t = 0; t < mesh.triangles.size(); ++t)
    for (int i = 0; i < 3; ++i) {
      const Index u = mesh.triangles[t][i], v = mesh.triangles[t][(i + 1) % 3];
      half.push_back({std::min(u, v), std::max(u, v), static_cast<std::uint32_t>(t)});
    }
  std::sort(half.begin(), half.end());
  const double cos_threshold = std::cos(options.feature_angle_deg * std::numbers::pi / 180.0);
  std::vector<FeatureEdge> edges;
  for (std::size_t i = 0; i < half.size();) {
    std::size_t j = i + 1;
    while (j < half.size() && half[j].lo == half[i].lo && half[j].hi == half[i].hi) ++j;
    bool feature = false;
    if (j - i == 1) {
      feature = options.boundary_edges_are_features;
    } else {
      // Any pair of faces bending more than the threshold (more than two only if not repaired).
      for (std::size_t x = i; x < j && !feature; ++x)
        for (std::size_t y = x + 1; y < j && !feature; ++y)
          feature = triangle_normal(mesh, half[x].face).dot(triangle_normal(mesh, half[y].face)) <
                    cos_threshold;
    }
    if (feature) edges.push_back({half[i].lo, half[i].hi});
    i = j;
  }
  return edges;
}

/// A crease polyline: vertices v0..vk of the input, closed when v0 == vk is a loop.
struct Chain {
  std::vector<Index> vertices;
  bool closed = false;
};

/// Splits the feature-edge graph into chains between nodes (feature degree != 2) and loops.
std::vector<Chain> crease_chains(std::size_t vertex_count, const std::vector<FeatureEdge>& edges,
                                 std::vector<std::uint32_t>& degree) {
  degree.assign(vertex_count, 0);
  for (const auto& e : edges) ++degree[e.a], ++degree[e.b];
  std::vector<std::uint32_t> offset(vertex_count + 1, 0);
  for (std::size_t v = 0; v < vertex_count; ++v) offset[v + 1] = offset[v] + degree[v];
  std::vector<std::uint32_t> incident(offset.back());
  std::vector<std::uint32_t> fill(offset.begin(), offset.end() - 1);
  for (std::uint32_t i = 0; i < edges.size(); ++i) {
    incident[fill[edges[i].a]++] = i;
    incident[fill[edges[i].b]++] = i;
  }
  std::vector<std::uint8_t> used(edges.size(), 0);
  std::vector<Chain> chains;
  auto walk = [&](Index start, std::uint32_t first_edge) {
    Chain chain;
    chain.vertices.push_back(start);
    Index v = start;
    std::uint32_t e = first_edge;
    for (;;) {
      used[e] = 1;
      v = edges[e].a == v ? edges[e].b : edges[e].a;
      chain.vertices.push_back(v);
      if (degree[v] != 2 || v == start) break;
      std::uint32_t next = e;
      for (std::uint32_t k = offset[v]; k < offset[v + 1]; ++k)
        if (!used[incident[k]]) next = incident[k];
      if (next == e) break;
      e = next;
    }
    chain.closed = chain.vertices.front() == chain.vertices.back() && degree[start] == 2;
    chains.push_back(std::move(chain));
  };
  for (Index v = 0; v < vertex_count; ++v)
    if (degree[v] != 2)
      for (std::uint32_t k = offset[v]; k < offset[v + 1]; ++k)
        if (!used[incident[k]]) walk(v, incident[k]);
  for (std::uint32_t i = 0; i < edges.size(); ++i)
    if (!used[i]) walk(edges[i].a, i);  // only loops of degree-2 vertices are left
  return chains;
}

struct GapStats {
  double max = 0.0;
  double total = 0.0;
  std::size_t gaps = 0;
};

/// Cuts the chain at the arc-length positions of the points on it (and at its ends, unless it is
/// a loop) and accumulates the non-zero pieces.
void chain_gaps(const TriangleMesh& mesh, const Chain& chain, const std::vector<Vec3>& points,
                const PointGrid& grid, double eps, std::vector<std::uint8_t>& on_crease,
                GapStats& stats) {
  const auto& p = mesh.positions;
  std::vector<double> positions;
  double arc = 0.0;
  for (std::size_t i = 0; i + 1 < chain.vertices.size(); ++i) {
    const Vec3& a = p[chain.vertices[i]];
    const Vec3& b = p[chain.vertices[i + 1]];
    const double len = (b - a).norm();
    const Vec3 margin = Vec3::Constant(eps);
    grid.for_each_in_box(a.cwiseMin(b) - margin, a.cwiseMax(b) + margin, [&](Index s) {
      double t = 0.0;
      if (point_segment_distance(points[s], a, b, &t) < eps) {
        positions.push_back(arc + t * len);
        on_crease[s] = 1;
      }
    });
    arc += len;
  }
  const double length = arc;
  std::sort(positions.begin(), positions.end());
  auto add = [&](double g) {
    if (g > 0.0) {
      stats.max = std::max(stats.max, g);
      ++stats.gaps;
    }
  };
  stats.total += length;
  if (positions.empty()) {
    add(length);
    return;
  }
  for (std::size_t i = 0; i + 1 < positions.size(); ++i) add(positions[i + 1] - positions[i]);
  if (chain.closed) {
    add(positions.front() + length - positions.back());
  } else {
    add(positions.front());
    add(length - positions.back());
  }
}

// ---- Geodesic nearest neighbours -------------------------------------------------------------

struct PerPoint {
  double nn = kInf;            ///< geodesic nearest-neighbour distance
  double pair_ratio = kInf;    ///< min d / max(R(s), R(t)) over pairs found from s
  std::size_t violations = 0;  ///< pairs found from s with ratio < 1
};

/// Per-thread state: a search and a copy of the "vertex holds a point" mask, whose source entry
/// is cleared while growing from it.
struct SearchState {
  SearchState(const TriangleMesh& mesh, const VertexAdjacency& adjacency, Geodesic method,
              const std::vector<std::uint8_t>& mask)
      : search(mesh, adjacency, method), stop(mask) {}
  GeodesicSearch search;
  std::vector<std::uint8_t> stop;
};

/// Sources per sweep of coverage_distance(): a spatially compact group (vertex indices follow
/// the Z-order curve). Small groups keep the heap small, large ones keep the fronts leaking into
/// neighbouring groups cheap. CPU time measured on fandisk with 20k points (5.9M M_ref
/// vertices): 11.4 s for one sweep from all sources; 7.4 s in groups of 64, 7.6 s of 256, 8.0 s
/// of 1024.
constexpr std::size_t kCoverageGroup = 64;

/// max over vertices of the multi-source distance to `sources` (sorted, so Z-ordered). Groups of
/// sources are swept in parallel, each into a field that starts at `cap`, which bounds the sweep
/// to the vertices within `cap` of the group; the per-vertex minimum over the groups (an atomic
/// min, so the result does not depend on the thread count or schedule) is the multi-source
/// distance wherever that is below `cap`. When some vertex is not within `cap` of any source,
/// one unbounded sequential sweep gives the answer.
double coverage_distance(const TriangleMesh& mesh, const VertexAdjacency& adjacency,
                         Geodesic method, const std::vector<Index>& sources, double cap) {
  const std::size_t nv = mesh.positions.size();
  struct Sweep {
    Sweep(const TriangleMesh& m, const VertexAdjacency& a, Geodesic g, double init)
        : search(m, a, g), field(m.positions.size(), init) {}
    GeodesicSearch search;
    std::vector<double> field;
  };
  const std::size_t groups = (sources.size() + kCoverageGroup - 1) / kCoverageGroup;
  std::vector<double> best(nv, cap);
  tbb::enumerable_thread_specific<Sweep> sweeps(
      [&] { return Sweep(mesh, adjacency, method, cap); });
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, groups, 1), [&](const auto& range) {
    Sweep& sweep = sweeps.local();
    for (std::size_t g = range.begin(); g != range.end(); ++g) {
      const std::size_t begin = g * kCoverageGroup;
      const std::size_t count = std::min(kCoverageGroup, sources.size() - begin);
      sweep.search.relax_field(std::span(sources).subspan(begin, count), sweep.field);
      for (const auto& visit : sweep.search.visited()) {
        std::atomic_ref<double> slot(best[visit.vertex]);
        double current = slot.load(std::memory_order_relaxed);
        while (visit.distance < current &&
               !slot.compare_exchange_weak(current, visit.distance, std::memory_order_relaxed)) {
        }
        sweep.field[visit.vertex] = cap;
      }
    }
  });
  const double largest = *std::max_element(best.begin(), best.end());
  if (largest < cap) return largest;
  std::vector<double> field(nv, kInf);
  GeodesicSearch search(mesh, adjacency, method);
  search.relax_field(sources, field);
  return *std::max_element(field.begin(), field.end());
}

}  // namespace

ReferenceMesh build_reference_mesh(const TriangleMesh& mesh, const std::vector<Vec3>& points,
                                   double max_edge, std::size_t max_vertices) {
  if (!(max_edge > 0.0))
    throw Error(ErrorCode::Usage, "reference mesh: the longest edge must be positive");
  SubdivisionOptions sub_options;
  sub_options.mode = SubdivisionMode::Auto;
  sub_options.max_edge_length = max_edge;
  sub_options.max_vertices = max_vertices;
  ReferenceMesh ref{subdivide_midpoint(mesh, sub_options), {}, {}};
  reorder_along_z_curve(ref.refined.mesh, 4.0 * ref.refined.longest_edge);
  const TriangleMesh& m = ref.refined.mesh;
  const double diagonal = bounding_box(m.positions).diagonal();
  // A few M_ref vertices per cell: fewer cells to hash, a handful of distances per query.
  const PointGrid vertex_grid(m.positions,
                              std::max(3.0 * ref.refined.longest_edge, 1e-12 * diagonal));
  const std::size_t n = points.size();
  ref.snapped.resize(n);
  ref.snap_distance.resize(n);
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n, 256), [&](const auto& range) {
    for (std::size_t i = range.begin(); i != range.end(); ++i)
      std::tie(ref.snapped[i], ref.snap_distance[i]) =
          vertex_grid.nearest(points[i], static_cast<Index>(m.positions.size()));
  });
  return ref;
}

namespace {

void check_quality_arguments(const TriangleMesh& mesh, const std::vector<Vec3>& points,
                             const std::vector<double>* radii, const QualityOptions& options) {
  if (points.empty()) throw Error(ErrorCode::Usage, "quality analysis: the point set is empty");
  if (radii != nullptr && radii->size() != points.size())
    throw Error(ErrorCode::Usage, "quality analysis: " + std::to_string(radii->size()) +
                                      " radii for " + std::to_string(points.size()) + " points");
  if (!(options.feature_angle_deg > 0.0 && options.feature_angle_deg < 180.0))
    throw Error(ErrorCode::Usage, "quality analysis: feature_angle_deg must be in (0, 180)");
  if (!(options.radius_tolerance >= 0.0 && options.radius_tolerance < 1.0))
    throw Error(ErrorCode::Usage, "quality analysis: radius_tolerance must be in [0, 1)");
  if (!(options.geodesic_edge_fraction > 0.0 && options.geodesic_edge_fraction <= 1.0))
    throw Error(ErrorCode::Usage, "quality analysis: geodesic_edge_fraction must be in (0, 1]");
  if (mesh.triangles.empty()) throw Error(ErrorCode::Usage, "quality analysis: empty mesh");
}

/// Euclidean nearest neighbours: d_min_euclidean, rho_euclidean, mean_nn_euclidean.
void measure_euclidean(const std::vector<Vec3>& points, const PointGrid& grid, QualityReport& r) {
  const std::size_t n = points.size();
  const double spacing = r.spacing;
  std::vector<double> nn_euclid(n, kInf);
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n, 256), [&](const auto& range) {
    for (std::size_t i = range.begin(); i != range.end(); ++i)
      nn_euclid[i] = grid.nearest(points[i], static_cast<Index>(i)).second;
  });
  r.d_min_euclidean = *std::min_element(nn_euclid.begin(), nn_euclid.end());
  r.rho_euclidean = r.d_min_euclidean / spacing;
  double sum = 0.0;
  std::size_t finite = 0;
  for (double d : nn_euclid) {
    if (!std::isfinite(d)) continue;
    sum += d / spacing;
    ++finite;
  }
  r.mean_nn_euclidean = finite > 0 ? sum / static_cast<double>(finite) : kInf;
}

/// Sharp features: corners and gaps along the creases (points within `eps` are on them).
void measure_features(const TriangleMesh& mesh, const std::vector<Vec3>& points,
                      const PointGrid& grid, const QualityOptions& options, double eps,
                      QualityReport& r) {
  const std::size_t n = points.size();
  const double spacing = r.spacing;
  const auto none = static_cast<Index>(n);
  const std::vector<FeatureEdge> features = feature_edges(mesh, options);
  std::vector<std::uint32_t> degree;
  const std::vector<Chain> chains = crease_chains(mesh.positions.size(), features, degree);
  r.feature_edges = features.size();
  r.crease_chains = chains.size();
  std::vector<std::uint8_t> on_crease(n, 0);
  GapStats gaps;
  for (const Chain& chain : chains) chain_gaps(mesh, chain, points, grid, eps, on_crease, gaps);
  r.crease_length = gaps.total;
  r.crease_points = static_cast<std::size_t>(std::count(on_crease.begin(), on_crease.end(), 1));
  r.feature_gap_max = gaps.max / spacing;
  r.feature_gap_mean = gaps.gaps > 0 ? gaps.total / static_cast<double>(gaps.gaps) / spacing : 0.0;
  for (std::size_t v = 0; v < mesh.positions.size(); ++v) {
    if (degree[v] < 3) continue;
    ++r.corners;
    if (grid.nearest(mesh.positions[v], none).second < eps) ++r.corners_hit;
  }
}

/// The points snapped to each M_ref vertex (CSR: at[first[v], first[v + 1])), and the mask of
/// the vertices holding a point.
struct PointsAtVertices {
  std::vector<std::uint32_t> first;
  std::vector<Index> at;
  std::vector<std::uint8_t> mask;
};

PointsAtVertices points_at_vertices(const std::vector<Index>& snapped, std::size_t nv) {
  const std::size_t n = snapped.size();
  PointsAtVertices out;
  out.first.assign(nv + 1, 0);
  for (Index v : snapped) ++out.first[v + 1];
  for (std::size_t v = 0; v < nv; ++v) out.first[v + 1] += out.first[v];
  out.at.resize(n);
  std::vector<std::uint32_t> fill(out.first.begin(), out.first.end() - 1);
  for (std::size_t i = 0; i < n; ++i) out.at[fill[snapped[i]]++] = static_cast<Index>(i);
  out.mask.assign(nv, 0);
  for (Index v : snapped) out.mask[v] = 1;
  return out;
}

/// Per point, along M_ref: the nearest other point and, with `radii`, the pairs closer than
/// their radius allows.
std::vector<PerPoint> geodesic_neighbours(const TriangleMesh& m, const VertexAdjacency& adjacency,
                                          const std::vector<Vec3>& points,
                                          const std::vector<double>* radii,
                                          const std::vector<Index>& snapped,
                                          const PointsAtVertices& held, double spacing,
                                          const QualityOptions& options) {
  const std::size_t n = points.size();
  const auto& first = held.first;
  const auto& at = held.at;
  const auto& mask = held.mask;
  // A geodesic is never shorter than the chord: that bounds the snapping error from below.
  auto distance = [&](Index s, Index t, double d_ref) {
    return std::max(d_ref, (points[s] - points[t]).norm());
  };
  std::vector<PerPoint> per(n);
  tbb::enumerable_thread_specific<SearchState> states(
      [&] { return SearchState(m, adjacency, options.geodesic, mask); });
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n, 16), [&](const auto& range) {
    SearchState& state = states.local();
    for (std::size_t si = range.begin(); si != range.end(); ++si) {
      const auto s = static_cast<Index>(si);
      const Index v = snapped[s];
      PerPoint& out = per[s];
      for (std::uint32_t k = first[v]; k < first[v + 1]; ++k)
        if (at[k] != s) out.nn = std::min(out.nn, distance(s, at[k], 0.0));
      // Nearest other vertex holding a point; grow further while the front finds none.
      state.stop[v] = 0;
      std::size_t reached = 0;
      for (double radius = kFirstSearch * spacing;; radius *= 4.0) {
        const bool passed = state.search.grow(v, radius, state.stop.data());
        const auto visited = state.search.visited();
        if (!passed) {
          const auto& hit = visited.back();
          for (std::uint32_t k = first[hit.vertex]; k < first[hit.vertex + 1]; ++k)
            out.nn = std::min(out.nn, distance(s, at[k], hit.distance));
          break;
        }
        if (visited.size() == reached) break;  // the component holds no other point
        reached = visited.size();
      }
      state.stop[v] = 1;
      if (radii == nullptr) continue;
      // Pairs (s, t) with R(s) > R(t), or equal radii and s < t, are checked from s.
      const double rs = (*radii)[s];
      if (!(out.nn < kRadiusSearch * rs)) continue;
      state.search.grow(v, kRadiusSearch * rs);
      for (const auto& visit : state.search.visited()) {
        if (!mask[visit.vertex]) continue;
        for (std::uint32_t k = first[visit.vertex]; k < first[visit.vertex + 1]; ++k) {
          const Index t = at[k];
          const double rt = (*radii)[t];
          if (t == s || rt > rs || (rt == rs && t < s)) continue;
          const double ratio = distance(s, t, visit.distance) / rs;
          out.pair_ratio = std::min(out.pair_ratio, ratio);
          if (ratio < 1.0 - options.radius_tolerance) ++out.violations;
        }
      }
    }
  });
  return per;
}

/// The geodesic figures of the report from the per-point results.
void summarise_geodesic(const std::vector<PerPoint>& per, bool with_radii, QualityReport& r) {
  const std::size_t n = per.size();
  const double spacing = r.spacing;
  r.d_min_geodesic = kInf;
  double nn_sum = 0.0;
  std::size_t finite = 0;
  double pair_ratio = kRadiusSearch;
  for (const PerPoint& p : per) {
    r.d_min_geodesic = std::min(r.d_min_geodesic, p.nn);
    if (std::isfinite(p.nn)) {
      nn_sum += p.nn / spacing;
      ++finite;
    } else {
      ++r.isolated_points;
    }
    pair_ratio = std::min(pair_ratio, p.pair_ratio);
    r.radius_violations += p.violations;
  }
  r.rho_geodesic = r.d_min_geodesic / spacing;
  r.nn_geodesic.resize(n);
  for (std::size_t i = 0; i < n; ++i) r.nn_geodesic[i] = per[i].nn / spacing;
  r.mean_nn_geodesic = finite > 0 ? nn_sum / static_cast<double>(finite) : kInf;
  if (with_radii) r.radius_ratio_min = pair_ratio;
}

}  // namespace

QualityReport analyze_samples(const TriangleMesh& mesh, const std::vector<Vec3>& points,
                              const std::vector<double>* radii, const QualityOptions& options) {
  check_quality_arguments(mesh, points, radii, options);
  QualityReport r;
  const std::size_t n = points.size();
  r.count = n;
  r.area = surface_area(mesh);
  r.bbox_diagonal = bounding_box(mesh.positions).diagonal();
  r.spacing = detail::hexagonal_spacing(r.area, n);
  const double spacing = r.spacing;
  const double eps = kOnFeatureFraction * r.bbox_diagonal;

  const PointGrid grid(points, spacing);
  measure_euclidean(points, grid, r);
  measure_features(mesh, points, grid, options, eps, r);

  // M_ref and the snapped points.
  const ReferenceMesh reference = build_reference_mesh(
      mesh, points, options.geodesic_edge_fraction * spacing, options.max_reference_vertices);
  const TriangleMesh& m = reference.refined.mesh;
  r.reference_vertices = m.positions.size();
  r.reference_edge = reference.refined.longest_edge;
  const VertexAdjacency adjacency(m);
  double snap_sum = 0.0;
  for (double d : reference.snap_distance) {
    r.snap_max = std::max(r.snap_max, d / spacing);
    snap_sum += d / spacing;
  }
  r.snap_mean = snap_sum / static_cast<double>(n);

  const PointsAtVertices held = points_at_vertices(reference.snapped, m.positions.size());
  const std::vector<PerPoint> per =
      geodesic_neighbours(m, adjacency, points, radii, reference.snapped, held, spacing, options);
  summarise_geodesic(per, radii != nullptr, r);

  // Coverage: the largest distance from an M_ref vertex to the nearest vertex holding a point.
  std::vector<Index> sources;
  for (std::size_t v = 0; v < m.positions.size(); ++v)
    if (held.mask[v]) sources.push_back(static_cast<Index>(v));
  r.coverage =
      coverage_distance(m, adjacency, options.geodesic, sources, kCoverageCap * spacing) / spacing;
  return r;
}

}  // namespace bluenoise
