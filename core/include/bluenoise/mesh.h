// SPDX-License-Identifier: MIT
// Plain indexed triangle meshes and sample sets: the values the pipeline stages pass around.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>  // cross products
#include <array>
#include <cstdint>
#include <vector>

namespace bluenoise {

using Vec3 = Eigen::Vector3d;
using Index = std::uint32_t;
using Triangle = std::array<Index, 3>;

/// An indexed triangle mesh. Triangles are counter-clockwise seen from outside.
/// After repair_mesh() it is edge- and vertex-manifold (boundaries allowed).
struct TriangleMesh {
  std::vector<Vec3> positions;
  std::vector<Triangle> triangles;
};

/// Vertex classes of the paper, in dart-throwing order. The numeric values are the PLY `class`.
enum class VertexClass : std::uint8_t { Corner = 0, Sharp = 1, Smooth = 2 };

/// A sample set: one entry per sample, the arrays have equal length.
struct SampleSet {
  std::vector<Vec3> positions;
  std::vector<Vec3> normals;  ///< unit normals
  std::vector<VertexClass> classes;
  std::vector<double> radii;  ///< Poisson-disk radius R(s), in mesh units
  [[nodiscard]] std::size_t size() const { return positions.size(); }
};

struct BoundingBox {
  Vec3 min = Vec3::Zero();
  Vec3 max = Vec3::Zero();
  [[nodiscard]] double diagonal() const { return (max - min).norm(); }
};

[[nodiscard]] double triangle_area(const TriangleMesh& mesh, std::size_t t);
/// Unit normal of triangle t (zero vector for a degenerate triangle).
[[nodiscard]] Vec3 triangle_normal(const TriangleMesh& mesh, std::size_t t);
[[nodiscard]] double surface_area(const TriangleMesh& mesh);
[[nodiscard]] BoundingBox bounding_box(const std::vector<Vec3>& points);
/// The indices of `points` sorted along a Z-order (Morton) curve of cubic cells of size `cell`
/// (at least 2^-21 of the bounding box): points close in space come close in the order. Loops
/// that visit a mesh in this order touch memory that is close together, however the mesh was
/// numbered (subdivision appends its midpoints in split order, scattered over the surface).
[[nodiscard]] std::vector<Index> z_order(const std::vector<Vec3>& points, double cell);
/// Renumbers the vertices of `mesh` in z_order(positions, cell), so that searches over the
/// surface touch memory that is close together; the geometry is unchanged. Returns the order:
/// new vertex i is old vertex order[i].
std::vector<Index> reorder_along_z_curve(TriangleMesh& mesh, double cell);
/// Area-weighted vertex normals (unit; zero for isolated vertices).
[[nodiscard]] std::vector<Vec3> vertex_normals(const TriangleMesh& mesh);

/// Topological counts of a mesh, for reports and tests.
struct TopologyStats {
  std::size_t vertices = 0;  ///< referenced vertices
  std::size_t edges = 0;
  std::size_t faces = 0;
  std::size_t boundary_loops = 0;
  std::size_t components = 0;
  std::size_t nonmanifold_edges = 0;  ///< edges with more than two faces
  long euler_characteristic = 0;      ///< V - E + F
  long genus = 0;                     ///< (2C - b - chi) / 2, summed over components
};
[[nodiscard]] TopologyStats topology_stats(const TriangleMesh& mesh);

}  // namespace bluenoise
