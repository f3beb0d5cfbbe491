// SPDX-License-Identifier: MIT
#include "bluenoise/eigen_api.h"

#include <string>
#include <utility>

#include "bluenoise/errors.h"

namespace bluenoise {

TriangleMesh to_triangle_mesh(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F,
                              const std::string& name) {
  if (V.cols() != 3 || F.cols() != 3)
    throw Error(ErrorCode::Usage, name + ": V must be #V x 3 and F #F x 3, got " +
                                      std::to_string(V.rows()) + " x " + std::to_string(V.cols()) +
                                      " and " + std::to_string(F.rows()) + " x " +
                                      std::to_string(F.cols()));
  TriangleMesh mesh;
  mesh.positions.resize(static_cast<std::size_t>(V.rows()));
  for (Eigen::Index i = 0; i < V.rows(); ++i) {
    const Vec3 p = V.row(i).transpose();
    if (!p.allFinite())
      throw Error(ErrorCode::InvalidInput,
                  name + ": vertex row " + std::to_string(i) + " has a non-finite coordinate");
    mesh.positions[static_cast<std::size_t>(i)] = p;
  }
  mesh.triangles.resize(static_cast<std::size_t>(F.rows()));
  for (Eigen::Index t = 0; t < F.rows(); ++t) {
    for (Eigen::Index k = 0; k < 3; ++k) {
      const int v = F(t, k);
      if (v < 0 || v >= V.rows())
        throw Error(ErrorCode::InvalidInput, name + ": face row " + std::to_string(t) +
                                                 " has vertex index " + std::to_string(v) +
                                                 ", outside 0.." + std::to_string(V.rows() - 1));
      mesh.triangles[static_cast<std::size_t>(t)][static_cast<std::size_t>(k)] =
          static_cast<Index>(v);
    }
  }
  return mesh;
}

void to_eigen(const TriangleMesh& mesh, Eigen::MatrixXd& V, Eigen::MatrixXi& F) {
  V.resize(static_cast<Eigen::Index>(mesh.positions.size()), 3);
  for (std::size_t i = 0; i < mesh.positions.size(); ++i)
    V.row(static_cast<Eigen::Index>(i)) = mesh.positions[i].transpose();
  F.resize(static_cast<Eigen::Index>(mesh.triangles.size()), 3);
  for (std::size_t t = 0; t < mesh.triangles.size(); ++t)
    for (std::size_t k = 0; k < 3; ++k)
      F(static_cast<Eigen::Index>(t), static_cast<Eigen::Index>(k)) =
          static_cast<int>(mesh.triangles[t][k]);
}

namespace {

void samples_to_eigen(const SampleSet& s, Eigen::MatrixXd& P, Eigen::MatrixXd& N,
                      Eigen::VectorXi& C, Eigen::VectorXd& R) {
  const auto n = static_cast<Eigen::Index>(s.size());
  P.resize(n, 3);
  N.resize(n, 3);
  C.resize(n);
  R.resize(n);
  for (Eigen::Index i = 0; i < n; ++i) {
    const auto k = static_cast<std::size_t>(i);
    P.row(i) = s.positions[k].transpose();
    N.row(i) = s.normals[k].transpose();
    C(i) = static_cast<int>(s.classes[k]);
    R(i) = s.radii[k];
  }
}

}  // namespace

EigenSamples sample_eigen(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F,
                          const PipelineOptions& options) {
  const std::string name = "Eigen mesh";
  LoadedMesh loaded;
  loaded.mesh = to_triangle_mesh(V, F, name);
  loaded.polygons = loaded.mesh.triangles.size();
  PipelineResult result = sample_loaded(loaded, name, 0.0, options);
  EigenSamples out;
  samples_to_eigen(result.samples, out.P, out.N, out.C, out.R);
  if (result.remesh) to_eigen(*result.remesh, out.V_remesh, out.F_remesh);
  out.report = std::move(result.report);
  return out;
}

void sample_eigen(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F,
                  const PipelineOptions& options, Eigen::MatrixXd& P, Eigen::MatrixXd& N,
                  Eigen::VectorXi& C, Eigen::VectorXd& R) {
  PipelineOptions no_remesh = options;
  no_remesh.triangulate = false;
  EigenSamples s = sample_eigen(V, F, no_remesh);
  P = std::move(s.P);
  N = std::move(s.N);
  C = std::move(s.C);
  R = std::move(s.R);
}

}  // namespace bluenoise
