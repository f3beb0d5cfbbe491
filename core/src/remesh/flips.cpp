// SPDX-License-Identifier: MIT
// Edge flips towards the Delaunay criterion, keeping the creases, on OpenMesh's halfedge mesh
// (half the time of a directed-edge hash map at 40k triangles, the same triangles:
// bench/results/openmesh_remesh.md).
#include <algorithm>
#include <numbers>
#include <unordered_set>
#include <utility>
#include <vector>

#include "halfedge_mesh.h"
#include "remesh_internal.h"

namespace bluenoise::remesh {

using OpenMesh::TriMesh;
using VH = OpenMesh::VertexHandle;

std::optional<TriMesh> to_halfedge_mesh(const TriangleMesh& mesh) {
  TriMesh om;
  om.reserve(mesh.positions.size(), 3 * mesh.triangles.size() / 2 + 3, mesh.triangles.size());
  for (const Vec3& p : mesh.positions) om.add_vertex(TriMesh::Point(p.x(), p.y(), p.z()));
  for (const Triangle& t : mesh.triangles)
    if (!om.add_face(VH(static_cast<int>(t[0])), VH(static_cast<int>(t[1])),
                     VH(static_cast<int>(t[2])))
             .is_valid())
      return std::nullopt;
  return om;
}

namespace {

/// Triangle (a, b, m) is flat with m between a and b.
bool apex_on_edge(const std::vector<Vec3>& p, Index m, Index a, Index b) {
  return triangle_quality(p[a], p[b], p[m]) < kDegenerateQuality &&
         corner_angle(p[m], p[a], p[b]) > 2.0 * std::numbers::pi / 3.0;
}

}  // namespace

bool FlipRule::allows(Index a, Index b, Index c, Index d, Index& on_feature) const {
  // A feature edge is flipped only when a sample lies on it (a flat triangle whose apex is
  // between a and b): the feature then runs a - apex - b, along the edges the flip keeps.
  on_feature = kNoLabel;
  if (features.count(edge_key(a, b)) != 0) {
    if (apex_on_edge(p, c, a, b)) {
      on_feature = c;
    } else if (apex_on_edge(p, d, a, b)) {
      on_feature = d;
    } else {
      return false;
    }
  }
  const double old_min =
      std::min(smallest_angle(p[a], p[b], p[c]), smallest_angle(p[b], p[a], p[d]));
  const double new_min =
      std::min(smallest_angle(p[d], p[b], p[c]), smallest_angle(p[c], p[a], p[d]));
  if (!(new_min > old_min + 1e-9)) return false;
  const Vec3 n1 = unit_normal(p[a], p[b], p[c]), n2 = unit_normal(p[b], p[a], p[d]);
  const Vec3 n3 = unit_normal(p[d], p[b], p[c]), n4 = unit_normal(p[c], p[a], p[d]);
  const double q1 = triangle_quality(p[a], p[b], p[c]), q2 = triangle_quality(p[b], p[a], p[d]);
  const bool degenerate = q1 < 0.05 || q2 < 0.05;
  if (!degenerate && n1.dot(n2) < cos_max_dihedral) return false;
  if (n3.dot(n4) < cos_max_dihedral) return false;
  // The normal of a flat triangle is rounding noise: the fold test uses the other's alone.
  const Vec3 mean =
      (q1 < kDegenerateQuality ? Vec3::Zero() : n1) + (q2 < kDegenerateQuality ? Vec3::Zero() : n2);
  if (!(n3.dot(mean) > 0.0) || !(n4.dot(mean) > 0.0)) return false;
  if (!degenerate && (n3.dot(n1) < cos_max_dihedral || n4.dot(n2) < cos_max_dihedral)) return false;
  return true;
}

void record_flip(Index a, Index b, Index c, Index d, Index on_feature,
                 std::unordered_set<std::uint64_t>& features,
                 std::vector<std::uint32_t>& face_count, std::vector<std::uint64_t>& stack) {
  if (on_feature != kNoLabel) {
    features.erase(edge_key(a, b));
    features.insert(edge_key(a, on_feature));
    features.insert(edge_key(on_feature, b));
  }
  --face_count[a];
  --face_count[b];
  ++face_count[c];
  ++face_count[d];
  for (auto [u, v] : {std::pair{a, c}, {c, b}, {b, d}, {d, a}}) stack.push_back(edge_key(u, v));
}

namespace {

/// Flips on OpenMesh's halfedge mesh; geometry is read from `mesh.positions`. Each edge is
/// tried in a fixed order (its key, largest first, then the edges a flip changes), so the result
/// does not depend on hashing.
class Flipper {
 public:
  Flipper(TriangleMesh& mesh, TriMesh om, std::unordered_set<std::uint64_t> protected_edges,
          double cos_max_dihedral)
      : mesh_(mesh),
        om_(std::move(om)),
        protected_(std::move(protected_edges)),
        rule_{mesh.positions, protected_, cos_max_dihedral} {
    face_count_.assign(mesh_.positions.size(), 0);
    for (const Triangle& t : mesh_.triangles)
      for (Index v : t) ++face_count_[v];
    slot_.resize(mesh_.triangles.size());
    for (std::size_t f = 0; f < slot_.size(); ++f) slot_[f] = static_cast<std::uint32_t>(f);
  }

