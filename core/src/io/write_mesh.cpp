// SPDX-License-Identifier: MIT
// write_mesh(): the output format by extension, and what the writers share.
#include <array>
#include <charconv>
#include <optional>
#include <string>

#include "bluenoise/errors.h"
#include "bluenoise/mesh_io.h"
#include "file_bytes.h"
#include "readers.h"
#include "writers.h"

namespace bluenoise {

namespace detail {

/// Shortest text that round-trips a double.
void append_double_text(std::string& out, double v) {
  std::array<char, 32> buf{};
  const auto r = std::to_chars(buf.data(), buf.data() + buf.size(), v);
  out.append(buf.data(), r.ptr);
}

void check_samples(const SampleSet& s) {
  const std::size_t n = s.positions.size();
  if (s.normals.size() != n || s.classes.size() != n || s.radii.size() != n)
    throw Error(ErrorCode::Internal, "sample set arrays have different lengths");
}

}  // namespace detail

using detail::check_samples;
using detail::lower_extension;
using detail::mesh_obj_bytes;
using detail::mesh_off_bytes;
using detail::mesh_ply_bytes;
using detail::write_whole_file;

std::string mesh_file_bytes(const std::filesystem::path& path, const TriangleMesh& mesh,
                            const SampleSet* samples, PlyEncoding encoding) {
  if (samples != nullptr) {
    check_samples(*samples);
    if (samples->size() != mesh.positions.size())
      throw Error(ErrorCode::Internal, "write_mesh: the sample set and the mesh differ in size");
  }
  const std::optional<MeshFormat> format = output_mesh_format(path);
  if (format == MeshFormat::Ply) return mesh_ply_bytes(mesh, samples, encoding);
  if (format == MeshFormat::Obj) return mesh_obj_bytes(mesh);
  if (format == MeshFormat::Off) return mesh_off_bytes(mesh);
  throw Error(ErrorCode::CannotCreateOutput,
              "cannot write '" + path.string() + "': unsupported mesh extension '" +
                  lower_extension(path.string()) + "' (use .ply, .obj or .off)");
}

std::optional<MeshFormat> output_mesh_format(const std::filesystem::path& path) {
  const std::string ext = lower_extension(path.string());
  if (ext == ".ply") return MeshFormat::Ply;
  if (ext == ".obj") return MeshFormat::Obj;
  if (ext == ".off") return MeshFormat::Off;
  return std::nullopt;
}

void write_mesh(const std::filesystem::path& path, const TriangleMesh& mesh,
                const SampleSet* samples, PlyEncoding encoding) {
  write_whole_file(path, mesh_file_bytes(path, mesh, samples, encoding));
}

}  // namespace bluenoise
