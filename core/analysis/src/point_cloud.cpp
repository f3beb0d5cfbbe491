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

PointCloud parse_point_cloud(const std::string& bytes, const std::string& name) {
  const std::string_view text(bytes);
  detail::PlyHeaderError error;
  auto invalid = [&](const std::string& why) -> Error {
    const std::string where = error.line > 0 ? "line " + std::to_string(error.line) + ": " : "";
    return Error(ErrorCode::InvalidInput, name + ": invalid PLY point set: " + where + why);
  };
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
  const std::size_t pos = header.body_offset;
  const PlyFormat format = header.format;
  const std::vector<PlyElement>& elements = header.elements;

  PlyBody body(text.substr(pos), format, name);
  const std::size_t body_bytes = text.size() - pos;
  for (const PlyElement& e : elements) {
    std::size_t min_bytes = 0;  // per element: guards the reserve below against absurd counts
    for (const PlyProperty& p : e.properties)
      min_bytes += format == PlyFormat::Ascii
                       ? 2
                       : detail::ply_scalar_bytes(p.is_list ? p.count_type : p.type);
    if (min_bytes > 0 && e.count > body_bytes / min_bytes)
      body.fail("element " + detail::show(e.name) + " has more entries than the file can hold");
    if (e.name != "vertex") {
      for (std::size_t i = 0; i < e.count; ++i)
        for (const PlyProperty& p : e.properties) {
          const double n = p.is_list ? body.read(p.count_type) : 1.0;
          if (!(n >= 0.0)) body.fail("negative list length");
          for (std::size_t k = 0; k < static_cast<std::size_t>(n); ++k) body.read(p.type);
        }
      continue;
    }
    int ix = -1, iy = -1, iz = -1, iclass = -1, iradius = -1;
    for (std::size_t k = 0; k < e.properties.size(); ++k) {
      const auto& p = e.properties[k];
      if (p.is_list) continue;
      const int kk = static_cast<int>(k);
      if (p.name == "x") ix = kk;
      if (p.name == "y") iy = kk;
      if (p.name == "z") iz = kk;
      if (p.name == "class") iclass = kk;
      if (p.name == "radius") iradius = kk;
    }
    if (ix < 0 || iy < 0 || iz < 0) body.fail("the vertex element has no x, y, z");
    PointCloud cloud;
    cloud.positions.reserve(e.count);
    if (iclass >= 0) cloud.classes.emplace().reserve(e.count);
    if (iradius >= 0) cloud.radii.emplace().reserve(e.count);
    std::vector<double> values(e.properties.size(), 0.0);
    for (std::size_t i = 0; i < e.count; ++i) {
      for (std::size_t k = 0; k < e.properties.size(); ++k) {
        const PlyProperty& p = e.properties[k];
        if (!p.is_list) {
          values[k] = body.read(p.type);
          continue;
        }
        const double n = body.read(p.count_type);
        if (!(n >= 0.0)) body.fail("negative list length");
        for (std::size_t j = 0; j < static_cast<std::size_t>(n); ++j) body.read(p.type);
      }
      const Vec3 x(values[ix], values[iy], values[iz]);
      if (!x.allFinite()) body.fail("vertex " + std::to_string(i) + " is not finite");
      cloud.positions.push_back(x);
      if (iclass >= 0) {
        const double c = values[iclass];
        if (c != 0.0 && c != 1.0 && c != 2.0)
          body.fail("vertex " + std::to_string(i) + " has class " + std::to_string(c) +
                    " (0 corner, 1 sharp, 2 smooth)");
        cloud.classes->push_back(static_cast<VertexClass>(static_cast<int>(c)));
      }
      if (iradius >= 0) cloud.radii->push_back(values[iradius]);
    }
    return cloud;
  }
  throw invalid("no vertex element");
}

}  // namespace

PointCloud read_point_cloud_ply(const std::filesystem::path& path) {
  return parse_point_cloud(read_file_bytes(path), path.string());
}

std::vector<Vec3> read_points_ply(const std::filesystem::path& path) {
  return read_point_cloud_ply(path).positions;
}

}  // namespace bluenoise
