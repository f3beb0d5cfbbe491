// SPDX-License-Identifier: MIT
// Internal: the pieces of the classification (bluenoise/classification.h and
// docs/classification.md explain the method), one file each: vote_geometry.cpp (face data,
// bend vertices, eigenvalues), normal_filter.cpp (the bilateral normal filter),
// cluster_spread.cpp (the crease and corner cluster tests), tensor_voting.cpp (the vote mesh and
// its tensors), tensor_field.cpp (the tensors at M_sub's vertices) and classify.cpp (the classes).
#pragma once

#include <oneapi/tbb/enumerable_thread_specific.h>

#include <Eigen/Core>
#include <algorithm>
#include <array>
#include <cstdint>
#include <span>
#include <utility>
#include <vector>

#include "bluenoise/classification.h"
#include "bluenoise/errors.h"
#include "bluenoise/mesh.h"
#include "bluenoise/mesh_topology.h"

namespace bluenoise::detail {

struct FaceData {
  std::vector<Vec3> normals;
  std::vector<Vec3> centroids;
  std::vector<double> areas;
};

/// Without centroids (M_sub: its searches gather vertices only) a third less memory.
[[nodiscard]] FaceData face_data(const TriangleMesh& mesh, bool with_centroids = true);

/// Eigenvalues of a symmetric positive semi-definite tensor, normalised to sum 1, descending.
[[nodiscard]] std::array<double, 3> normalised_eigenvalues(const Eigen::Matrix3d& tensor);

/// A bend vertex has two incident face normals more than ~1e-6 rad apart (up to sign: tensor
/// voting cannot see a fold): from the normals in `faces`...
[[nodiscard]] std::vector<std::uint8_t> bend_vertices(const VertexAdjacency& adjacency,
                                                      const FaceData& faces);
/// ... or from the mesh's raw face normals, computed where needed instead of stored (M_sub:
/// 32 B per face, ~64 B per vertex at the classification's memory peak).
[[nodiscard]] std::vector<std::uint8_t> bend_vertices(const TriangleMesh& mesh,
                                                      const VertexAdjacency& adjacency);

/// Bilateral normal filter: each face normal becomes the normalised sum of A_g exp(-(1 - n_f.n_g)
/// / (1 - cos angle)) n_g over the faces g sharing a vertex with f (f included), `iterations`
/// times. Faces across a crease much sharper than `angle` barely count, so creases stay sharp
/// while per-face noise averages out. Parallel; each face reads only the previous iteration.
void denoise_normals(const TriangleMesh& mesh, const VertexAdjacency& adjacency, FaceData& faces,
                     int iterations, double angle_deg, double cell, const CancelFlag& cancel);

/// Per-thread scratch for neighbourhood searches: visit stamps instead of clearing arrays.
struct Scratch {
  std::vector<std::uint32_t> vertex_stamp, face_stamp;
  std::uint32_t stamp = 0;
  std::vector<Index> queue, faces;
};

/// Gathers the vertices within Euclidean distance sigma of v that are connected to v through
/// such vertices, and the faces around them whose centroid is within face_radius (default
/// sigma; plus v's own faces, listed first; no faces when `faces` has no centroids).
class Neighbourhood {
 public:
  Neighbourhood(const TriangleMesh& mesh, const VertexAdjacency& adjacency, const FaceData& faces,
                double sigma, double face_radius = 0.0)
      : mesh_(mesh),
        adjacency_(adjacency),
        faces_(faces),
        sigma_(sigma),
        face_radius_(face_radius > 0.0 ? face_radius : sigma),
        scratch_([&] {
          Scratch s;
          s.vertex_stamp.assign(mesh.positions.size(), 0);
          s.face_stamp.assign(faces.centroids.empty() ? 0 : mesh.triangles.size(), 0);
          return s;
        }) {}

  /// Returns the vertices reached (in queue) and the faces (in faces).
  const Scratch& gather(Index v) {
    Scratch& s = scratch_.local();
    if (++s.stamp == 0) {  // wrapped: reset
      std::fill(s.vertex_stamp.begin(), s.vertex_stamp.end(), 0);
      std::fill(s.face_stamp.begin(), s.face_stamp.end(), 0);
      s.stamp = 1;
    }
    const Vec3& p = mesh_.positions[v];
    const double sigma2 = sigma_ * sigma_, face2 = face_radius_ * face_radius_;
    s.queue.assign(1, v);
    s.faces.clear();
    s.vertex_stamp[v] = s.stamp;
    for (std::size_t head = 0; head < s.queue.size(); ++head) {
      const Index u = s.queue[head];
      if (!faces_.centroids.empty())
        for (Index f : adjacency_.triangles(u)) {
          if (s.face_stamp[f] == s.stamp) continue;
          if (u == v || (faces_.centroids[f] - p).squaredNorm() <= face2) {
            s.face_stamp[f] = s.stamp;
            s.faces.push_back(f);
          }
        }
      for (Index w : adjacency_.neighbors(u)) {
        if (s.vertex_stamp[w] == s.stamp) continue;
        if ((mesh_.positions[w] - p).squaredNorm() > sigma2) continue;
        s.vertex_stamp[w] = s.stamp;
        s.queue.push_back(w);
      }
    }
    return s;
  }

 private:
  const TriangleMesh& mesh_;
  const VertexAdjacency& adjacency_;
  const FaceData& faces_;
  double sigma_, face_radius_;
  tbb::enumerable_thread_specific<Scratch> scratch_;
};

/// Per-thread scratch of the cluster tests: the large-scale weight of each face gathered
/// around a vertex (A_f exp(-3 d / sigma), as in its tensor) and the lists the tests fill.
struct ClusterScratch {
  std::vector<double> weights;
  std::vector<std::pair<double, double>> phi_weight;
  std::vector<std::pair<Vec3, double>> normal_weight;
};

/// cluster_spread() of the faces `around` (weights in s.weights) in the frame of the large
/// tensor: phi in the (e1, e2) plane, the angle to it as off-plane spread.
[[nodiscard]] double crease_spread_at(const FaceData& faces, const std::vector<Index>& around,
                                      const Eigen::Matrix3d& large, ClusterScratch& s);

/// corner_spread() of the faces `around`, weighted as in crease_spread_at().
[[nodiscard]] double corner_spread_at(const FaceData& faces, const std::vector<Index>& around,
                                      ClusterScratch& s);

/// The mean of two values of a field (interpolation along an edge).
inline float mean(float a, float b) { return 0.5f * (a + b); }
inline SymmetricTensor mean(const SymmetricTensor& a, const SymmetricTensor& b) {
  return SymmetricTensor::mean(a, b);
}

/// Vertex v's value of one TensorField field: stored, or the mean at its two sources.
template <class T>
T field_at(const std::vector<T>& field, std::span<const std::array<Index, 2>> sources,
           std::size_t v) {
  if (sources.empty()) return field[v];
  const auto [a, b] = sources[v];
  return a == b ? field[a] : mean(field[a], field[b]);
}

}  // namespace bluenoise::detail
