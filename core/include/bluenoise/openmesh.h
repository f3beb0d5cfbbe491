// SPDX-License-Identifier: MIT
// OpenMesh adapter (target bluenoise::openmesh): sample an OpenMesh::TriMesh, get the samples
// and the remesh back as OpenMesh meshes.
//
//   OpenMesh::TriMesh mesh;  // e.g. read with OpenMesh::IO::read_mesh
//   bluenoise::PipelineOptions options;
//   options.sampling.target_samples = 2000;
//   options.triangulate = true;  // also the remesh
//   bluenoise::OpenMeshSampling s = bluenoise::sample_openmesh(mesh, options);
//   auto cls = OpenMesh::getProperty<OpenMesh::VertexHandle, int>(s.samples, "class");
//
// Both output meshes carry, per vertex: the position, the normal (vertex_normals attribute),
// and two named vertex properties, "class" (int: 0 corner, 1 sharp, 2 smooth) and "radius"
// (double, the Poisson-disk radius in mesh units). `samples` has vertices only; `remesh`
// (with options.triangulate) has the same vertices in the same order plus the triangles.
// The input goes through the same repair and pipeline as `bluenoise sample` (pipeline.h);
// deleted elements (status attribute) are skipped.
#pragma once

#include <OpenMesh/Core/Mesh/DefaultTriMesh.hh>  // OpenMesh::TriMesh (double precision)
#include <optional>

#include "bluenoise/pipeline.h"

namespace bluenoise {

/// Names of the per-vertex properties the adapter adds.
inline constexpr const char* kOpenMeshClassProperty = "class";
inline constexpr const char* kOpenMeshRadiusProperty = "radius";

struct OpenMeshSampling {
  OpenMesh::TriMesh samples;                ///< one vertex per sample, no faces
  std::optional<OpenMesh::TriMesh> remesh;  ///< with options.triangulate
  SamplingReport report;
};

/// Samples `mesh`. Throws like sample_loaded (pipeline.h); Error(Internal) if OpenMesh refuses
/// a remesh triangle (the remesh is checked manifold and oriented before, so it should not).
[[nodiscard]] OpenMeshSampling sample_openmesh(const OpenMesh::TriMesh& mesh,
                                               const PipelineOptions& options);

/// The conversions sample_openmesh uses.
[[nodiscard]] TriangleMesh to_triangle_mesh(const OpenMesh::TriMesh& mesh);
/// `vertices` (same count as mesh.positions) gives the normals and the two properties.
[[nodiscard]] OpenMesh::TriMesh to_openmesh(const TriangleMesh& mesh, const SampleSet& vertices);

}  // namespace bluenoise
