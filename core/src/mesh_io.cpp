// SPDX-License-Identifier: MIT
// Own readers for OFF, OBJ, PLY and STL, and the PLY/OBJ/OFF writers.
// Every reader works on the whole file held in memory, parses numbers with std::from_chars and
// never reserves memory from an unchecked header count.
#include "bluenoise/mesh_io.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <bit>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <new>
#include <optional>
#include <stdexcept>
#include <string_view>
#include <system_error>
#include <unordered_map>
#include <utility>
#include <vector>

#include "bluenoise/errors.h"
#include "ply_format.h"

namespace bluenoise {

namespace {

using detail::is_space_or_eol;
using detail::LineScanner;
using detail::show;
using detail::take_token;

constexpr std::uint64_t kMaxVertices = std::numeric_limits<Index>::max();

std::string errno_text(int e) { return std::generic_category().message(e); }

[[noreturn]] void fail(const std::string& name, const std::string& where, const std::string& why) {
  throw Error(ErrorCode::InvalidInput,
              "'" + name + "': " + (where.empty() ? "" : where + ": ") + why);
}

bool is_space(char c) { return c == ' ' || c == '\t' || c == '\v' || c == '\f'; }

char ascii_lower(char c) { return (c >= 'A' && c <= 'Z') ? static_cast<char>(c - 'A' + 'a') : c; }

/// ASCII case-insensitive comparison (independent of the C locale).
bool iequals(std::string_view a, std::string_view b) {
  if (a.size() != b.size()) return false;
  for (std::size_t i = 0; i < a.size(); ++i)
    if (ascii_lower(a[i]) != ascii_lower(b[i])) return false;
  return true;
}

enum class Parsed { Ok, Invalid, OutOfRange };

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

/// Whitespace-separated tokens across lines, counting lines from 1.
class TokenScanner {
 public:
  TokenScanner(std::string_view text, std::size_t first_line) : text_(text), line_(first_line) {}

  bool next(std::string_view& token) {
    skip_space();
    if (pos_ >= text_.size()) return false;
    const std::size_t start = pos_;
    while (pos_ < text_.size() && !is_space_or_eol(text_[pos_])) ++pos_;
    token = text_.substr(start, pos_ - start);
    return true;
  }

  /// Skips the rest of the current line, including its line end.
  void skip_line() {
    while (pos_ < text_.size() && text_[pos_] != '\n' && text_[pos_] != '\r') ++pos_;
    if (pos_ < text_.size()) eat_eol();
  }

  [[nodiscard]] std::size_t line_number() const { return line_; }

 private:
  void eat_eol() {
    if (text_[pos_] == '\r' && pos_ + 1 < text_.size() && text_[pos_ + 1] == '\n') ++pos_;
    ++pos_;
    ++line_;
  }
  void skip_space() {
    while (pos_ < text_.size()) {
      const char c = text_[pos_];
      if (c == '\n' || c == '\r') {
        eat_eol();
      } else if (is_space(c)) {
        ++pos_;
      } else {
        break;
      }
    }
  }

  std::string_view text_;
  std::size_t pos_ = 0;
  std::size_t line_;
};

std::string at_line(std::size_t line) { return "line " + std::to_string(line); }

/// Where a problem is, turned into text only when there is an error.
struct Where {
  std::size_t line = 0;        ///< 0: not known
  const char* item = nullptr;  ///< "vertex", "face", ...
  std::size_t index = 0;

  [[nodiscard]] std::string str() const {
    std::string s = line > 0 ? at_line(line) : std::string();
    if (item != nullptr) {
      const std::string what = std::string(item) + " " + std::to_string(index);
      s = s.empty() ? what : s + " (" + what + ")";
    }
    return s;
  }
};

/// Common state of the readers: the name for messages and the mesh being built.
class MeshBuilder {
 public:
  MeshBuilder(std::string name, MeshFormat format, std::size_t bytes) : name_(std::move(name)) {
    out_.format = format;
    out_.file_bytes = bytes;
  }

  [[noreturn]] void fail(const std::string& where, const std::string& why) const {
    bluenoise::fail(name_, where, why);
  }
  [[noreturn]] void fail(const Where& where, const std::string& why) const {
    bluenoise::fail(name_, where.str(), why);
  }

