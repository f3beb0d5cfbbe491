// SPDX-License-Identifier: MIT
// Generated shapes with known answers (corners, creases, genus), for tests and examples.
// Every shape is closed, edge- and vertex-manifold and oriented outward (positive volume).
#pragma once

#include <string>
#include <vector>

#include "bluenoise/mesh.h"

namespace bluenoise {

/// Axis-aligned cube [-s/2, s/2]^3, each face split into n x n quads (2 triangles each).
[[nodiscard]] TriangleMesh make_cube(double size = 1.0, int n = 1);
/// Icosphere: an icosahedron subdivided `levels` times (20 * 4^levels faces), projected to radius.
[[nodiscard]] TriangleMesh make_icosphere(int levels = 3, double radius = 1.0);
/// Closed cylinder along z, centred at the origin: `segments` around, `rings` bands along the side,
/// flat caps triangulated as fans around a centre vertex.
[[nodiscard]] TriangleMesh make_cylinder(double radius = 0.5, double height = 1.0,
                                         int segments = 64, int rings = 8);
/// Torus around z: major radius R, minor radius r, nu x nv quads (genus 1).
[[nodiscard]] TriangleMesh make_torus(double major_radius = 1.0, double minor_radius = 0.35,
                                      int nu = 64, int nv = 32);
/// A rectangular plate (x in [0, k+1] or at least [0,2], y in [0,1], z in [0, thickness]) with k
/// round through-holes in a row: genus k. `segments` per hole circle: a multiple of 4, >= 8
/// (Error(Usage) otherwise, as for every out-of-range parameter).
[[nodiscard]] TriangleMesh make_plate_with_holes(int holes, double thickness = 0.2,
                                                 int segments = 32);
/// An L-shaped machined bracket with chamfered outer edges and two round through-holes
/// (genus 2): a CAD-like part with corners, straight and circular creases. `segments`: a
/// multiple of 4, >= 8.
[[nodiscard]] TriangleMesh make_bracket(int segments = 32);

/// Names accepted by make_shape(): cube, sphere, cylinder, torus, plate1..plate9, bracket.
[[nodiscard]] std::vector<std::string> shape_names();
/// Builds a shape by name with its defaults. Throws Error(Usage) for an unknown name.
[[nodiscard]] TriangleMesh make_shape(const std::string& name);

}  // namespace bluenoise
