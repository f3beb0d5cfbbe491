// SPDX-License-Identifier: MIT
#include "bluenoise/geodesic.h"

#include <oneapi/tbb/blocked_range.h>
#include <oneapi/tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <functional>

namespace bluenoise {
namespace {

/// Fast-marching update of C from the finalised A and B of triangle (A, B, C): unfold a virtual
/// point source S with |SA| = da, |SB| = db on the far side of AB and return |SC| when the ray
/// S->C crosses segment AB; otherwise infinity (the edge updates cover that case).
double triangle_update(const Vec3& a, const Vec3& b, const Vec3& c, double da, double db) {
  const Vec3 ab = b - a;
  const double len = ab.norm();
  if (!(len > 0.0)) return GeodesicSearch::kInfinity;
  const Vec3 ex = ab / len;
  const Vec3 ac = c - a;
  const double cx = ac.dot(ex);
  const double cy = (ac - cx * ex).norm();
  const double sx = (da * da - db * db + len * len) / (2.0 * len);
  const double sy2 = da * da - sx * sx;
  if (sy2 < 0.0 || !(cy > 0.0)) return GeodesicSearch::kInfinity;
  const double sy = -std::sqrt(sy2);
  const double x0 = sx + (cx - sx) * (-sy / (cy - sy));
  if (x0 < 0.0 || x0 > len) return GeodesicSearch::kInfinity;
  const double dx = cx - sx, dy = cy - sy;
  return std::sqrt(dx * dx + dy * dy);
}

}  // namespace

GeodesicSearch::GeodesicSearch(const TriangleMesh& mesh, const VertexAdjacency& adjacency,
                               Geodesic method)
    : mesh_(mesh),
      adjacency_(adjacency),
      method_(method),
      distance_(mesh.positions.size(), kInfinity),
      final_(mesh.positions.size(), 0),
      longest_edge_(mesh.positions.size(), 0.0f),
      origin_(mesh.positions.size(), 0) {
  const auto& p = mesh.positions;
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, p.size(), 8192), [&](const auto& r) {
    for (std::size_t v = r.begin(); v != r.end(); ++v) {
      double longest = 0.0;
      for (Index w : adjacency.neighbors(static_cast<Index>(v)))
        longest = std::max(longest, (p[w] - p[v]).norm());
      // Rounded up, so the float never understates the edge.
      longest_edge_[v] = std::nextafter(static_cast<float>(longest), HUGE_VALF);
    }
  });
}

void GeodesicSearch::ball(Index source, double radius) {
  reset();
  const auto& p = mesh_.positions;
  const Vec3 centre = p[source];
  final_[source] = 1;
  touched_.push_back(source);
  visited_.push_back({source, 0.0});
  for (std::size_t next = 0; next < visited_.size(); ++next) {
    for (Index w : adjacency_.neighbors(visited_[next].vertex)) {
      if (final_[w]) continue;
      const double chord = (p[w] - centre).norm();
      if (!(chord < radius + static_cast<double>(longest_edge_[w]))) continue;
      final_[w] = 1;
      touched_.push_back(w);
      visited_.push_back({w, chord});
    }
  }
}

bool GeodesicSearch::grow(Index source, double radius, const std::uint8_t* stop) {
  const Index sources[] = {source};
  return run(sources, radius, stop, nullptr, nullptr);
}

void GeodesicSearch::relax_field(std::span<const Index> sources, std::vector<double>& field,
                                 std::vector<Index>* nearest) {
  run(sources, kInfinity, nullptr, &field, nearest);
}

void GeodesicSearch::update(Index w, double candidate, Index origin,
                            const std::vector<double>* field) {
  if (final_[w] || !(candidate < distance_[w])) return;
  if (field != nullptr && !(candidate < (*field)[w])) return;
  if (distance_[w] == kInfinity) touched_.push_back(w);
  distance_[w] = candidate;
  origin_[w] = origin;
  heap_.emplace_back(candidate, w);
  std::push_heap(heap_.begin(), heap_.end(), std::greater<>{});
}

bool GeodesicSearch::run(std::span<const Index> sources, double radius, const std::uint8_t* stop,
                         std::vector<double>* field, std::vector<Index>* nearest) {
  reset();
  for (Index s : sources) update(s, 0.0, s, field);
  const auto& p = mesh_.positions;
  bool complete = true;
  while (!heap_.empty()) {
    std::pop_heap(heap_.begin(), heap_.end(), std::greater<>{});
    const auto [d, u] = heap_.back();
    heap_.pop_back();
    if (final_[u] || d > distance_[u]) continue;  // stale entry
    if (!(d < radius)) break;
    final_[u] = 1;
    visited_.push_back({u, d});
    if (field != nullptr) (*field)[u] = d;
    if (nearest != nullptr) (*nearest)[u] = origin_[u];
    if (stop != nullptr && stop[u] != 0) {
      complete = false;
      break;
    }
    const Index o = origin_[u];
    for (Index w : adjacency_.neighbors(u))
      if (!final_[w]) update(w, d + (p[w] - p[u]).norm(), o, field);
    if (method_ == Geodesic::Fmm) {
      // Only a triangle with exactly one other finalised corner can update its third corner.
      for (Index t : adjacency_.triangles(u)) {
        const auto [j, k] = opposite_edge(mesh_, u, t);
        if (final_[j] == final_[k]) continue;
        if (final_[j]) {
          update(k, triangle_update(p[u], p[j], p[k], d, distance_[j]), o, field);
        } else {
          update(j, triangle_update(p[u], p[k], p[j], d, distance_[k]), o, field);
        }
      }
    }
  }
  return complete;
}

void GeodesicSearch::reset() {
  for (Index v : touched_) {
    distance_[v] = kInfinity;
    final_[v] = 0;
  }
  touched_.clear();
  visited_.clear();
  heap_.clear();
}

}  // namespace bluenoise
