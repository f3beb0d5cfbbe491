// SPDX-License-Identifier: MIT
// Edge flips towards the Delaunay criterion, keeping the creases.
#include <numbers>
#include <tuple>
#include <unordered_map>
#include <utility>

#include "remesh_internal.h"

namespace bluenoise::remesh {

namespace {

class Flipper {
 public:
  Flipper(TriangleMesh& mesh, std::unordered_set<std::uint64_t> protected_edges,
          double cos_max_dihedral)
      : mesh_(mesh), protected_(std::move(protected_edges)), cos_max_(cos_max_dihedral) {
    const auto& tris = mesh_.triangles;
    face_count_.assign(mesh_.positions.size(), 0);
    for (std::size_t f = 0; f < tris.size(); ++f)
      for (int i = 0; i < 3; ++i) {
        half_[directed_key(tris[f][i], tris[f][(i + 1) % 3])] = static_cast<std::uint32_t>(f);
        ++face_count_[tris[f][i]];
      }
  }

  std::size_t run(const CancelFlag& cancel) {
    std::vector<std::uint64_t> stack;
    for (const auto& [key, f] : half_)
      if ((key >> 32) < (key & 0xffffffffu)) stack.push_back(key);
    std::sort(stack.begin(), stack.end());  // deterministic order
    std::size_t flips = 0;
    const std::size_t limit = 20 * mesh_.triangles.size() + 100;
    while (!stack.empty() && flips < limit) {
      const std::uint64_t key = stack.back();
      stack.pop_back();
      const auto a = static_cast<Index>(key >> 32), b = static_cast<Index>(key & 0xffffffffu);
      if (try_flip(a, b, stack)) {
        if ((++flips & 1023u) == 0) cancel.check();
      }
    }
    return flips;
  }

  /// The feature edges after run(): a flipped feature edge is replaced by its two halves.
  [[nodiscard]] const std::unordered_set<std::uint64_t>& protected_edges() const {
    return protected_;
  }

 private:
  /// Triangle (a, b, m) is flat with m between a and b.
  [[nodiscard]] bool apex_on_edge(Index m, Index a, Index b) const {
    const auto& p = mesh_.positions;
    return triangle_quality(p[a], p[b], p[m]) < kDegenerateQuality &&
           corner_angle(p[m], p[a], p[b]) > 2.0 * std::numbers::pi / 3.0;
  }

  [[nodiscard]] Index third(std::uint32_t f, Index a, Index b) const {
    for (Index v : mesh_.triangles[f])
      if (v != a && v != b) return v;
    return a;
  }

  bool try_flip(Index a, Index b, std::vector<std::uint64_t>& stack) {
    const auto i1 = half_.find(directed_key(a, b));
    const auto i2 = half_.find(directed_key(b, a));
    if (i1 == half_.end() || i2 == half_.end()) return false;
    if (face_count_[a] <= 3 || face_count_[b] <= 3) return false;
    const std::uint32_t f1 = i1->second, f2 = i2->second;  // f1 = (a, b, c), f2 = (b, a, d)
    const Index c = third(f1, a, b), d = third(f2, a, b);
    // A feature edge is flipped only when a sample lies on it (a flat triangle whose apex is
    // between a and b): the feature then runs a - apex - b, along the edges the flip keeps.
    Index on_feature = kNoLabel;
    if (protected_.count(edge_key(a, b)) != 0) {
      if (apex_on_edge(c, a, b)) {
        on_feature = c;
      } else if (apex_on_edge(d, a, b)) {
        on_feature = d;
      } else {
        return false;
      }
    }
    if (c == d || half_.count(directed_key(c, d)) != 0 || half_.count(directed_key(d, c)) != 0)
      return false;
    const auto& p = mesh_.positions;
    const double old_min =
        std::min(smallest_angle(p[a], p[b], p[c]), smallest_angle(p[b], p[a], p[d]));
    const double new_min =
        std::min(smallest_angle(p[d], p[b], p[c]), smallest_angle(p[c], p[a], p[d]));
    if (!(new_min > old_min + 1e-9)) return false;
    const Vec3 n1 = unit_normal(p[a], p[b], p[c]), n2 = unit_normal(p[b], p[a], p[d]);
    const Vec3 n3 = unit_normal(p[d], p[b], p[c]), n4 = unit_normal(p[c], p[a], p[d]);
    const double q1 = triangle_quality(p[a], p[b], p[c]), q2 = triangle_quality(p[b], p[a], p[d]);
    const bool degenerate = q1 < 0.05 || q2 < 0.05;
    if (!degenerate && n1.dot(n2) < cos_max_) return false;
    if (n3.dot(n4) < cos_max_) return false;
    // The normal of a flat triangle is rounding noise: the fold test uses the other's alone.
    const Vec3 mean = (q1 < kDegenerateQuality ? Vec3::Zero() : n1) +
                      (q2 < kDegenerateQuality ? Vec3::Zero() : n2);
    if (!(n3.dot(mean) > 0.0) || !(n4.dot(mean) > 0.0)) return false;
    if (!degenerate && (n3.dot(n1) < cos_max_ || n4.dot(n2) < cos_max_)) return false;
    // (a, b, c) + (b, a, d) -> (d, b, c) + (c, a, d).
    for (auto [u, v] : {std::pair{a, b}, {b, c}, {c, a}, {b, a}, {a, d}, {d, b}})
      half_.erase(directed_key(u, v));
    mesh_.triangles[f1] = {d, b, c};
    mesh_.triangles[f2] = {c, a, d};
    for (auto [u, v, f] :
         {std::tuple{d, b, f1}, {b, c, f1}, {c, d, f1}, {c, a, f2}, {a, d, f2}, {d, c, f2}})
      half_[directed_key(u, v)] = f;
    if (on_feature != kNoLabel) {
      protected_.erase(edge_key(a, b));
      protected_.insert(edge_key(a, on_feature));
      protected_.insert(edge_key(on_feature, b));
    }
    --face_count_[a];
    --face_count_[b];
    ++face_count_[c];
    ++face_count_[d];
    for (auto [u, v] : {std::pair{a, c}, {c, b}, {b, d}, {d, a}}) stack.push_back(edge_key(u, v));
    return true;
  }

  TriangleMesh& mesh_;
  std::unordered_set<std::uint64_t> protected_;
  double cos_max_;
  std::unordered_map<std::uint64_t, std::uint32_t> half_;
  std::vector<std::uint32_t> face_count_;
};

}  // namespace

FlipResult flip_edges(TriangleMesh& mesh, std::unordered_set<std::uint64_t> feature_edges,
                      double cos_max_dihedral, const CancelFlag& cancel) {
  Flipper flipper(mesh, std::move(feature_edges), cos_max_dihedral);
  FlipResult result;
  result.flips = flipper.run(cancel);
  result.feature_edges = flipper.protected_edges();
  return result;
}

}  // namespace bluenoise::remesh
