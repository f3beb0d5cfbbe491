// SPDX-License-Identifier: MIT
// Mesh and sample readers/writers. Own parsers for OFF, OBJ, PLY (ASCII and binary) and STL
// (ASCII and binary): no shared reader objects, so calls are thread-safe.
#pragma once

#include <cstddef>
#include <filesystem>
#include <optional>
#include <string>

#include "bluenoise/mesh.h"

namespace bluenoise {

enum class MeshFormat { Off, Obj, Ply, Stl };

/// A mesh as read: polygons already fan-triangulated, nothing repaired yet.
struct LoadedMesh {
  TriangleMesh mesh;
  MeshFormat format = MeshFormat::Off;
  std::size_t polygons = 0;               ///< faces in the file
  std::size_t triangulated_polygons = 0;  ///< faces with more than three corners
  std::size_t file_bytes = 0;
};

/// Reads a mesh; the format is chosen by content (magic/header), falling back to the extension.
/// Throws Error(InputMissing) when the file cannot be opened, Error(InvalidInput) when it is
/// malformed, has out-of-range indices or non-finite coordinates (the message names the file,
/// the line or element, and the reason), Error(Io) on read errors. Thread-safe.
[[nodiscard]] LoadedMesh read_mesh(const std::filesystem::path& path);

/// Same, from bytes in memory; `name` is used in messages and for the extension fallback.
[[nodiscard]] LoadedMesh read_mesh_from_memory(const std::string& bytes, const std::string& name);

enum class PlyEncoding { BinaryLittleEndian, Ascii };

/// Writes samples as PLY: one `vertex` element with float x,y,z,nx,ny,nz, uchar class,
/// float radius (README "Command line"). Throws Error(CannotCreateOutput) / Error(Io).
void write_samples_ply(const std::filesystem::path& path, const SampleSet& samples,
                       PlyEncoding encoding = PlyEncoding::BinaryLittleEndian);
/// The same bytes as write_samples_ply, into a string (used for hashing and tests).
[[nodiscard]] std::string samples_ply_bytes(const SampleSet& samples, PlyEncoding encoding);

/// Writes a triangle mesh as PLY, OBJ or OFF chosen by the extension. When `samples` is given
/// (same vertex count as the mesh), PLY output carries its normals, class and radius per vertex.
void write_mesh(const std::filesystem::path& path, const TriangleMesh& mesh,
                const SampleSet* samples = nullptr,
                PlyEncoding encoding = PlyEncoding::BinaryLittleEndian);
/// The format write_mesh() writes to `path`: by its extension (.ply, .obj, .off, any case);
/// nullopt for another extension.
[[nodiscard]] std::optional<MeshFormat> output_mesh_format(const std::filesystem::path& path);
/// The bytes write_mesh() would write to `path` (the format is chosen by its extension).
/// Throws Error(CannotCreateOutput) for an extension that is not .ply, .obj or .off.
[[nodiscard]] std::string mesh_file_bytes(const std::filesystem::path& path,
                                          const TriangleMesh& mesh,
                                          const SampleSet* samples = nullptr,
                                          PlyEncoding encoding = PlyEncoding::BinaryLittleEndian);

}  // namespace bluenoise
