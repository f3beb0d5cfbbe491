// SPDX-License-Identifier: MIT
// Internal: the mesh and sample writers' shared pieces; each writer returns the file's bytes.
#pragma once

#include <string>

#include "bluenoise/mesh_io.h"

namespace bluenoise::detail {

/// Shortest text that round-trips a double.
void append_double_text(std::string& out, double v);

/// Throws Error(Internal) when the sample set's arrays differ in length.
void check_samples(const SampleSet& s);

/// PLY with float positions and int32 indices; with `samples`, their per-vertex attributes.
[[nodiscard]] std::string mesh_ply_bytes(const TriangleMesh& mesh, const SampleSet* samples,
                                         PlyEncoding encoding);
/// OBJ and OFF with shortest round-trip double coordinates.
[[nodiscard]] std::string mesh_obj_bytes(const TriangleMesh& mesh);
[[nodiscard]] std::string mesh_off_bytes(const TriangleMesh& mesh);

}  // namespace bluenoise::detail
