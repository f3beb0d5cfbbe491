// SPDX-License-Identifier: MIT
// The OFF reader (3-D, ASCII; colours, normals and texture coordinates ignored).
#include <algorithm>
#include <array>
#include <cstdint>
#include <string_view>
#include <vector>

#include "mesh_builder.h"
#include "ply_format.h"
#include "readers.h"

namespace bluenoise::detail {

namespace {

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

}  // namespace

LoadedMesh read_off(std::string_view text, const std::string& name) {
  return OffReader(text, name).read();
}

}  // namespace bluenoise::detail
