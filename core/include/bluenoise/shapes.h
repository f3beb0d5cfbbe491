// SPDX-License-Identifier: MIT
// Generated shapes with known answers (corners, creases, genus), for tests and examples.
// Every shape is closed, edge- and vertex-manifold and oriented outward (positive volume),
// except the saddle patch (open, one boundary loop).
#pragma once

#include <cstdint>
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

/// The cube [-s/2, s/2]^3 with every edge rounded to radius r (0 < r < s/2): the cube surface
/// mapped onto the rounded box (p -> c + r (p - c) / |p - c|, c = p clamped to the inner box);
/// each flat face part has n x n quads and each face's strip of a fillet `fillet_segments`.
[[nodiscard]] TriangleMesh make_filleted_cube(double fillet_radius, double size = 1.0, int n = 8,
                                              int fillet_segments = 4);
/// A closed cone along z: apex at (0, 0, height), base disk of `radius` at z = 0, `segments`
/// around, `rings` bands on the side and on the base.
[[nodiscard]] TriangleMesh make_cone(double radius = 0.5, double height = 1.0, int segments = 48,
                                     int rings = 8);
/// The open height field z = k (x^2 - y^2) over [-1, 1]^2, n x n quads: a saddle at the origin.
[[nodiscard]] TriangleMesh make_saddle(double k = 0.3, int n = 24);
/// A smooth blob: an icosphere (levels) with radius 1 + 0.15 sin(2x) sin(3y) cos(z).
[[nodiscard]] TriangleMesh make_blob(int levels = 2);
/// Moves every vertex by an isotropic Gaussian of standard deviation fraction * bounding-box
/// diagonal, from a portable generator (splitmix64 + Box-Muller) seeded by `seed`.
void add_gaussian_noise(TriangleMesh& mesh, double fraction, std::uint64_t seed = 1);

/// The plain closed shapes: cube, sphere, cylinder, torus, plate1..plate9, bracket.
[[nodiscard]] std::vector<std::string> shape_names();
/// Builds a shape by name: shape_names(), and the known-answer shapes coarse-sphere (320 faces),
/// coarse-torus (768), blob (320), cone, saddle; filleted-cube:R (fillet radius R, cube side 1);
/// and NAME-noise:F for cube, bracket and plate1..plate9: the shape refined to edges <= 1% of its
/// diagonal, then Gaussian noise of F * diagonal (seed 1). Throws Error(Usage) for an unknown name
/// or a bad parameter.
[[nodiscard]] TriangleMesh make_shape(const std::string& name);

}  // namespace bluenoise
