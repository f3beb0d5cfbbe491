// SPDX-License-Identifier: MIT
// libFuzzer target for the mesh readers (OFF, OBJ, PLY ascii/binary, STL ascii/binary) reading
// from memory, and for repair_mesh on what they accept.
//
// The contract (mesh_io.h): malformed bytes are reported as bluenoise::Error(InvalidInput) whose
// message names the file; an accepted mesh has finite coordinates and indices in range (which
// is repair_mesh's precondition). The readers never reserve memory from an unchecked header
// count, so an allocation over libFuzzer's -malloc_limit_mb is a finding too. A message saying
// "cannot be parsed" means a reader let a std::exception reach the safety net in
// parse_guarded() instead of reporting where the file is wrong: also a finding.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <exception>
#include <optional>
#include <string>
#include <string_view>
#include <typeinfo>

#include "bluenoise/errors.h"
#include "bluenoise/mesh_io.h"
#include "bluenoise/mesh_repair.h"
#include "fuzz_check.h"

namespace bluenoise {
namespace {

using fuzz::finding;
using fuzz::require;

/// Runs `call`; returns true when it returned, false when it threw an acceptable
/// Error(InvalidInput) naming `name`. Every other outcome is a finding.
template <typename Call>
bool returns_or_rejects(std::string_view what, const std::string& name, Call&& call) {
  try {
    call();
    return true;
  } catch (const Error& e) {
    const std::string_view message = e.what();
    require(e.code() == ErrorCode::InvalidInput,
            std::string(what) + ": Error code " + std::to_string(e.exit_code()) + ": " + e.what());
    require(message.starts_with("'" + name + "': ") && message.size() > name.size() + 4,
            std::string(what) + ": message does not name the file: " + e.what());
    require(message.find("': cannot be parsed") == std::string_view::npos &&
                message.find("out of memory while reading") == std::string_view::npos,
            std::string(what) + ": a reader let an exception through: " + e.what());
    require(fuzz::valid_utf8(message), std::string(what) + ": message is not valid UTF-8");
    return false;
  } catch (const std::exception& e) {
    finding(std::string(what) + " threw " + typeid(e).name() + " instead of Error: " + e.what());
  } catch (...) {
    finding(std::string(what) + " threw a non-std exception");
  }
}

void check_indexed_mesh(const TriangleMesh& mesh, std::string_view what) {
  for (const Vec3& p : mesh.positions)
    require(std::isfinite(p.x()) && std::isfinite(p.y()) && std::isfinite(p.z()),
            std::string(what) + ": non-finite coordinate");
  for (const Triangle& t : mesh.triangles)
    for (const Index v : t)
      require(v < mesh.positions.size(), std::string(what) + ": vertex index out of range");
}

void check_loaded(const LoadedMesh& loaded, std::size_t bytes) {
  check_indexed_mesh(loaded.mesh, "read_mesh_from_memory");
  require(loaded.triangulated_polygons <= loaded.polygons,
          "read_mesh_from_memory: more triangulated polygons than polygons");
  require(loaded.mesh.triangles.size() >= loaded.polygons,
          "read_mesh_from_memory: fewer triangles than polygons");
  require(loaded.file_bytes == bytes, "read_mesh_from_memory: file_bytes is not the input size");
}

void check_repaired(const LoadedMesh& loaded, const RepairResult& repaired) {
  const RepairReport& r = repaired.report;
  check_indexed_mesh(repaired.mesh, "repair_mesh");
  require(!repaired.mesh.triangles.empty(), "repair_mesh returned nothing to sample");
  require(r.input_vertices == loaded.mesh.positions.size() &&
              r.input_triangles == loaded.mesh.triangles.size(),
          "repair_mesh: the report's input counts differ from the input");
  require(r.output_vertices == repaired.mesh.positions.size() &&
              r.output_triangles == repaired.mesh.triangles.size(),
          "repair_mesh: the report's output counts differ from the output");
  for (const Triangle& t : repaired.mesh.triangles)
    require(t[0] != t[1] && t[1] != t[2] && t[0] != t[2],
            "repair_mesh: a degenerate triangle survived");
}

/// Returns whether the reader accepted the bytes.
bool fuzz_one_name(const std::string& bytes, const std::string& name) {
  std::optional<LoadedMesh> loaded;
  if (!returns_or_rejects("read_mesh_from_memory", name,
                          [&] { loaded = read_mesh_from_memory(bytes, name); }))
    return false;
  check_loaded(*loaded, bytes.size());
  RepairResult repaired;
  if (returns_or_rejects("repair_mesh", name, [&] { repaired = repair_mesh(loaded->mesh, name); }))
    check_repaired(*loaded, repaired);
  return true;
}

}  // namespace
}  // namespace bluenoise

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string bytes(reinterpret_cast<const char*>(data), size);
  // Content sniffing first; then an extension, which decides only when sniffing does not
  // (e.g. an OFF file without its keyword, a binary STL whose size is off). The size picks it so
  // that the committed corpus stays plain mesh files.
  static const char* const kExtensions[] = {".off", ".obj", ".ply", ".stl"};
  const bool sniffed = bluenoise::fuzz_one_name(bytes, "fuzz");
  const bool named = bluenoise::fuzz_one_name(bytes, std::string("fuzz") + kExtensions[size % 4]);
  bluenoise::fuzz::note(sniffed || named);
  return 0;
}
