// SPDX-License-Identifier: MIT
// Region growing on a triangle mesh: Dijkstra on the edges or fast marching across the
// triangles, both label-setting with early stopping, and the surface ball (a breadth-first
// search bounded by the chord) that the sampler's certified conflict test uses
// (docs/sampling.md).
#pragma once

#include <cstdint>
#include <limits>
#include <span>
#include <vector>

#include "bluenoise/mesh.h"
#include "bluenoise/mesh_topology.h"

namespace bluenoise {

enum class Geodesic {
  Dijkstra,  ///< shortest paths along the edges (the paper's choice; metrication error)
  Fmm,       ///< fast-marching update across triangles from a virtual point source
};

/// Reusable state for geodesic searches on one mesh. Each search touches only the vertices it
/// reaches and resets them afterwards, so a search costs O(k log k) for k vertices reached.
/// Not thread-safe: use one per thread. The mesh and adjacency must outlive it.
class GeodesicSearch {
 public:
  static constexpr double kInfinity = std::numeric_limits<double>::infinity();

  struct Visit {
    Index vertex;
    double distance;
  };

  GeodesicSearch(const TriangleMesh& mesh, const VertexAdjacency& adjacency, Geodesic method);

  /// Finalises vertices in increasing distance from `source` while the distance is < radius.
  /// If `stop` is given, stops as soon as a finalised vertex u has stop[u] != 0 and returns
  /// false (that vertex is last in visited()); returns true when the front passed `radius`.
  bool grow(Index source, double radius, const std::uint8_t* stop = nullptr);

  /// The surface ball of `source`: breadth-first over the edges, through the vertices w with
  /// |w - source| < radius + e(w), e(w) the longest edge at w. It contains every vertex u whose
  /// geodesic distance from `source` along the mesh surface is < radius, whatever the
  /// triangles' shapes: every point x of a path shorter than radius has |x - source| < radius,
  /// the vertices w of a triangle through x have |w - x| <= e(w), and consecutive triangles of
  /// the path share a vertex. visited() lists the vertices reached (breadth-first order, not
  /// sorted) with their chord |u - source| as distance; some have chords >= radius.
  /// Ignores the method: no distances are propagated, so it is cheaper than grow().
  void ball(Index source, double radius);

  /// Lowers field[u] to the distance from the nearest of `sources` wherever that is smaller;
  /// expands only through vertices it improves. visited() lists the improved vertices. When
  /// `nearest` is given, nearest[u] is set to the source whose front reached u.
  void relax_field(std::span<const Index> sources, std::vector<double>& field,
                   std::vector<Index>* nearest = nullptr);

  /// The vertices finalised by the last call, in the order they were finalised.
  [[nodiscard]] std::span<const Visit> visited() const { return visited_; }

 private:
  bool run(std::span<const Index> sources, double radius, const std::uint8_t* stop,
           std::vector<double>* field, std::vector<Index>* nearest);
  void update(Index w, double candidate, Index origin, const std::vector<double>* field);
  void reset();

  const TriangleMesh& mesh_;
  const VertexAdjacency& adjacency_;
  Geodesic method_;
  std::vector<double> distance_;
  std::vector<std::uint8_t> final_;
  std::vector<float> longest_edge_;  ///< e(v), rounded up to float
  std::vector<Index> origin_;        ///< the source whose front gave distance_[v]
  std::vector<Index> touched_;
  std::vector<Visit> visited_;
  using Entry = std::pair<double, Index>;
  std::vector<Entry> heap_;  ///< min-heap (std::push_heap with std::greater), kept allocated
};

}  // namespace bluenoise
