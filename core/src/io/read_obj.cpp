// SPDX-License-Identifier: MIT
// The OBJ reader: vertex positions and faces (negative indices relative, forward ones checked at
// the end); other records ignored.
#include <charconv>
#include <cstdint>
#include <string_view>
#include <system_error>
#include <utility>
#include <vector>

#include "mesh_builder.h"
#include "ply_format.h"
#include "readers.h"

namespace bluenoise::detail {

namespace {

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

}  // namespace

LoadedMesh read_obj(std::string_view text, const std::string& name) {
  return ObjReader(text, name).read();
}

}  // namespace bluenoise::detail
