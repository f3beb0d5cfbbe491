// SPDX-License-Identifier: MIT
// The point-set reader of the analysis (read_point_cloud_ply): PLY vertex elements in either
// encoding, through core's PLY header parser and scalar readers.
#include <cstddef>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "bluenoise/analysis.h"
#include "bluenoise/errors.h"
#include "io/ply_format.h"

namespace bluenoise {
namespace {

using detail::PlyElement;
using detail::PlyFormat;
using detail::PlyProperty;
using detail::PlyScalar;

/// Reads scalars one at a time from the body of a PLY file, in either encoding.
class PlyBody {
 public:
  PlyBody(std::string_view data, PlyFormat format, const std::string& name)
      : format_(format),
        ascii_(data, 1),
        binary_(data, format == PlyFormat::BinaryBig),
        name_(name) {}

  double read(PlyScalar t) {
    double v = 0.0;
    if (format_ == PlyFormat::Ascii) {
      std::string_view bad;
      if (!ascii_.read(v, bad)) fail("the data ends early");
      if (!bad.empty()) fail("expected a number, found " + detail::show(bad));
    } else if (!binary_.read(t, v)) {
      fail("the data ends early");
    }
    return v;
  }

  [[noreturn]] void fail(const std::string& why) const {
    throw Error(ErrorCode::InvalidInput, name_ + ": invalid PLY point set: " + why);
  }

