// SPDX-License-Identifier: MIT
// The OpenMesh adapter (core/include/bluenoise/openmesh.h) on a cube built with OpenMesh: the
// samples where the cube's geometry says, the "class" and "radius" properties found by name,
// the remesh closed and of genus 0 by OpenMesh's own counts, deleted elements ignored.
#include <gtest/gtest.h>

#include <set>

#include "bluenoise/openmesh.h"
#include "unit_cube.h"

namespace bluenoise {
namespace {

OpenMesh::TriMesh openmesh_cube() {
  OpenMesh::TriMesh mesh;
  std::vector<OpenMesh::VertexHandle> v;
  for (const auto& p : testing::kCubeVertices) v.push_back(mesh.add_vertex({p[0], p[1], p[2]}));
  for (const auto& f : testing::kCubeFaces) mesh.add_face(v[f[0]], v[f[1]], v[f[2]]);
  return mesh;
}

PipelineOptions cube_options() {
  PipelineOptions o;
  o.sampling.target_samples = 400;
  o.sampling.seed = 3;
  o.triangulate = true;
  return o;
}

/// Checks every vertex of `mesh` against the cube truth; returns the class per vertex.
std::vector<int> expect_on_cube(const OpenMesh::TriMesh& mesh) {
  OpenMesh::VPropHandleT<int> cls;
  OpenMesh::VPropHandleT<double> radius;
  EXPECT_TRUE(mesh.get_property_handle(cls, "class"));
  EXPECT_TRUE(mesh.get_property_handle(radius, "radius"));
  EXPECT_TRUE(mesh.has_vertex_normals());
  std::vector<int> classes;
  if (!cls.is_valid() || !radius.is_valid()) return classes;
  std::set<std::array<long, 3>> corners;
  for (const auto v : mesh.vertices()) {
    const auto& p = mesh.point(v);
    const auto& n = mesh.normal(v);
    testing::expect_cube_sample({p[0], p[1], p[2]}, {n[0], n[1], n[2]}, mesh.property(cls, v),
                                mesh.property(radius, v), corners);
    classes.push_back(mesh.property(cls, v));
  }
  EXPECT_EQ(corners.size(), 8u);
  return classes;
}

TEST(OpenMeshAdapter, SamplesAndRemeshOfACubeCarryClassAndRadius) {
  const OpenMeshSampling s = sample_openmesh(openmesh_cube(), cube_options());
  ASSERT_GT(s.samples.n_vertices(), 200u);
  EXPECT_EQ(s.samples.n_faces(), 0u);
  EXPECT_EQ(s.samples.n_vertices(), s.report.samples);
  const std::vector<int> sample_classes = expect_on_cube(s.samples);

  ASSERT_TRUE(s.remesh.has_value());
  const OpenMesh::TriMesh& r = *s.remesh;
  ASSERT_EQ(r.n_vertices(), s.samples.n_vertices());
  EXPECT_EQ(expect_on_cube(r), sample_classes) << "remesh vertex i is sample i";
  for (const auto h : r.halfedges()) EXPECT_FALSE(r.is_boundary(h)) << "remesh has a hole";
  for (const auto v : r.vertices()) EXPECT_TRUE(r.is_manifold(v));
  const long euler = static_cast<long>(r.n_vertices()) - static_cast<long>(r.n_edges()) +
                     static_cast<long>(r.n_faces());
  EXPECT_EQ(euler, 2) << "a closed genus-0 surface";
}

TEST(OpenMeshAdapter, DeletedElementsAreNotSampled) {
  OpenMesh::TriMesh mesh = openmesh_cube();
  mesh.request_vertex_status();
  mesh.request_edge_status();
  mesh.request_face_status();
  // A far triangle, then deleted (no garbage collection): if read, it would pull samples out
  // to x = 100.
  const auto far_a = mesh.add_vertex({100, 0, 0});
  const auto far_b = mesh.add_vertex({100, 1, 0});
  const auto far_c = mesh.add_vertex({100, 0, 1});
  ASSERT_TRUE(mesh.add_face(far_a, far_b, far_c).is_valid());
  for (const auto v : {far_a, far_b, far_c}) mesh.delete_vertex(v, true);
  ASSERT_EQ(mesh.n_vertices(), 11u);  // still stored, marked deleted
  PipelineOptions o = cube_options();
  o.triangulate = false;
  const OpenMeshSampling s = sample_openmesh(mesh, o);
  expect_on_cube(s.samples);
  EXPECT_EQ(s.report.input_vertices, 8u);
  EXPECT_EQ(s.report.input_triangles, 12u);
}

}  // namespace
}  // namespace bluenoise
