// SPDX-License-Identifier: MIT
// The STL reader (ASCII and binary); vertices at exactly the same position are merged.
#include <algorithm>
#include <array>
#include <bit>
#include <cstdint>
#include <string_view>
#include <unordered_map>
#include <vector>

#include "mesh_builder.h"
#include "ply_format.h"
#include "readers.h"
#include "token_scanner.h"

namespace bluenoise::detail {

namespace {

/// Merges vertices at exactly the same position (STL has no shared vertices): a hash of the
/// coordinates' bits, not a spatial grid (no tolerance; the repair's weld handles near ones).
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

}  // namespace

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

LoadedMesh read_stl(std::string_view text, const std::string& name) {
  return StlReader(text, name).read();
}

}  // namespace bluenoise::detail