  std::size_t run(const CancelFlag& cancel) {
    std::vector<std::uint64_t> stack;
    stack.reserve(om_.n_edges());
    for (const auto e : om_.edges())
      if (!e.is_boundary())
        stack.push_back(
            edge_key(static_cast<Index>(e.v0().idx()), static_cast<Index>(e.v1().idx())));
    return run_flip_stack(stack, mesh_.triangles.size(), cancel,
                          [&](Index a, Index b, std::vector<std::uint64_t>& pushed) {
                            return try_flip(a, b, pushed);
                          });
  }

  /// Writes the faces back into mesh_.triangles: (a, b, c) + (b, a, d) became (d, b, c) in the
  /// first one's slot and (c, a, d) in the second's.
  void write_back() {
    for (const auto f : om_.faces()) {
      const auto h = om_.halfedge_handle(f);
      const auto h1 = om_.next_halfedge_handle(h);
      mesh_.triangles[slot_[static_cast<std::size_t>(f.idx())]] = {
          static_cast<Index>(om_.to_vertex_handle(h).idx()),
          static_cast<Index>(om_.to_vertex_handle(h1).idx()),
          static_cast<Index>(om_.to_vertex_handle(om_.next_halfedge_handle(h1)).idx())};
    }
  }

  /// The feature edges after run(): a flipped feature edge is replaced by its two halves.
  [[nodiscard]] const std::unordered_set<std::uint64_t>& protected_edges() const {
    return protected_;
  }

 private:
  bool try_flip(Index a, Index b, std::vector<std::uint64_t>& stack) {
    const auto h = om_.find_halfedge(VH(static_cast<int>(a)), VH(static_cast<int>(b)));
    if (!h.is_valid()) return false;
    const auto o = om_.opposite_halfedge_handle(h);
    if (om_.is_boundary(h) || om_.is_boundary(o)) return false;
    if (face_count_[a] <= 3 || face_count_[b] <= 3) return false;
    // f1 = (a, b, c) on h, f2 = (b, a, d) on o.
    const auto c = static_cast<Index>(om_.to_vertex_handle(om_.next_halfedge_handle(h)).idx());
    const auto d = static_cast<Index>(om_.to_vertex_handle(om_.next_halfedge_handle(o)).idx());
    if (c == d || om_.find_halfedge(VH(static_cast<int>(c)), VH(static_cast<int>(d))).is_valid())
      return false;
    Index on_feature = kNoLabel;
    if (!rule_.allows(a, b, c, d, on_feature)) return false;
    // OpenMesh turns f1 into (c, a, d) and f2 into (d, b, c), each starting at its new vertex;
    // the triangle list keeps (d, b, c) in f1's slot (the order the hash-map version gave, so
    // the output bytes did not change): swap the slots.
    const auto f1 = static_cast<std::size_t>(om_.face_handle(h).idx());
    const auto f2 = static_cast<std::size_t>(om_.face_handle(o).idx());
    om_.flip(om_.edge_handle(h));
    std::swap(slot_[f1], slot_[f2]);
    record_flip(a, b, c, d, on_feature, protected_, face_count_, stack);
    return true;
  }

  TriangleMesh& mesh_;
  TriMesh om_;
  std::unordered_set<std::uint64_t> protected_;
  FlipRule rule_;
  std::vector<std::uint32_t> face_count_;
  std::vector<std::uint32_t> slot_;  // face index -> index in mesh_.triangles
};

}  // namespace

FlipResult flip_edges(TriangleMesh& mesh, std::unordered_set<std::uint64_t> feature_edges,
                      double cos_max_dihedral, const CancelFlag& cancel) {
  std::optional<TriMesh> om = to_halfedge_mesh(mesh);
  // Not reached: every caller passes a mesh that met the checks. Without a halfedge mesh the
  // mesh stays as it is (still valid, only not improved).
  if (!om) return {0, std::move(feature_edges)};
  Flipper flipper(mesh, std::move(*om), std::move(feature_edges), cos_max_dihedral);
  FlipResult result;
  result.flips = flipper.run(cancel);
  flipper.write_back();
  result.feature_edges = flipper.protected_edges();
  return result;
}

}  // namespace bluenoise::remesh
