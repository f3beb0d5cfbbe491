// SPDX-License-Identifier: MIT
// Internal: the remesh's triangles as an OpenMesh halfedge mesh, for the edge flips (flips.cpp;
// why OpenMesh there: docs/remesh.md, "Why the remesh's flips use OpenMesh's halfedge mesh").
#pragma once

#include <OpenMesh/Core/Mesh/DefaultTriMesh.hh>
#include <optional>

#include "bluenoise/mesh.h"

namespace bluenoise::remesh {

/// OpenMesh::TriMesh of `mesh`: vertex i and face f keep their indices. nullopt when add_face
/// refuses a triangle (a non-manifold or inconsistently oriented configuration, which the
/// remesh's checks exclude before any flip pass).
[[nodiscard]] std::optional<OpenMesh::TriMesh> to_halfedge_mesh(const TriangleMesh& mesh);

}  // namespace bluenoise::remesh
