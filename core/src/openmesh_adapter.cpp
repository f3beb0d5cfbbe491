// SPDX-License-Identifier: MIT
#include <string>
#include <utility>
#include <vector>

#include "bluenoise/errors.h"
#include "bluenoise/openmesh.h"

namespace bluenoise {

TriangleMesh to_triangle_mesh(const OpenMesh::TriMesh& mesh) {
  TriangleMesh out;
  // OpenMesh indices of live vertices are not contiguous once elements are deleted: renumber.
  std::vector<Index> index(mesh.n_vertices(), 0);
  for (const auto v : mesh.vertices()) {  // skips deleted vertices
    index[static_cast<std::size_t>(v.idx())] = static_cast<Index>(out.positions.size());
    const OpenMesh::Vec3d& p = mesh.point(v);
    out.positions.emplace_back(p[0], p[1], p[2]);
  }
  for (const auto f : mesh.faces()) {
    Triangle t{};
    std::size_t k = 0;
    for (const auto v : f.vertices()) {
      if (k == 3)
        throw Error(ErrorCode::InvalidInput, "OpenMesh mesh: a face with more than 3 vertices");
      t[k++] = index[static_cast<std::size_t>(v.idx())];
    }
    if (k != 3)
      throw Error(ErrorCode::InvalidInput, "OpenMesh mesh: a face with fewer than 3 vertices");
    out.triangles.push_back(t);
  }
  return out;
}

OpenMesh::TriMesh to_openmesh(const TriangleMesh& mesh, const SampleSet& vertices) {
  if (vertices.size() != mesh.positions.size())
    throw Error(ErrorCode::Internal, "to_openmesh: " + std::to_string(vertices.size()) +
                                         " vertex records for " +
                                         std::to_string(mesh.positions.size()) + " vertices");
  OpenMesh::TriMesh out;
  out.request_vertex_normals();
  OpenMesh::VPropHandleT<int> cls;
  OpenMesh::VPropHandleT<double> radius;
  out.add_property(cls, kOpenMeshClassProperty);
  out.add_property(radius, kOpenMeshRadiusProperty);
  std::vector<OpenMesh::VertexHandle> handles;
  handles.reserve(mesh.positions.size());
  for (std::size_t i = 0; i < mesh.positions.size(); ++i) {
    const Vec3& p = mesh.positions[i];
    const Vec3& n = vertices.normals[i];
    const OpenMesh::VertexHandle v = out.add_vertex(OpenMesh::Vec3d(p.x(), p.y(), p.z()));
    out.set_normal(v, OpenMesh::Vec3d(n.x(), n.y(), n.z()));
    out.property(cls, v) = static_cast<int>(vertices.classes[i]);
    out.property(radius, v) = vertices.radii[i];
    handles.push_back(v);
  }
  for (const Triangle& t : mesh.triangles) {
    if (!out.add_face(handles[t[0]], handles[t[1]], handles[t[2]]).is_valid())
      throw Error(ErrorCode::Internal, "OpenMesh refused remesh triangle (" + std::to_string(t[0]) +
                                           ", " + std::to_string(t[1]) + ", " +
                                           std::to_string(t[2]) + "): not manifold");
  }
  return out;
}

OpenMeshSampling sample_openmesh(const OpenMesh::TriMesh& mesh, const PipelineOptions& options) {
  const std::string name = "OpenMesh mesh";
  LoadedMesh loaded;
  loaded.mesh = to_triangle_mesh(mesh);
  loaded.polygons = loaded.mesh.triangles.size();
  PipelineResult result = sample_loaded(loaded, name, 0.0, options);
  OpenMeshSampling out;
  out.samples = to_openmesh(TriangleMesh{result.samples.positions, {}}, result.samples);
  if (result.remesh) out.remesh = to_openmesh(*result.remesh, result.remesh_vertices);
  out.report = std::move(result.report);
  return out;
}

}  // namespace bluenoise
