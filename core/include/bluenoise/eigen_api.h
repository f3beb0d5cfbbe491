// SPDX-License-Identifier: MIT
// libigl-style entry point: a mesh as Eigen matrices in, the samples as Eigen matrices out.
//
//   Eigen::MatrixXd V;  // #V x 3 vertex positions
//   Eigen::MatrixXi F;  // #F x 3 vertex indices, 0-based, counter-clockwise seen from outside
//   bluenoise::PipelineOptions options;
//   options.sampling.target_samples = 2000;
//   const bluenoise::EigenSamples s = bluenoise::sample_eigen(V, F, options);
//   // s.P, s.N: #S x 3; s.C: class per sample (0 corner, 1 sharp, 2 smooth); s.R: radius
//
// The mesh goes through the same repair and pipeline as `bluenoise sample` (pipeline.h), so the
// samples are the same as the CLI's for the same mesh, options and seed.
#pragma once

#include <Eigen/Core>

#include "bluenoise/pipeline.h"

namespace bluenoise {

struct EigenSamples {
  Eigen::MatrixXd P;  ///< #S x 3 sample positions
  Eigen::MatrixXd N;  ///< #S x 3 unit normals
  Eigen::VectorXi C;  ///< #S classes: 0 corner, 1 sharp, 2 smooth (VertexClass)
  Eigen::VectorXd R;  ///< #S Poisson-disk radii, in mesh units
  /// With options.triangulate: the remesh, #S x 3 and #T x 3; row i of V_remesh is sample i
  /// (moved when options.triangulation.relax_iterations > 0). Empty otherwise.
  Eigen::MatrixXd V_remesh;
  Eigen::MatrixXi F_remesh;
  SamplingReport report;
};

/// Samples the mesh (V, F). Throws Error(Usage) when V or F does not have 3 columns,
/// Error(InvalidInput) for an index out of range or a non-finite coordinate (the message names
/// the row), and whatever sample_loaded throws (pipeline.h).
[[nodiscard]] EigenSamples sample_eigen(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F,
                                        const PipelineOptions& options);

/// The same with libigl's output-argument convention.
void sample_eigen(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F,
                  const PipelineOptions& options, Eigen::MatrixXd& P, Eigen::MatrixXd& N,
                  Eigen::VectorXi& C, Eigen::VectorXd& R);

/// Conversions used by sample_eigen, for callers that mix both worlds. to_triangle_mesh checks
/// like sample_eigen; `name` is used in its messages.
[[nodiscard]] TriangleMesh to_triangle_mesh(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F,
                                            const std::string& name = "Eigen mesh");
void to_eigen(const TriangleMesh& mesh, Eigen::MatrixXd& V, Eigen::MatrixXi& F);

}  // namespace bluenoise