 private:
  PlyFormat format_;
  detail::PlyAsciiReader ascii_;
  detail::PlyBinaryReader binary_;
  const std::string& name_;
};

std::string read_file_bytes(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw Error(ErrorCode::InputMissing, path.string() + ": cannot open the point set");
  std::ostringstream bytes;
  bytes << in.rdbuf();
  if (in.bad()) throw Error(ErrorCode::Io, path.string() + ": read error");
  return std::move(bytes).str();
}

/// An invalid point set's error, naming the header line `error` points to (if any).
Error invalid_point_set(const std::string& name, const detail::PlyHeaderError& error,
                        const std::string& why) {
  const std::string where = error.line > 0 ? "line " + std::to_string(error.line) + ": " : "";
  return Error(ErrorCode::InvalidInput, name + ": invalid PLY point set: " + where + why);
}

/// The PLY header of `text`; throws what is wrong with a bad one (`error` says where).
detail::PlyHeader point_set_header(std::string_view text, const std::string& name,
                                   detail::PlyHeaderError& error) {
  auto invalid = [&](const std::string& why) { return invalid_point_set(name, error, why); };
  detail::PlyHeaderRules rules;
  rules.lf_lines = true;
  rules.exact_magic = true;
  rules.count_prefix = true;
  rules.list_needs_name = false;
  detail::PlyHeader header;
  if (!detail::parse_ply_header(text, rules, header, error)) {
    using detail::PlyHeaderIssue;
    switch (error.issue) {
      case PlyHeaderIssue::NoMagic:
        throw invalid("no 'ply' magic on the first line");
      case PlyHeaderIssue::NoEndHeader:
        throw invalid("no end_header");
      case PlyHeaderIssue::NoFormat:
        throw invalid("no format line");
      case PlyHeaderIssue::UnknownFormat:
        throw invalid("unknown format " + detail::show(error.token));
      case PlyHeaderIssue::BadElement:
      case PlyHeaderIssue::NegativeCount:
        throw invalid("a bad element line");
      case PlyHeaderIssue::PropertyBeforeElement:
        throw invalid("property before any element");
      case PlyHeaderIssue::BadListType:
      case PlyHeaderIssue::ListCountNotInteger:
        throw invalid("a bad list property");
      case PlyHeaderIssue::UnknownPropertyType:
      case PlyHeaderIssue::PropertyWithoutName:
        throw invalid("a bad property line");
      case PlyHeaderIssue::UnknownKeyword:
        throw invalid("an unknown header line");
    }
    throw invalid("bad header");
  }
  return header;
}

/// Fails when element `e` has more entries than the body's bytes could hold (guards the
/// reserves against absurd counts).
void check_element_count(const PlyBody& body, const PlyElement& e, PlyFormat format,
                         std::size_t body_bytes) {
  std::size_t min_bytes = 0;  // per element
  for (const PlyProperty& p : e.properties)
    min_bytes += format == PlyFormat::Ascii
                     ? 2
                     : detail::ply_scalar_bytes(p.is_list ? p.count_type : p.type);
  if (min_bytes > 0 && e.count > body_bytes / min_bytes)
    body.fail("element " + detail::show(e.name) + " has more entries than the file can hold");
}

/// Reads past the entries of a list property.
void skip_list(PlyBody& body, const PlyProperty& p) {
  const double n = body.read(p.count_type);
  if (!(n >= 0.0)) body.fail("negative list length");
  for (std::size_t k = 0; k < static_cast<std::size_t>(n); ++k) body.read(p.type);
}

/// Reads past an element that is not the vertices.
void skip_element(PlyBody& body, const PlyElement& e) {
  for (std::size_t i = 0; i < e.count; ++i)
    for (const PlyProperty& p : e.properties) {
      if (p.is_list)
        skip_list(body, p);
      else
        body.read(p.type);
    }
}

/// Where the vertex element's scalar properties the point set uses are (-1: absent).
struct VertexColumns {
  int x = -1, y = -1, z = -1, cls = -1, radius = -1;
};

/// The columns of x, y, z (which must be there), class and radius.
VertexColumns vertex_columns(const PlyBody& body, const PlyElement& e) {
  VertexColumns c;
  for (std::size_t k = 0; k < e.properties.size(); ++k) {
    const auto& p = e.properties[k];
    if (p.is_list) continue;
    const int kk = static_cast<int>(k);
    if (p.name == "x") c.x = kk;
    if (p.name == "y") c.y = kk;
    if (p.name == "z") c.z = kk;
    if (p.name == "class") c.cls = kk;
    if (p.name == "radius") c.radius = kk;
  }
  if (c.x < 0 || c.y < 0 || c.z < 0) body.fail("the vertex element has no x, y, z");
  return c;
}

/// The vertex element's points, with their classes and radii when it has them.
PointCloud read_vertices(PlyBody& body, const PlyElement& e) {
  const VertexColumns c = vertex_columns(body, e);
  PointCloud cloud;
  cloud.positions.reserve(e.count);
  if (c.cls >= 0) cloud.classes.emplace().reserve(e.count);
  if (c.radius >= 0) cloud.radii.emplace().reserve(e.count);
  std::vector<double> values(e.properties.size(), 0.0);
  for (std::size_t i = 0; i < e.count; ++i) {
    for (std::size_t k = 0; k < e.properties.size(); ++k) {
      const PlyProperty& p = e.properties[k];
      if (p.is_list)
        skip_list(body, p);
      else
        values[k] = body.read(p.type);
    }
    const Vec3 x(values[c.x], values[c.y], values[c.z]);
    if (!x.allFinite()) body.fail("vertex " + std::to_string(i) + " is not finite");
    cloud.positions.push_back(x);
    if (c.cls >= 0) {
      const double v = values[c.cls];
      if (v != 0.0 && v != 1.0 && v != 2.0)
        body.fail("vertex " + std::to_string(i) + " has class " + std::to_string(v) +
                  " (0 corner, 1 sharp, 2 smooth)");
      cloud.classes->push_back(static_cast<VertexClass>(static_cast<int>(v)));
    }
    if (c.radius >= 0) cloud.radii->push_back(values[c.radius]);
  }
  return cloud;
}

PointCloud parse_point_cloud(const std::string& bytes, const std::string& name) {
  const std::string_view text(bytes);
  detail::PlyHeaderError error;
  const detail::PlyHeader header = point_set_header(text, name, error);
  const std::size_t pos = header.body_offset;
  PlyBody body(text.substr(pos), header.format, name);
  const std::size_t body_bytes = text.size() - pos;
  for (const PlyElement& e : header.elements) {
    check_element_count(body, e, header.format, body_bytes);
    if (e.name == "vertex") return read_vertices(body, e);
    skip_element(body, e);
  }
  throw invalid_point_set(name, error, "no vertex element");
}

}  // namespace

PointCloud read_point_cloud_ply(const std::filesystem::path& path) {
  return parse_point_cloud(read_file_bytes(path), path.string());
}

std::vector<Vec3> read_points_ply(const std::filesystem::path& path) {
  return read_point_cloud_ply(path).positions;
}

}  // namespace bluenoise
