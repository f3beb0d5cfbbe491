// SPDX-License-Identifier: MIT
// Face data, bend vertices and tensor eigenvalues, shared by the classification's steps.
#include <oneapi/tbb/blocked_range.h>
#include <oneapi/tbb/parallel_for.h>

#include <Eigen/Eigenvalues>
#include <algorithm>

#include "classification_internal.h"

namespace bluenoise::detail {

FaceData face_data(const TriangleMesh& mesh, bool with_centroids) {
  FaceData d;
  const std::size_t nf = mesh.triangles.size();
  d.normals.resize(nf);
  if (with_centroids) d.centroids.resize(nf);
  d.areas.resize(nf);
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, nf, 4096), [&](const auto& r) {
    for (std::size_t f = r.begin(); f != r.end(); ++f) {
      const auto& [a, b, c] = mesh.triangles[f];
      const Vec3 cross =
          (mesh.positions[b] - mesh.positions[a]).cross(mesh.positions[c] - mesh.positions[a]);
      const double norm = cross.norm();
      d.areas[f] = 0.5 * norm;
      d.normals[f] = norm > 0.0 ? Vec3(cross / norm) : Vec3::Zero();
      if (with_centroids)
        d.centroids[f] = (mesh.positions[a] + mesh.positions[b] + mesh.positions[c]) / 3.0;
    }
  });
  return d;
}

std::array<double, 3> normalised_eigenvalues(const Eigen::Matrix3d& tensor) {
  const double trace = tensor.trace();
  if (!(trace > 0.0)) return {1.0, 0.0, 0.0};
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> solver;
  solver.computeDirect(tensor / trace, Eigen::EigenvaluesOnly);
  const Vec3 ev = solver.eigenvalues().cwiseMax(0.0);  // ascending
  const double sum = ev.sum();
  return {ev[2] / sum, ev[1] / sum, ev[0] / sum};
}

namespace {

/// The bend test with the face normals given by normal_of(f).
template <class NormalOf>
std::vector<std::uint8_t> bend_vertices_by(const VertexAdjacency& adjacency, NormalOf&& normal_of) {
  std::vector<std::uint8_t> is_bend(adjacency.vertex_count(), 0);
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, is_bend.size(), 4096), [&](const auto& r) {
    for (std::size_t v = r.begin(); v != r.end(); ++v) {
      const auto around = adjacency.triangles(static_cast<Index>(v));
      if (around.empty()) continue;
      const Vec3 first = normal_of(around[0]);
      is_bend[v] = std::any_of(around.begin(), around.end(), [&](Index f) {
        return normal_of(f).cross(first).squaredNorm() > 1e-12;
      });
    }
  });
  return is_bend;
}

}  // namespace

std::vector<std::uint8_t> bend_vertices(const VertexAdjacency& adjacency, const FaceData& faces) {
  return bend_vertices_by(adjacency, [&](Index f) -> const Vec3& { return faces.normals[f]; });
}

std::vector<std::uint8_t> bend_vertices(const TriangleMesh& mesh,
                                        const VertexAdjacency& adjacency) {
  return bend_vertices_by(adjacency, [&](Index f) { return triangle_normal(mesh, f); });
}

}  // namespace bluenoise::detail