  /// Parses one coordinate token, rejecting garbage and non-finite values.
  double coordinate(std::string_view token, const Where& where) const {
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

  void check_finite(double value, const Where& where) const {
    if (!std::isfinite(value)) fail(where, "non-finite coordinate (NaN or infinity)");
  }

  void add_vertex(double x, double y, double z) { out_.mesh.positions.emplace_back(x, y, z); }

  /// Adds a polygon, fan-triangulated. Indices must already be checked.
  void add_polygon(const std::vector<Index>& corners) {
    ++out_.polygons;
    if (corners.size() > 3) ++out_.triangulated_polygons;
    for (std::size_t k = 1; k + 1 < corners.size(); ++k)
      out_.mesh.triangles.push_back({corners[0], corners[k], corners[k + 1]});
  }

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

// ---------------------------------------------------------------------------------------------
// OFF

class OffReader {
 public:
  OffReader(std::string_view text, const std::string& name)
      : lines_(text), b_(name, MeshFormat::Off, text.size()) {}

  LoadedMesh read() {
    std::string_view line;
    if (!lines_.next_content(line)) b_.fail("", "the file is empty (no OFF header)");
    std::string_view rest = line;
    std::string_view keyword = take_token(rest);
    if (keyword.size() >= 3 && keyword.substr(keyword.size() - 3) == "OFF") {
      check_keyword(keyword);
      if (std::string_view probe = rest; iequals(take_token(probe), "BINARY"))
        b_.fail(at_line(lines_.line_number()), "binary OFF is not supported");
      if (std::string_view probe = rest; take_token(probe).empty()) {
        if (!lines_.next_content(rest)) b_.fail("", "unexpected end of file: no vertex counts");
      }
    } else {
      rest = line;  // no keyword: the first line holds the counts
    }
    read_counts(rest);
    read_vertices();
    read_faces();
    return b_.take();
  }

 private:
  void check_keyword(std::string_view keyword) {
    std::string_view prefix = keyword.substr(0, keyword.size() - 3);
    if (prefix.starts_with("ST")) prefix.remove_prefix(2);
    if (prefix.starts_with("C")) prefix.remove_prefix(1);
    if (prefix.starts_with("N")) prefix.remove_prefix(1);
    if (prefix.starts_with("4") || prefix.starts_with("n"))
      b_.fail(at_line(lines_.line_number()), "only 3-D OFF files are supported");
    if (!prefix.empty())
      b_.fail(at_line(lines_.line_number()), "unknown OFF header " + show(keyword));
  }

  void read_counts(std::string_view rest) {
    const std::string where = at_line(lines_.line_number());
    std::array<std::int64_t, 3> counts{0, 0, 0};
    int found = 0;
    for (std::string_view tok = take_token(rest); !tok.empty(); tok = take_token(rest)) {
      if (found == 3) b_.fail(where, "expected 'vertices faces [edges]', found extra " + show(tok));
      if (parse_int(tok, counts[found]) != Parsed::Ok)
        b_.fail(where, "expected a vertex/face count, found " + show(tok));
      if (counts[found] < 0) b_.fail(where, "negative count " + show(tok));
      ++found;
    }
    if (found < 2) b_.fail(where, "expected 'vertices faces [edges]' counts");
    const auto nv = static_cast<std::uint64_t>(counts[0]);
    const auto nf = static_cast<std::uint64_t>(counts[1]);
    // Every vertex and face takes at least one token and a separator. (Valid ones take 6 and 8
    // bytes; the looser bound leaves the precise complaint to the line at fault.)
    const std::uint64_t room = lines_.remaining() + 1;
    if (nv > room || nf > room || 2 * (nv + nf) > room)
      b_.fail(where, "the header declares " + std::to_string(nv) + " vertices and " +
                         std::to_string(nf) + " faces, more than the remaining " +
                         std::to_string(lines_.remaining()) + " bytes can hold");
    if (nv > kMaxVertices) b_.fail(where, "too many vertices");
    nv_ = static_cast<std::size_t>(nv);
    nf_ = static_cast<std::size_t>(nf);
    b_.reserve(std::min<std::size_t>(nv_, room / 6), std::min<std::size_t>(nf_, room / 8));
  }

  void read_vertices() {
    std::string_view line;
    for (std::size_t i = 0; i < nv_; ++i) {
      if (!lines_.next_content(line))
        b_.fail("", "unexpected end of file after " + std::to_string(i) + " of " +
                        std::to_string(nv_) + " vertices");
      const Where where{lines_.line_number(), "vertex", i};
      const double x = b_.coordinate(take_token(line), where);
      const double y = b_.coordinate(take_token(line), where);
      const double z = b_.coordinate(take_token(line), where);
      b_.add_vertex(x, y, z);  // normals, colours, texture coordinates: ignored
    }
  }

  void read_faces() {
    std::string_view line;
    std::vector<Index> corners;
    for (std::size_t f = 0; f < nf_; ++f) {
      if (!lines_.next_content(line))
        b_.fail("", "unexpected end of file after " + std::to_string(f) + " of " +
                        std::to_string(nf_) + " faces");
      const Where where{lines_.line_number(), "face", f};
      std::int64_t n = 0;
      const std::string_view count = take_token(line);
      if (parse_int(count, n) != Parsed::Ok)
        b_.fail(where, "expected a corner count, found " + show(count));
      if (n < 3) b_.fail(where, "a face needs at least 3 vertices, found " + std::to_string(n));
      corners.clear();
      for (std::int64_t k = 0; k < n; ++k) {
        const std::string_view tok = take_token(line);
        std::int64_t index = 0;
        if (tok.empty())
          b_.fail(where,
                  "expected " + std::to_string(n) + " vertex indices, found " + std::to_string(k));
        if (parse_int(tok, index) != Parsed::Ok)
          b_.fail(where, "expected a vertex index, found " + show(tok));
        if (index < 0 || static_cast<std::uint64_t>(index) >= nv_)
          b_.fail(where, "vertex index " + std::to_string(index) + " out of range [0, " +
                             std::to_string(nv_) + ")");
        corners.push_back(static_cast<Index>(index));
      }
      b_.add_polygon(corners);  // trailing colour values: ignored
    }
  }

  LineScanner lines_;
  MeshBuilder b_;
  std::size_t nv_ = 0;
  std::size_t nf_ = 0;
};

// ---------------------------------------------------------------------------------------------
// OBJ

class ObjReader {
 public:
  ObjReader(std::string_view text, const std::string& name)
      : lines_(text), b_(name, MeshFormat::Obj, text.size()) {}

  LoadedMesh read() {
    std::string_view line;
    std::vector<Index> corners;
    bool any_record = false;
    while (lines_.next(line)) {
      if (line.find('\0') != std::string_view::npos)
        b_.fail(at_line(lines_.line_number()), "binary data (NUL byte) in a text file");
      std::string_view rest = line;
      const std::string_view kind = take_token(rest);
      if (kind == "v") {
        any_record = true;
        const Where where{lines_.line_number()};
        const double x = b_.coordinate(take_token(rest), where);
        const double y = b_.coordinate(take_token(rest), where);
        const double z = b_.coordinate(take_token(rest), where);
        if (b_.vertex_count() >= kMaxVertices) b_.fail(where, "too many vertices");
        b_.add_vertex(x, y, z);
      } else if (kind == "f") {
        read_face(rest, corners);
      } else if (kind == "vn" || kind == "vt" || kind == "o" || kind == "g") {
        any_record = true;
      }  // s, usemtl, mtllib, l, p, comments, ...: ignored
    }
    if (!any_record) b_.fail("", "no OBJ vertex records ('v'): not an OBJ mesh");
    // Positive indices may refer to vertices defined later in the file: check them at the end.
    for (const auto& [line_number, index] : forward_)
      if (index >= b_.vertex_count())
        b_.fail(at_line(line_number), "vertex index " + std::to_string(index + 1) +
                                          " out of range [1, " + std::to_string(b_.vertex_count()) +
                                          "]");
    return b_.take();
  }

 private:
  void read_face(std::string_view rest, std::vector<Index>& corners) {
    const std::size_t line_number = lines_.line_number();
    corners.clear();
    const auto nv = static_cast<std::int64_t>(b_.vertex_count());
    for (std::string_view tok = take_token(rest); !tok.empty(); tok = take_token(rest)) {
      if (tok.front() == '#') break;
      const char* first = tok.data();
      const char* last = first + tok.size();
      std::int64_t index = 0;
      const auto [ptr, ec] = std::from_chars(first, last, index);
      if (ec != std::errc() || (ptr != last && *ptr != '/'))
        b_.fail(at_line(line_number), "expected a vertex index, found " + show(tok));
      std::int64_t i = 0;
      if (index > 0) {
        i = index - 1;
        if (i >= nv) {
          if (static_cast<std::uint64_t>(i) >= kMaxVertices)
            b_.fail(at_line(line_number),
                    "vertex index " + std::to_string(index) + " out of range");
          forward_.emplace_back(line_number, static_cast<std::size_t>(i));
        }
      } else if (index < 0) {
        i = nv + index;
        if (i < 0)
          b_.fail(at_line(line_number), "relative vertex index " + std::to_string(index) +
                                            " refers before the first vertex");
      } else {
        b_.fail(at_line(line_number), "vertex index 0 is invalid (OBJ indices start at 1)");
      }
      corners.push_back(static_cast<Index>(i));
    }
    if (corners.size() < 3)
      b_.fail(at_line(line_number),
              "a face needs at least 3 vertices, found " + std::to_string(corners.size()));
    b_.add_polygon(corners);
  }

  LineScanner lines_;
  MeshBuilder b_;
  std::vector<std::pair<std::size_t, std::size_t>> forward_;  // (line, 0-based index)
};

// ---------------------------------------------------------------------------------------------
// PLY

template <typename T>
T load_bytes(const unsigned char* p, bool swap) {
  std::array<unsigned char, sizeof(T)> raw;
  std::memcpy(raw.data(), p, sizeof(T));
  if (swap) std::reverse(raw.begin(), raw.end());
  T value;
  std::memcpy(&value, raw.data(), sizeof(T));
  return value;
}

using detail::ply_scalar_bytes;
using detail::PlyElement;
using detail::PlyFormat;
using detail::PlyProperty;
using detail::PlyScalar;

/// The shared binary reader, with the interface PlyReader's body code expects.
class PlyBinarySource : public detail::PlyBinaryReader {
 public:
  using PlyBinaryReader::PlyBinaryReader;
  bool read(PlyScalar t, double& out, std::string_view& /*bad*/) {
    return PlyBinaryReader::read(t, out);
  }
  [[nodiscard]] std::string location() const { return {}; }
  [[nodiscard]] std::size_t line() const { return 0; }
  static constexpr bool kBinary = true;
};

/// The shared ASCII reader, with the interface PlyReader's body code expects.
class PlyAsciiSource : public detail::PlyAsciiReader {
 public:
  using PlyAsciiReader::PlyAsciiReader;
  bool read(PlyScalar /*t*/, double& out, std::string_view& bad) {
    return PlyAsciiReader::read(out, bad);
  }
  bool skip(std::uint64_t /*bytes*/) { return false; }
  [[nodiscard]] std::size_t remaining() const { return size(); }
  [[nodiscard]] std::string location() const { return at_line(line()) + ", "; }
  static constexpr bool kBinary = false;
};

class PlyReader {
 public:
  PlyReader(std::string_view text, const std::string& name)
      : text_(text), b_(name, MeshFormat::Ply, text.size()) {}

  LoadedMesh read() {
    const std::size_t body = read_header();
    const std::string_view data = text_.substr(body);
    if (format_ == PlyFormat::Ascii) {
      PlyAsciiSource source(data, header_lines_ + 1);
      read_body(source);
    } else {
      PlyBinarySource source(data, format_ == PlyFormat::BinaryBig);
      read_body(source);
    }
    return b_.take();
  }

 private:
  /// Parses the header; returns the offset of the body.
  std::size_t read_header() {
    detail::PlyHeader header;
    detail::PlyHeaderError error;
    if (!detail::parse_ply_header(text_, detail::PlyHeaderRules{}, header, error))
      header_error(error);
    format_ = header.format;
    elements_ = std::move(header.elements);
    header_lines_ = header.header_lines;
    return header.body_offset;
  }

  [[noreturn]] void header_error(const detail::PlyHeaderError& error) const {
    using detail::PlyHeaderIssue;
    const std::string where = "header " + at_line(error.line);
    switch (error.issue) {
      case PlyHeaderIssue::NoMagic:
        b_.fail("line 1", "not a PLY file (no 'ply' magic)");
      case PlyHeaderIssue::NoEndHeader:
        b_.fail("header", "unexpected end of file before 'end_header'");
      case PlyHeaderIssue::UnknownFormat:
        b_.fail(where, "unknown PLY format " + show(error.token));
      case PlyHeaderIssue::BadElement:
        b_.fail(where, "expected 'element <name> <count>'");
      case PlyHeaderIssue::NegativeCount:
        b_.fail(where, "negative count for element " + show(error.token));
      case PlyHeaderIssue::PropertyBeforeElement:
        b_.fail(where, "property before any element");
      case PlyHeaderIssue::BadListType:
        b_.fail(where, "bad list property type");
      case PlyHeaderIssue::ListCountNotInteger:
        b_.fail(where, "list count type must be an integer type");
      case PlyHeaderIssue::UnknownPropertyType:
        b_.fail(where, "unknown property type " + show(error.token));
      case PlyHeaderIssue::PropertyWithoutName:
        b_.fail(where, "property without a name");
      case PlyHeaderIssue::UnknownKeyword:
        b_.fail(where, "unknown header keyword " + show(error.token));
      case PlyHeaderIssue::NoFormat:
        b_.fail("header", "missing 'format' line");
    }
    b_.fail("header", "invalid PLY header");
  }

  template <typename Source>
  void read_body(Source& source) {
    const std::uint64_t room = source.remaining() + 1;
    for (const PlyElement& e : elements_) {
      // Smallest possible size of one item: guards against absurd counts before any allocation.
      std::uint64_t min_bytes = 0;
      for (const PlyProperty& p : e.properties)
        min_bytes += Source::kBinary ? ply_scalar_bytes(p.is_list ? p.count_type : p.type) : 2;
      if (min_bytes > 0 && (e.count > room || e.count * min_bytes > room))
        b_.fail("header " + at_line(e.line),
                "element " + show(e.name) + " declares " + std::to_string(e.count) +
                    " items, more than the " + std::to_string(source.remaining()) +
                    " bytes of data can hold");
      if (e.name == "vertex" && !have_vertices_) {
        if (e.count > kMaxVertices) b_.fail("header " + at_line(e.line), "too many vertices");
        vertex_count_ = static_cast<std::size_t>(e.count);
        have_vertices_ = true;
      }
    }
    bool vertices_done = false;
    bool faces_done = false;
    bool strips_done = false;
    for (const PlyElement& e : elements_) {
      if (e.name == "vertex" && !vertices_done) {
        read_vertices(source, e);
        vertices_done = true;
      } else if (e.name == "face" && !faces_done) {
        read_faces(source, e);
        faces_done = true;
      } else if (e.name == "tristrips" && !strips_done) {
        read_tristrips(source, e);
        strips_done = true;
      } else {
        skip_element(source, e);
      }
    }
  }

  [[noreturn]] void truncated(const PlyElement& e, std::uint64_t item) const {
    b_.fail(
        "element " + show(e.name) + " item " + std::to_string(item),
        "unexpected end of data (file truncated?); the header declares " + std::to_string(e.count));
  }

  template <typename Source>
  double value(Source& source, PlyScalar t, const PlyElement& e, std::uint64_t item) {
    double v = 0.0;
    std::string_view bad;
    if (!source.read(t, v, bad)) truncated(e, item);
    if (!bad.empty())
      b_.fail(source.location() + "element " + show(e.name) + " item " + std::to_string(item),
              "expected a number, found " + show(bad));
    return v;
  }

  template <typename Source>
  std::uint64_t list_count(Source& source, const PlyProperty& p, const PlyElement& e,
                           std::uint64_t item) {
    const double n = value(source, p.count_type, e, item);
    if (!(n >= 0.0) || n != std::floor(n) || n > 4294967295.0)
      b_.fail(source.location() + "element " + show(e.name) + " item " + std::to_string(item),
              "invalid list length " + std::to_string(n));
    return static_cast<std::uint64_t>(n);
  }

  template <typename Source>
  void skip_list(Source& source, const PlyProperty& p, const PlyElement& e, std::uint64_t item) {
    const std::uint64_t n = list_count(source, p, e, item);
    if constexpr (Source::kBinary) {
      if (!source.skip(n * ply_scalar_bytes(p.type))) truncated(e, item);
    } else {
      for (std::uint64_t k = 0; k < n; ++k) value(source, p.type, e, item);
    }
  }

  template <typename Source>
  void skip_element(Source& source, const PlyElement& e) {
    if (e.properties.empty()) return;
    const bool fixed = std::none_of(e.properties.begin(), e.properties.end(),
                                    [](const PlyProperty& p) { return p.is_list; });
    if constexpr (Source::kBinary) {
      if (fixed) {
        std::uint64_t size = 0;
        for (const PlyProperty& p : e.properties) size += ply_scalar_bytes(p.type);
        if (!source.skip(e.count * size)) truncated(e, source.remaining() / size);
        return;
      }
    }
    for (std::uint64_t i = 0; i < e.count; ++i)
      for (const PlyProperty& p : e.properties) {
        if (p.is_list) {
          skip_list(source, p, e, i);
        } else {
          value(source, p.type, e, i);
        }
      }
  }

  template <typename Source>
  void read_vertices(Source& source, const PlyElement& e) {
    std::array<int, 3> slot{-1, -1, -1};
    for (std::size_t k = 0; k < e.properties.size(); ++k) {
      const PlyProperty& p = e.properties[k];
      const int axis = p.name == "x" ? 0 : p.name == "y" ? 1 : p.name == "z" ? 2 : -1;
      if (axis < 0) continue;
      if (p.is_list)
        b_.fail("header " + at_line(e.line), "vertex property " + show(p.name) + " is a list");
      slot[axis] = static_cast<int>(k);
    }
    if (e.count > 0 && (slot[0] < 0 || slot[1] < 0 || slot[2] < 0))
      b_.fail("header " + at_line(e.line), "the vertex element lacks an x, y or z property");
    b_.reserve(static_cast<std::size_t>(e.count), 0);
    std::array<double, 3> xyz{};
    for (std::uint64_t i = 0; i < e.count; ++i) {
      for (std::size_t k = 0; k < e.properties.size(); ++k) {
        const PlyProperty& p = e.properties[k];
        if (p.is_list) {
          skip_list(source, p, e, i);
          continue;
        }
        const double v = value(source, p.type, e, i);
        for (int axis = 0; axis < 3; ++axis)
          if (slot[axis] == static_cast<int>(k)) xyz[axis] = v;
      }
      for (double c : xyz)
        if (!std::isfinite(c))
          b_.fail(source.location() + "vertex " + std::to_string(i),
                  "non-finite coordinate (NaN or infinity)");
      b_.add_vertex(xyz[0], xyz[1], xyz[2]);
    }
  }

  /// The slot of e's vertex_indices (or vertex_index) list property; -1 when it has none.
  int index_list_slot(const PlyElement& e) const {
    for (std::size_t k = 0; k < e.properties.size(); ++k) {
      const PlyProperty& p = e.properties[k];
      if (p.name == "vertex_indices" || p.name == "vertex_index") {
        if (!p.is_list) b_.fail("header " + at_line(e.line), show(p.name) + " is not a list");
        return static_cast<int>(k);
      }
    }
    if (e.count > 0)
      b_.fail("header " + at_line(e.line),
              "the " + show(e.name) + " element has no vertex_indices list");
    return -1;
  }

  /// Reads every item of `e`, skipping the properties other than the index list in `slot`; at
  /// that list calls on_list(item, n, where), which reads the n values with index().
  template <typename Source, typename OnList>
  void read_index_lists(Source& source, const PlyElement& e, int slot, const char* item_name,
                        OnList&& on_list) {
    for (std::uint64_t i = 0; i < e.count; ++i) {
      for (std::size_t k = 0; k < e.properties.size(); ++k) {
        const PlyProperty& p = e.properties[k];
        if (static_cast<int>(k) != slot) {
          if (p.is_list) {
            skip_list(source, p, e, i);
          } else {
            value(source, p.type, e, i);
          }
          continue;
        }
        const std::uint64_t n = list_count(source, p, e, i);
        if constexpr (Source::kBinary) {
          if (n > source.remaining()) truncated(e, i);
        }
        on_list(i, n, Where{source.line(), item_name, static_cast<std::size_t>(i)});
      }
    }
  }

  /// A vertex index read from a list: an integer in [0, vertex count), else fails at `where`.
  Index checked_index(double v, const Where& where) const {
    if (!(v >= 0.0) || v != std::floor(v) || v >= static_cast<double>(vertex_count_))
      b_.fail(where, "vertex index " + std::to_string(v) + " out of range [0, " +
                         std::to_string(vertex_count_) + ")");
    return static_cast<Index>(v);
  }

  template <typename Source>
  void read_faces(Source& source, const PlyElement& e) {
    const int slot = index_list_slot(e);
    // A valid face holds at least three indices: cap the reservation accordingly.
    std::uint64_t face_bytes = 0;
    for (const PlyProperty& p : e.properties)
      face_bytes += Source::kBinary ? ply_scalar_bytes(p.is_list ? p.count_type : p.type) : 2;
    if (slot >= 0)
      face_bytes += 3 * (Source::kBinary ? ply_scalar_bytes(e.properties[slot].type) : 2);
    b_.reserve(b_.vertex_count(),
               static_cast<std::size_t>(std::min<std::uint64_t>(
                   e.count, source.remaining() / std::max<std::uint64_t>(face_bytes, 1))));
    const PlyScalar type = slot >= 0 ? e.properties[slot].type : PlyScalar::Int32;
    std::vector<Index> corners;
    read_index_lists(
        source, e, slot, "face", [&](std::uint64_t i, std::uint64_t n, const Where& where) {
          if (n < 3) b_.fail(where, "a face needs at least 3 vertices, found " + std::to_string(n));
          corners.clear();
          for (std::uint64_t c = 0; c < n; ++c)
            corners.push_back(checked_index(value(source, type, e, i), where));
          b_.add_polygon(corners);
        });
  }

  /// The `tristrips` element (PLY's triangle strips, as MeshLab and the Stanford files write
  /// them): each item is a list of vertex indices where -1 ends one strip and starts the next.
  /// Strip v0 v1 v2 v3 ... gives the triangles (v0 v1 v2), (v2 v1 v3), (v2 v3 v4), ...: every
  /// second one reversed, so that all share the first one's orientation. Triangles with a
  /// repeated vertex (the stripifiers' swaps) have no area and are dropped. Each triangle counts
  /// as one polygon of the file.
  template <typename Source>
  void read_tristrips(Source& source, const PlyElement& e) {
    const int slot = index_list_slot(e);
    const PlyScalar type = slot >= 0 ? e.properties[slot].type : PlyScalar::Int32;
    // An unsigned list type stores -1 as its largest value.
    const double restart_unsigned = type == PlyScalar::Uint32   ? 4294967295.0
                                    : type == PlyScalar::Uint16 ? 65535.0
                                    : type == PlyScalar::Uint8  ? 255.0
                                                                : -1.0;
    std::vector<Index> strip;
    const auto emit = [&] {
      for (std::size_t k = 0; k + 2 < strip.size(); ++k) {
        Index a = strip[k], b = strip[k + 1];
        const Index c = strip[k + 2];
        if (k % 2 == 1) std::swap(a, b);
        if (a != b && b != c && a != c) b_.add_polygon({a, b, c});
      }
      strip.clear();
    };
    read_index_lists(source, e, slot, "tristrip",
                     [&](std::uint64_t i, std::uint64_t n, const Where& where) {
                       for (std::uint64_t c = 0; c < n; ++c) {
                         const double v = value(source, type, e, i);
                         if (v == -1.0 || v == restart_unsigned) {
                           emit();
                         } else {
                           strip.push_back(checked_index(v, where));
                         }
                       }
                       emit();
                     });
  }

  std::string_view text_;
  MeshBuilder b_;
  PlyFormat format_ = PlyFormat::Ascii;
  std::vector<PlyElement> elements_;
  std::size_t header_lines_ = 0;
  std::size_t vertex_count_ = 0;
  bool have_vertices_ = false;
};

// ---------------------------------------------------------------------------------------------
// STL

/// Merges vertices at exactly the same position (STL has no shared vertices).
class PositionWelder {
 public:
  PositionWelder(MeshBuilder& builder, std::size_t expected) : b_(builder) {
    map_.reserve(expected);
  }

  Index add(double x, double y, double z) {
    const Key key{bits(x), bits(y), bits(z)};
    const auto [it, inserted] = map_.try_emplace(key, static_cast<Index>(b_.vertex_count()));
    if (inserted) {
      if (b_.vertex_count() >= kMaxVertices) b_.fail("", "too many vertices");
      b_.add_vertex(x, y, z);
    }
    return it->second;
  }

 private:
  struct Key {
    std::uint64_t x, y, z;
    bool operator==(const Key&) const = default;
  };
  struct KeyHash {
    std::size_t operator()(const Key& k) const {
      auto mix = [](std::uint64_t h) {
        h ^= h >> 33;
        h *= 0xff51afd7ed558ccdULL;
        h ^= h >> 33;
        return h;
      };
      return static_cast<std::size_t>(mix(k.x) ^ (mix(k.y) * 31) ^ (mix(k.z) * 1000003));
    }
  };
  static std::uint64_t bits(double v) { return std::bit_cast<std::uint64_t>(v + 0.0); }  // -0 -> 0

  MeshBuilder& b_;
  std::unordered_map<Key, Index, KeyHash> map_;
};

bool is_binary_stl_size(std::string_view bytes) {
  if (bytes.size() < 84) return false;
  const auto n =
      load_bytes<std::uint32_t>(reinterpret_cast<const unsigned char*>(bytes.data()) + 80,
                                std::endian::native == std::endian::big);
  return 84 + 50 * static_cast<std::uint64_t>(n) == bytes.size();
}

bool starts_with_solid(std::string_view bytes) {
  std::string_view rest = bytes.substr(0, 512);
  return iequals(take_token(rest), "solid");
}

class StlReader {
 public:
  StlReader(std::string_view text, const std::string& name)
      : text_(text), b_(name, MeshFormat::Stl, text.size()) {}

  LoadedMesh read() {
    if (is_binary_stl_size(text_) || !starts_with_solid(text_)) {
      read_binary();
    } else {
      read_ascii();
    }
    return b_.take();
  }

 private:
  void read_binary() {
    if (text_.size() < 84)
      b_.fail("", "truncated binary STL: " + std::to_string(text_.size()) +
                      " bytes, less than the 84-byte header");
    const auto* data = reinterpret_cast<const unsigned char*>(text_.data());
    const bool swap = std::endian::native == std::endian::big;
    const std::uint64_t n = load_bytes<std::uint32_t>(data + 80, swap);
    if (84 + 50 * n > text_.size())
      b_.fail("", "truncated binary STL: the header declares " + std::to_string(n) +
                      " triangles (" + std::to_string(84 + 50 * n) + " bytes) but the file has " +
                      std::to_string(text_.size()) + " bytes");
    const auto count = static_cast<std::size_t>(n);
    PositionWelder welder(b_, count);
    b_.reserve(count, count);
    std::vector<Index> corners(3);
    for (std::size_t t = 0; t < count; ++t) {
      const unsigned char* facet = data + 84 + 50 * t + 12;  // skip the normal
      for (int c = 0; c < 3; ++c) {
        std::array<double, 3> p{};
        for (int k = 0; k < 3; ++k) {
          p[k] = load_bytes<float>(facet + 12 * c + 4 * k, swap);
          b_.check_finite(p[k], Where{0, "triangle", t});
        }
        corners[c] = welder.add(p[0], p[1], p[2]);
      }
      b_.add_polygon(corners);
    }
  }

  void expect(TokenScanner& ts, std::string_view word) {
    std::string_view tok;
    if (!ts.next(tok))
      b_.fail(at_line(ts.line_number()),
              "unexpected end of file, expected '" + std::string(word) + "'");
    if (!iequals(tok, word))
      b_.fail(at_line(ts.line_number()),
              "expected '" + std::string(word) + "', found " + show(tok));
  }

  void read_ascii() {
    TokenScanner ts(text_, 1);
    PositionWelder welder(b_, std::min<std::size_t>(text_.size() / 64, 1 << 20));
    std::string_view tok;
    ts.next(tok);  // "solid"
    ts.skip_line();
    std::vector<Index> corners;
    std::size_t facet = 0;
    while (ts.next(tok)) {
      if (iequals(tok, "endsolid") || iequals(tok, "solid")) {
        ts.skip_line();  // the solid's name
        continue;
      }
      if (!iequals(tok, "facet"))
        b_.fail(at_line(ts.line_number()), "expected 'facet' or 'endsolid', found " + show(tok));
      const Where where{ts.line_number(), "facet", facet};
      expect(ts, "normal");
      for (int k = 0; k < 3; ++k) {  // the normal is not used; exporters even write NaN there
        double ignored = 0.0;
        if (!ts.next(tok) || parse_double(tok, ignored) == Parsed::Invalid)
          b_.fail(where, "expected three normal components");
      }
      expect(ts, "outer");
      expect(ts, "loop");
      corners.clear();
      while (true) {
        if (!ts.next(tok)) b_.fail(where, "unexpected end of file inside the facet");
        if (iequals(tok, "endloop")) break;
        if (!iequals(tok, "vertex"))
          b_.fail(at_line(ts.line_number()), "expected 'vertex' or 'endloop', found " + show(tok));
        const Where vwhere{ts.line_number()};
        std::array<double, 3> p{};
        for (double& c : p) {
          std::string_view num;
          ts.next(num);
          c = b_.coordinate(num, vwhere);
        }
        corners.push_back(welder.add(p[0], p[1], p[2]));
      }
      expect(ts, "endfacet");
      if (corners.size() < 3)
        b_.fail(where,
                "a facet needs at least 3 vertices, found " + std::to_string(corners.size()));
      b_.add_polygon(corners);
      ++facet;
    }
  }

  std::string_view text_;
  MeshBuilder b_;
};

// ---------------------------------------------------------------------------------------------
// Format detection and file access

std::string lower_extension(const std::string& name) {
  std::string ext = std::filesystem::path(name).extension().string();
  for (char& c : ext) c = ascii_lower(c);
  return ext;
}

bool looks_like_off(std::string_view bytes) {
  LineScanner lines(bytes.substr(0, 4096));
  std::string_view line;
  if (!lines.next_content(line)) return false;
  const std::string_view kw = take_token(line);
  return kw.size() >= 3 && kw.size() <= 8 && kw.substr(kw.size() - 3) == "OFF";
}

bool looks_like_obj(std::string_view bytes) {
  LineScanner lines(bytes.substr(0, 1 << 16));
  std::string_view line;
  while (lines.next(line)) {
    const std::string_view kw = take_token(line);
    if (kw == "v" || kw == "f" || kw == "vn" || kw == "vt") return true;
  }
  return false;
}

MeshFormat detect_format(std::string_view bytes, const std::string& name) {
  if (bytes.size() >= 4 && bytes.substr(0, 3) == "ply" && (bytes[3] == '\n' || bytes[3] == '\r'))
    return MeshFormat::Ply;
  if (looks_like_off(bytes)) return MeshFormat::Off;
  if (is_binary_stl_size(bytes) || starts_with_solid(bytes)) return MeshFormat::Stl;
  const std::string ext = lower_extension(name);
  if (ext == ".off") return MeshFormat::Off;
  if (ext == ".obj") return MeshFormat::Obj;
  if (ext == ".ply") return MeshFormat::Ply;
  if (ext == ".stl") return MeshFormat::Stl;
  if (looks_like_obj(bytes)) return MeshFormat::Obj;
  fail(name, "", "unrecognised mesh format (expected OFF, OBJ, PLY or STL)");
}

LoadedMesh parse(const std::string& bytes, const std::string& name) {
  if (bytes.empty()) fail(name, "", "the file is empty");
  const std::string_view text(bytes);
  switch (detect_format(text, name)) {
    case MeshFormat::Off:
      return OffReader(text, name).read();
    case MeshFormat::Obj:
      return ObjReader(text, name).read();
    case MeshFormat::Ply:
      return PlyReader(text, name).read();
    case MeshFormat::Stl:
      return StlReader(text, name).read();
  }
  fail(name, "", "unrecognised mesh format");
}

LoadedMesh parse_guarded(const std::string& bytes, const std::string& name) {
  try {
    return parse(bytes, name);
  } catch (const Error&) {
    throw;
  } catch (const std::bad_alloc&) {
    fail(name, "", "out of memory while reading (corrupt counts or file too large)");
  } catch (const std::exception& e) {
    fail(name, "", std::string("cannot be parsed: ") + e.what());
  } catch (...) {
    fail(name, "", "cannot be parsed");
  }
}

/// Closes a file descriptor on scope exit unless released.
class FileDescriptor {
 public:
  explicit FileDescriptor(int fd) : fd_(fd) {}
  FileDescriptor(const FileDescriptor&) = delete;
  FileDescriptor& operator=(const FileDescriptor&) = delete;
  ~FileDescriptor() {
    if (fd_ >= 0) ::close(fd_);
  }
  [[nodiscard]] int get() const { return fd_; }
  int release() { return std::exchange(fd_, -1); }

 private:
  int fd_;
};

std::string read_whole_file(const std::filesystem::path& path) {
  const std::string name = path.string();
  // O_NONBLOCK: opening a FIFO must not hang; it is rejected below as not a regular file.
  FileDescriptor fd(::open(path.c_str(), O_RDONLY | O_CLOEXEC | O_NONBLOCK));
  if (fd.get() < 0) {
    const int e = errno;
    throw Error(ErrorCode::InputMissing, "cannot open '" + name + "': " + errno_text(e));
  }
  struct stat st {};
  if (::fstat(fd.get(), &st) != 0) {
    const int e = errno;
    throw Error(ErrorCode::Io, "cannot read '" + name + "': " + errno_text(e));
  }
  if (S_ISDIR(st.st_mode))
    throw Error(ErrorCode::InputMissing, "cannot open '" + name + "': " + errno_text(EISDIR));
  if (!S_ISREG(st.st_mode))
    throw Error(ErrorCode::InputMissing, "cannot open '" + name + "': not a regular file");
  std::string bytes;
  try {
    bytes.resize(static_cast<std::size_t>(st.st_size));
    std::size_t used = 0;
    while (true) {
      if (used == bytes.size()) bytes.resize(bytes.size() + 65536);  // the file grew
      const ssize_t n = ::read(fd.get(), bytes.data() + used, bytes.size() - used);
      if (n < 0) {
        if (errno == EINTR) continue;
        const int e = errno;
        throw Error(ErrorCode::Io, "cannot read '" + name + "': " + errno_text(e));
      }
      if (n == 0) break;
      used += static_cast<std::size_t>(n);
    }
    bytes.resize(used);
  } catch (const std::bad_alloc&) {
    throw Error(ErrorCode::InvalidInput, "'" + name + "': file too large to read into memory");
  } catch (const std::length_error&) {
    throw Error(ErrorCode::InvalidInput, "'" + name + "': file too large to read into memory");
  }
  return bytes;
}

ErrorCode write_error_code(int e) {
  return (e == ENOSPC || e == EDQUOT) ? ErrorCode::Temporary : ErrorCode::Io;
}

/// Writes `bytes` to `path`, checking every write and the close. A partial file is removed.
void write_whole_file(const std::filesystem::path& path, std::string_view bytes) {
  const std::string name = path.string();
  FileDescriptor fd(::open(path.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644));
  if (fd.get() < 0) {
    const int e = errno;
    throw Error((e == ENOSPC || e == EDQUOT) ? ErrorCode::Temporary : ErrorCode::CannotCreateOutput,
                "cannot create '" + name + "': " + errno_text(e));
  }
  // Only a regular file we truncated is removed on failure (never a device such as /dev/full).
  struct stat st {};
  const bool regular = ::fstat(fd.get(), &st) == 0 && S_ISREG(st.st_mode);
  auto give_up = [&](int e) {
    ::close(fd.release());
    if (regular) ::unlink(path.c_str());
    throw Error(write_error_code(e), "cannot write '" + name + "': " + errno_text(e));
  };
  std::size_t done = 0;
  while (done < bytes.size()) {
    const ssize_t n = ::write(fd.get(), bytes.data() + done, bytes.size() - done);
    if (n < 0) {
      if (errno == EINTR) continue;
      give_up(errno);
    }
    done += static_cast<std::size_t>(n);
  }
  if (::close(fd.release()) != 0) {
    const int e = errno;
    if (regular) ::unlink(path.c_str());
    throw Error(write_error_code(e), "cannot write '" + name + "': " + errno_text(e));
  }
}

// ---------------------------------------------------------------------------------------------
// Writers

void append_float_le(std::string& out, float v) {
  auto bits = std::bit_cast<std::uint32_t>(v);
  for (int i = 0; i < 4; ++i) out += static_cast<char>((bits >> (8 * i)) & 0xffu);
}

void append_int32_le(std::string& out, std::uint32_t v) {
  for (int i = 0; i < 4; ++i) out += static_cast<char>((v >> (8 * i)) & 0xffu);
}

/// %.9g: enough digits to round-trip a float.
void append_float_text(std::string& out, float v) {
  std::array<char, 32> buf{};
  const auto r =
      std::to_chars(buf.data(), buf.data() + buf.size(), v, std::chars_format::general, 9);
  out.append(buf.data(), r.ptr);
}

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

std::string ply_header(PlyEncoding encoding, std::size_t vertices, bool with_attributes,
                       std::optional<std::size_t> faces) {
  std::string h = "ply\nformat ";
  h += encoding == PlyEncoding::Ascii ? "ascii" : "binary_little_endian";
  h += " 1.0\ncomment generated by bluenoise\nelement vertex " + std::to_string(vertices) +
       "\nproperty float x\nproperty float y\nproperty float z\n";
  if (with_attributes)
    h += "property float nx\nproperty float ny\nproperty float nz\nproperty uchar class\n"
         "property float radius\n";
  if (faces)
    h += "element face " + std::to_string(*faces) + "\nproperty list uchar int vertex_indices\n";
  h += "end_header\n";
  return h;
}

void append_ply_vertex(std::string& out, PlyEncoding encoding, const Vec3& p,
                       const SampleSet* samples, std::size_t i) {
  std::array<float, 7> v{
      static_cast<float>(p.x()), static_cast<float>(p.y()), static_cast<float>(p.z()), 0, 0, 0, 0};
  std::size_t count = 3;
  std::uint8_t cls = 0;
  if (samples != nullptr) {
    const Vec3& n = samples->normals[i];
    v[3] = static_cast<float>(n.x());
    v[4] = static_cast<float>(n.y());
    v[5] = static_cast<float>(n.z());
    v[6] = static_cast<float>(samples->radii[i]);
    cls = static_cast<std::uint8_t>(samples->classes[i]);
    count = 6;
  }
  if (encoding == PlyEncoding::Ascii) {
    for (std::size_t k = 0; k < count; ++k) {
      if (k > 0) out += ' ';
      append_float_text(out, v[k]);
    }
    if (samples != nullptr) {
      out += ' ' + std::to_string(cls) + ' ';
      append_float_text(out, v[6]);
    }
    out += '\n';
  } else {
    for (std::size_t k = 0; k < count; ++k) append_float_le(out, v[k]);
    if (samples != nullptr) {
      out += static_cast<char>(cls);
      append_float_le(out, v[6]);
    }
  }
}

std::string mesh_ply_bytes(const TriangleMesh& mesh, const SampleSet* samples,
                           PlyEncoding encoding) {
  if (mesh.positions.size() > static_cast<std::size_t>(std::numeric_limits<std::int32_t>::max()))
    throw Error(ErrorCode::CannotCreateOutput, "too many vertices for PLY int indices");
  std::string out =
      ply_header(encoding, mesh.positions.size(), samples != nullptr, mesh.triangles.size());
  out.reserve(out.size() + mesh.positions.size() * 40 + mesh.triangles.size() * 24);
  for (std::size_t i = 0; i < mesh.positions.size(); ++i)
    append_ply_vertex(out, encoding, mesh.positions[i], samples, i);
  for (const Triangle& t : mesh.triangles) {
    if (encoding == PlyEncoding::Ascii) {
      out += "3 " + std::to_string(t[0]) + ' ' + std::to_string(t[1]) + ' ' + std::to_string(t[2]) +
             '\n';
    } else {
      out += static_cast<char>(3);
      for (Index v : t) append_int32_le(out, v);
    }
  }
  return out;
}

std::string mesh_obj_bytes(const TriangleMesh& mesh) {
  std::string out = "# generated by bluenoise\n";
  out.reserve(mesh.positions.size() * 64 + mesh.triangles.size() * 24);
  for (const Vec3& p : mesh.positions) {
    out += "v";
    for (int k = 0; k < 3; ++k) {
      out += ' ';
      append_double_text(out, p[k]);
    }
    out += '\n';
  }
  for (const Triangle& t : mesh.triangles)
    out += "f " + std::to_string(t[0] + 1) + ' ' + std::to_string(t[1] + 1) + ' ' +
           std::to_string(t[2] + 1) + '\n';
  return out;
}

std::string mesh_off_bytes(const TriangleMesh& mesh) {
  std::string out = "OFF\n" + std::to_string(mesh.positions.size()) + ' ' +
                    std::to_string(mesh.triangles.size()) + " 0\n";
  out.reserve(mesh.positions.size() * 64 + mesh.triangles.size() * 24);
  for (const Vec3& p : mesh.positions) {
    for (int k = 0; k < 3; ++k) {
      if (k > 0) out += ' ';
      append_double_text(out, p[k]);
    }
    out += '\n';
  }
  for (const Triangle& t : mesh.triangles)
    out += "3 " + std::to_string(t[0]) + ' ' + std::to_string(t[1]) + ' ' + std::to_string(t[2]) +
           '\n';
  return out;
}

}  // namespace

LoadedMesh read_mesh(const std::filesystem::path& path) {
  std::string bytes = read_whole_file(path);
  return parse_guarded(bytes, path.string());
}

LoadedMesh read_mesh_from_memory(const std::string& bytes, const std::string& name) {
  return parse_guarded(bytes, name);
}

std::string samples_ply_bytes(const SampleSet& samples, PlyEncoding encoding) {
  check_samples(samples);
  std::string out = ply_header(encoding, samples.size(), true, std::nullopt);
  out.reserve(out.size() + samples.size() * (encoding == PlyEncoding::Ascii ? 96 : 29));
  for (std::size_t i = 0; i < samples.size(); ++i)
    append_ply_vertex(out, encoding, samples.positions[i], &samples, i);
  return out;
}

void write_samples_ply(const std::filesystem::path& path, const SampleSet& samples,
                       PlyEncoding encoding) {
  write_whole_file(path, samples_ply_bytes(samples, encoding));
}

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
