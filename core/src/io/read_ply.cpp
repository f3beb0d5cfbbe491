// SPDX-License-Identifier: MIT
// The PLY mesh reader (ASCII and binary): the vertex positions, the face element and the tristrips
// element; other elements and properties are skipped.
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <string_view>
#include <utility>
#include <vector>

#include "mesh_builder.h"
#include "ply_format.h"
#include "readers.h"

namespace bluenoise::detail {

namespace {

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

}  // namespace

LoadedMesh read_ply(std::string_view text, const std::string& name) {
  return PlyReader(text, name).read();
}

}  // namespace bluenoise::detail
