// SPDX-License-Identifier: MIT
#include "mesh_builder.h"

#include <charconv>
#include <cmath>
#include <system_error>

#include "bluenoise/errors.h"
#include "ply_format.h"

namespace bluenoise::detail {

void fail(const std::string& name, const std::string& where, const std::string& why) {
  throw Error(ErrorCode::InvalidInput,
              "'" + name + "': " + (where.empty() ? "" : where + ": ") + why);
}

char ascii_lower(char c) { return (c >= 'A' && c <= 'Z') ? static_cast<char>(c - 'A' + 'a') : c; }

/// ASCII case-insensitive comparison (independent of the C locale).
bool iequals(std::string_view a, std::string_view b) {
  if (a.size() != b.size()) return false;
  for (std::size_t i = 0; i < a.size(); ++i)
    if (ascii_lower(a[i]) != ascii_lower(b[i])) return false;
  return true;
}

Parsed parse_double(std::string_view token, double& out) {
  const char* first = token.data();
  const char* last = first + token.size();
  if (first != last && *first == '+') ++first;
  const auto [ptr, ec] = std::from_chars(first, last, out, std::chars_format::general);
  if (ec == std::errc::result_out_of_range) return Parsed::OutOfRange;
  if (ec != std::errc() || ptr != last || first == last) return Parsed::Invalid;
  return Parsed::Ok;
}

Parsed parse_int(std::string_view token, std::int64_t& out) {
  const char* first = token.data();
  const char* last = first + token.size();
  if (first != last && *first == '+') ++first;
  const auto [ptr, ec] = std::from_chars(first, last, out);
  if (ec == std::errc::result_out_of_range) return Parsed::OutOfRange;
  if (ec != std::errc() || ptr != last || first == last) return Parsed::Invalid;
  return Parsed::Ok;
}

std::string at_line(std::size_t line) { return "line " + std::to_string(line); }

std::string Where::str() const {
  std::string s = line > 0 ? at_line(line) : std::string();
  if (item != nullptr) {
    const std::string what = std::string(item) + " " + std::to_string(index);
    s = s.empty() ? what : s + " (" + what + ")";
  }
  return s;
}

double MeshBuilder::coordinate(std::string_view token, const Where& where) const {
  double value = 0.0;
  switch (parse_double(token, value)) {
    case Parsed::Ok:
      break;
    case Parsed::OutOfRange:
      fail(where, "coordinate " + show(token) + " is out of range");
    case Parsed::Invalid:
      if (token.empty()) fail(where, "expected a coordinate, found the end of the line");
      fail(where, "expected a coordinate, found " + show(token));
  }
  check_finite(value, where);
  return value;
}

void MeshBuilder::check_finite(double value, const Where& where) const {
  if (!std::isfinite(value)) fail(where, "non-finite coordinate (NaN or infinity)");
}

void MeshBuilder::add_polygon(const std::vector<Index>& corners) {
  ++out_.polygons;
  if (corners.size() > 3) ++out_.triangulated_polygons;
  for (std::size_t k = 1; k + 1 < corners.size(); ++k)
    out_.mesh.triangles.push_back({corners[0], corners[k], corners[k + 1]});
}

}  // namespace bluenoise::detail
