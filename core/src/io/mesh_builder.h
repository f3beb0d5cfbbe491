// SPDX-License-Identifier: MIT
// Internal: what the four mesh readers share: number parsing, error locations and the mesh
// being built (polygons fan-triangulated).
#pragma once

#include <cstddef>
#include <cstdint>
#include <limits>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "bluenoise/mesh_io.h"

namespace bluenoise::detail {

constexpr std::uint64_t kMaxVertices = std::numeric_limits<Index>::max();

/// Throws Error(InvalidInput) "'name': where: why" (no "where: " when `where` is empty).
[[noreturn]] void fail(const std::string& name, const std::string& where, const std::string& why);

[[nodiscard]] char ascii_lower(char c);

/// ASCII case-insensitive comparison (independent of the C locale).
[[nodiscard]] bool iequals(std::string_view a, std::string_view b);

enum class Parsed { Ok, Invalid, OutOfRange };

/// The whole token as a number (a leading '+' is accepted).
Parsed parse_double(std::string_view token, double& out);
Parsed parse_int(std::string_view token, std::int64_t& out);

[[nodiscard]] std::string at_line(std::size_t line);

/// Where a problem is, turned into text only when there is an error.
struct Where {
  std::size_t line = 0;        ///< 0: not known
  const char* item = nullptr;  ///< "vertex", "face", ...
  std::size_t index = 0;

  [[nodiscard]] std::string str() const;
};

/// Common state of the readers: the name for messages and the mesh being built.
class MeshBuilder {
 public:
  MeshBuilder(std::string name, MeshFormat format, std::size_t bytes) : name_(std::move(name)) {
    out_.format = format;
    out_.file_bytes = bytes;
  }

  [[noreturn]] void fail(const std::string& where, const std::string& why) const {
    detail::fail(name_, where, why);
  }
  [[noreturn]] void fail(const Where& where, const std::string& why) const {
    detail::fail(name_, where.str(), why);
  }

  /// Parses one coordinate token, rejecting garbage and non-finite values.
  double coordinate(std::string_view token, const Where& where) const;

  void check_finite(double value, const Where& where) const;

  void add_vertex(double x, double y, double z) { out_.mesh.positions.emplace_back(x, y, z); }

  /// Adds a polygon, fan-triangulated. Indices must already be checked.
  void add_polygon(const std::vector<Index>& corners);

  void reserve(std::size_t vertices, std::size_t triangles) {
    out_.mesh.positions.reserve(vertices);
    out_.mesh.triangles.reserve(triangles);
  }

  [[nodiscard]] std::size_t vertex_count() const { return out_.mesh.positions.size(); }
  [[nodiscard]] const std::string& name() const { return name_; }
  LoadedMesh take() { return std::move(out_); }

 private:
  std::string name_;
  LoadedMesh out_;
};

}  // namespace bluenoise::detail
