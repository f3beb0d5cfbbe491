// SPDX-License-Identifier: MIT
// Tests of the mesh readers and writers: every format, malformed inputs, exact output bytes.
#include <gtest/gtest.h>
#include <unistd.h>

#include <bit>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "bluenoise/errors.h"
#include "bluenoise/mesh_io.h"
#include "test_support.h"

namespace bluenoise {
namespace {

namespace fs = std::filesystem;

// The huge-count inputs must be refused from the header, before any work proportional to the
// counts: zero-filling the 24-96 GB they declare takes minutes, reading a small file
// milliseconds. The limit sits far between the two and scales with sanitizers (kSlowdown), so a
// loaded machine does not fail it while a count-sized allocation still would.
constexpr std::chrono::duration<double> kNoBulkWorkLimit{10.0 * testing::kSlowdown};

LoadedMesh read_text(const std::string& text, const std::string& name) {
  return read_mesh_from_memory(text, name);
}

/// Expects Error(InvalidInput) whose message names `name`; returns the message.
std::string expect_invalid(const std::string& bytes, const std::string& name) {
  try {
    (void)read_mesh_from_memory(bytes, name);
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ErrorCode::InvalidInput) << e.what();
    EXPECT_NE(std::string(e.what()).find(name), std::string::npos) << e.what();
    return e.what();
  } catch (const std::exception& e) {
    ADD_FAILURE() << "not a bluenoise::Error: " << e.what();
    return {};
  }
  ADD_FAILURE() << "no error for " << name;
  return {};
}

/// A closed octahedron with coordinates exactly representable as floats.
TriangleMesh octahedron() {
  TriangleMesh m;
  m.positions = {{1.5, 0, 0},   {-1.5, 0, 0}, {0, 2.25, 0},
                 {0, -2.25, 0}, {0, 0, 0.75}, {0, 0, -0.75}};
  m.triangles = {{0, 2, 4}, {2, 1, 4}, {1, 3, 4}, {3, 0, 4},
                 {2, 0, 5}, {1, 2, 5}, {3, 1, 5}, {0, 3, 5}};
  return m;
}

void expect_same_mesh(const TriangleMesh& a, const TriangleMesh& b) {
  ASSERT_EQ(a.positions.size(), b.positions.size());
  ASSERT_EQ(a.triangles.size(), b.triangles.size());
  for (std::size_t i = 0; i < a.positions.size(); ++i)
    EXPECT_EQ(a.positions[i], b.positions[i]) << "vertex " << i;
  for (std::size_t t = 0; t < a.triangles.size(); ++t)
    EXPECT_EQ(a.triangles[t], b.triangles[t]) << "triangle " << t;
}

class TempDir {
 public:
  TempDir() {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    dir_ = fs::temp_directory_path() /
           ("bluenoise_io_" + std::to_string(::getpid()) + "_" + info->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  ~TempDir() {
    std::error_code ec;
    fs::remove_all(dir_, ec);
  }
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;
  [[nodiscard]] fs::path operator/(const std::string& name) const { return dir_ / name; }

 private:
  fs::path dir_;
};

std::string slurp(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

template <typename T>
void put(std::string& out, T value, bool big_endian = false) {
  char raw[sizeof(T)];
  std::memcpy(raw, &value, sizeof(T));
  if (big_endian != (std::endian::native == std::endian::big))
    for (std::size_t i = 0; i < sizeof(T) / 2; ++i) std::swap(raw[i], raw[sizeof(T) - 1 - i]);
  out.append(raw, sizeof(T));
}

/// Binary STL of `tris` (unshared corners), optionally with a header starting with "solid".
std::string binary_stl(const std::vector<std::array<Vec3, 3>>& tris, bool solid_header) {
  std::string out(80, ' ');
  if (solid_header) out.replace(0, 11, "solid fake ");
  put<std::uint32_t>(out, static_cast<std::uint32_t>(tris.size()));
  for (const auto& t : tris) {
    for (int k = 0; k < 3; ++k) put<float>(out, 0.0f);
    for (const Vec3& p : t)
      for (int k = 0; k < 3; ++k) put<float>(out, static_cast<float>(p[k]));
    put<std::uint16_t>(out, 0);
  }
  return out;
}

// --- OFF ---------------------------------------------------------------------------------------

TEST(MeshIoOff, ReadsTrianglesAndFanTriangulatesPolygons) {
  const auto m = read_text(
      "OFF\n# a comment\n5 2 0\n0 0 0\n1 0 0\n1 1 0\n0 1 0\n0.5 0.5 1\n4 0 1 2 3\n3 0 1 4\n",
      "quad.off");
  EXPECT_EQ(m.format, MeshFormat::Off);
  ASSERT_EQ(m.mesh.positions.size(), 5u);
  EXPECT_EQ(m.mesh.positions[4], Vec3(0.5, 0.5, 1));
  EXPECT_EQ(m.polygons, 2u);
  EXPECT_EQ(m.triangulated_polygons, 1u);
  ASSERT_EQ(m.mesh.triangles.size(), 3u);
  EXPECT_EQ(m.mesh.triangles[0], (Triangle{0, 1, 2}));
  EXPECT_EQ(m.mesh.triangles[1], (Triangle{0, 2, 3}));
  EXPECT_EQ(m.mesh.triangles[2], (Triangle{0, 1, 4}));
}

TEST(MeshIoOff, AcceptsHeaderVariantsCountsOnTheKeywordLineAndLineEndings) {
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"counts on the OFF line", "OFF 3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n"},
      {"no edge count", "OFF\n3 1\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n"},
      {"CRLF", "OFF\r\n3 1 0\r\n0 0 0\r\n1 0 0\r\n0 1 0\r\n3 0 1 2\r\n"},
      {"lone CR", "OFF\r3 1 0\r0 0 0\r1 0 0\r0 1 0\r3 0 1 2\r"},
      {"COFF with colours",
       "COFF\n3 1 0\n0 0 0 255 0 0 255\n1 0 0 0 255 0 255\n"
       "0 1 0 0 0 255 255\n3 0 1 2 0.5 0.5 0.5\n"},
      {"NOFF with normals", "NOFF\n3 1 0\n0 0 0 0 0 1\n1 0 0 0 0 1\n0 1 0 0 0 1\n3 0 1 2\n"},
      {"CNOFF", "CNOFF\n3 1 0\n0 0 0 0 0 1 1 1 1\n1 0 0 0 0 1 1 1 1\n0 1 0 0 0 1 1 1 1\n3 0 1 2\n"},
      {"comments and blank lines",
       "# hi\nOFF # header\n\n3 1 0 # counts\n0 0 0\n# skip\n1 0 0\n"
       "0 1 0\n\n3 0 1 2 # face\n# End of OFF #\n"},
      {"no trailing newline", "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2"},
      {"tabs and exponents", "OFF\n3\t1\t0\n0e0 0 -0\n1E0 +0 0\n0 1.0e+00 0\n3\t0 1\t2\n"},
  };
  for (const auto& [what, text] : cases) {
    SCOPED_TRACE(what);
    const auto m = read_text(text, "variant.off");
    ASSERT_EQ(m.mesh.positions.size(), 3u);
    ASSERT_EQ(m.mesh.triangles.size(), 1u);
    EXPECT_EQ(m.mesh.positions[1], Vec3(1, 0, 0));
    EXPECT_EQ(m.mesh.positions[2], Vec3(0, 1, 0));
    EXPECT_EQ(m.mesh.triangles[0], (Triangle{0, 1, 2}));
  }
}

TEST(MeshIoOff, ZeroFacesIsNotAReadError) {
  const auto m = read_text("OFF\n2 0 0\n0 0 0\n1 1 1\n", "points.off");
  EXPECT_EQ(m.mesh.positions.size(), 2u);
  EXPECT_TRUE(m.mesh.triangles.empty());
}

// --- OBJ ---------------------------------------------------------------------------------------

TEST(MeshIoObj, ReadsAllFaceFormsNegativeIndicesAndIgnoresOtherRecords) {
  const auto m = read_text(
      "# comment\nmtllib x.mtl\no thing\ng group\ns 1\nusemtl mat\n"
      "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0 1.0\nv 0.5 0.5 1 0.2 0.3 0.4\n"
      "vt 0 0\nvt 1 0\nvn 0 0 1\nvp 0.5\n"
      "f 1 2 3\nf 1/1 3/2 4/1\nf 1//1 2//1 5//1\nf 1/1/1 2/2/1 5/1/1\nf -5 -4 -3 -2\n"
      "l 1 2\np 3\n",
      "forms.obj");
  EXPECT_EQ(m.format, MeshFormat::Obj);
  ASSERT_EQ(m.mesh.positions.size(), 5u);
  EXPECT_EQ(m.mesh.positions[4], Vec3(0.5, 0.5, 1));
  EXPECT_EQ(m.polygons, 5u);
  EXPECT_EQ(m.triangulated_polygons, 1u);
  const std::vector<Triangle> expected = {{0, 1, 2}, {0, 2, 3}, {0, 1, 4},
                                          {0, 1, 4}, {0, 1, 2}, {0, 2, 3}};
  EXPECT_EQ(m.mesh.triangles, expected);
}

TEST(MeshIoObj, ForwardReferencesAreResolvedAtTheEnd) {
  const auto m = read_text("f 1 2 3\nv 0 0 0\nv 1 0 0\nv 0 1 0\n", "forward.obj");
  EXPECT_EQ(m.mesh.triangles.size(), 1u);
}

TEST(MeshIoObj, RejectsBadIndices) {
  EXPECT_NE(expect_invalid("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 4\n", "range.obj").find("line 4"),
            std::string::npos);
  expect_invalid("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 0 1 2\n", "zero.obj");
  expect_invalid("v 0 0 0\nv 1 0 0\nv 0 1 0\nf -4 -2 -1\n", "relative.obj");
  expect_invalid("v 0 0 0\nv 1 0 0\nf 1 2\n", "short.obj");
  expect_invalid("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 x\n", "word.obj");
  expect_invalid("v 0 0\n", "twocoords.obj");
  expect_invalid("v 0 0 nan\n", "nan.obj");
}

// --- PLY ---------------------------------------------------------------------------------------

TEST(MeshIoPly, AsciiWithExtraPropertiesAndElements) {
  const auto m = read_text(
      "ply\r\nformat ascii 1.0\r\ncomment made by hand\r\nobj_info none\r\n"
      "element material 1\r\nproperty list uchar float weights\r\nproperty uchar id\r\n"
      "element vertex 4\r\nproperty uchar red\r\nproperty double z\r\nproperty float y\r\n"
      "property list uchar int junk\r\nproperty short x\r\n"
      "element face 2\r\nproperty uchar flags\r\nproperty list ushort uint vertex_index\r\n"
      "property float quality\r\n"
      "element edge 1\r\nproperty int vertex1\r\nproperty int vertex2\r\nend_header\r\n"
      "3 0.5 0.25 1 7\r\n"
      "1 0 0 0 1\r\n2 0 1 2 9 9 2\r\n3 1 0 0 3\r\n4 0 1 1 9 4\r\n"
      "0 4 0 1 2 3 0.5\r\n0 3 3 2 1 1\r\n0 1\r\n",
      "extra.ply");
  EXPECT_EQ(m.format, MeshFormat::Ply);
  ASSERT_EQ(m.mesh.positions.size(), 4u);
  EXPECT_EQ(m.mesh.positions[0], Vec3(1, 0, 0));
  EXPECT_EQ(m.mesh.positions[1], Vec3(2, 1, 0));
  EXPECT_EQ(m.mesh.positions[2], Vec3(3, 0, 1));
  EXPECT_EQ(m.mesh.positions[3], Vec3(4, 1, 0));
  const std::vector<Triangle> expected = {{0, 1, 2}, {0, 2, 3}, {3, 2, 1}};
  EXPECT_EQ(m.mesh.triangles, expected);
  EXPECT_EQ(m.triangulated_polygons, 1u);
}

/// A binary PLY: double x, uchar extra, float y, int16 z; faces as list(int8, uint16) plus a
/// trailing int; then an unknown element with a list.
std::string binary_ply(bool big_endian) {
  std::string out = "ply\nformat ";
  out += big_endian ? "binary_big_endian" : "binary_little_endian";
  out +=
      " 1.0\nelement vertex 3\nproperty double x\nproperty uchar extra\nproperty float y\n"
      "property int16 z\nelement face 1\nproperty list int8 uint16 vertex_indices\n"
      "property int tag\nelement other 2\nproperty list uint32 double stuff\nend_header\n";
  const double xs[3] = {0.125, 1.0, -2.5};
  const float ys[3] = {0.0f, 0.5f, 3.0f};
  const std::int16_t zs[3] = {-1, 7, 300};
  for (int i = 0; i < 3; ++i) {
    put<double>(out, xs[i], big_endian);
    put<std::uint8_t>(out, 200);
    put<float>(out, ys[i], big_endian);
    put<std::int16_t>(out, zs[i], big_endian);
  }
  put<std::int8_t>(out, 3);
  for (int v : {2, 0, 1}) put<std::uint16_t>(out, static_cast<std::uint16_t>(v), big_endian);
  put<std::int32_t>(out, -5, big_endian);
  put<std::uint32_t>(out, 1, big_endian);
  put<double>(out, 1.0, big_endian);
  put<std::uint32_t>(out, 0, big_endian);
  return out;
}

TEST(MeshIoPly, BinaryLittleAndBigEndianWithMixedTypes) {
  for (bool big : {false, true}) {
    SCOPED_TRACE(big ? "big endian" : "little endian");
    const auto m = read_mesh_from_memory(binary_ply(big), "mixed.ply");
    ASSERT_EQ(m.mesh.positions.size(), 3u);
    EXPECT_EQ(m.mesh.positions[0], Vec3(0.125, 0.0, -1));
    EXPECT_EQ(m.mesh.positions[2], Vec3(-2.5, 3.0, 300));
    ASSERT_EQ(m.mesh.triangles.size(), 1u);
    EXPECT_EQ(m.mesh.triangles[0], (Triangle{2, 0, 1}));
  }
}

TEST(MeshIoPly, RejectsMalformedBinaryData) {
  const std::string good = binary_ply(false);
  // Truncated anywhere inside the body.
  const std::size_t body = good.find("end_header\n") + 11;
  for (std::size_t cut = body; cut < good.size(); cut += 3)
    expect_invalid(good.substr(0, cut), "truncated.ply");
  std::string bad_index = good;
  bad_index[body + 3 * 15 + 1] = 9;  // first face index (uint16 LE): 9 >= 3 vertices
  EXPECT_NE(expect_invalid(bad_index, "index.ply").find("out of range"), std::string::npos);
  std::string two = good;
  two[body + 3 * 15] = 2;  // a face with 2 corners
  expect_invalid(two, "two.ply");
  std::string nan = good;
  const double q = std::numeric_limits<double>::quiet_NaN();
  std::memcpy(nan.data() + body, &q, sizeof q);
  EXPECT_NE(expect_invalid(nan, "nan.ply").find("non-finite"), std::string::npos);
}

TEST(MeshIoPly, RejectsMalformedHeadersAndAsciiBodies) {
  const std::string head =
      "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\n"
      "property float y\nproperty float z\nelement face 1\n"
      "property list uchar int vertex_indices\nend_header\n";
  EXPECT_NO_THROW((void)read_text(head + "0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n", "ok.ply"));
  expect_invalid(head + "0 0 0\n1 0 0\n0 1 0\n3 0 1 3\n", "range.ply");
  expect_invalid(head + "0 0 0\n1 0 0\n0 1 0\n3 0 1 -1\n", "negative_index.ply");
  expect_invalid(head + "0 0 0\n1 0 0\n0 inf 0\n3 0 1 2\n", "inf.ply");
  expect_invalid(head + "0 0 0\n1 0 0\n0 1e999 0\n3 0 1 2\n", "overflow.ply");
  expect_invalid(head + "0 0 0\n1 0 0\n0 1 0\n3 0 1\n", "short_list.ply");
  expect_invalid(head + "0 0 0\n1 0 0\n0 1 zero\n3 0 1 2\n", "word.ply");
  expect_invalid("ply\nformat ascii 1.0\nelement vertex -1\nproperty float x\nend_header\n",
                 "negative.ply");
  expect_invalid("ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\n", "noend.ply");
  expect_invalid("ply\nelement vertex 0\nend_header\n", "noformat.ply");
  expect_invalid("ply\nformat ascii 1.0\nelement vertex 1\nproperty quad x\nend_header\n1\n",
                 "type.ply");
  expect_invalid(
      "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\n"
      "end_header\n1 2\n",
      "noz.ply");
  // Huge counts with a tiny body are refused before any allocation.
  const auto t0 = std::chrono::steady_clock::now();
  expect_invalid(
      "ply\nformat binary_little_endian 1.0\nelement vertex 4000000000\n"
      "property float x\nproperty float y\nproperty float z\nend_header\n",
      "huge.ply");
  expect_invalid(
      "ply\nformat ascii 1.0\nelement face 3000000000\n"
      "property list uchar int vertex_indices\nend_header\n3 0 1 2\n",
      "hugefaces.ply");
  EXPECT_LT(std::chrono::steady_clock::now() - t0, kNoBulkWorkLimit);
}

/// A 3 x 1 grid in the plane z = 0: bottom row x = 0..3 (vertices 0-3), top row (4-7).
std::string grid_vertices_ascii() {
  std::string v;
  for (int row = 0; row < 2; ++row)
    for (int x = 0; x < 4; ++x)
      v.append(std::to_string(x)).append(1, ' ').append(std::to_string(row)).append(" 0\n");
  return v;
}

// The grid's three squares as strips: two strips in one item split by -1, one in a second item,
// and a third item whose only triangle repeats a vertex (a stripifier's swap: no area).
const std::vector<std::vector<int>> kGridStrips = {
    {4, 0, 5, 1, -1, 5, 1, 6, 2}, {6, 2, 7, 3}, {3, 3, 7}};
// What they mean, by hand: every second triangle reversed, so all face +z.
const std::vector<Triangle> kGridTriangles = {{4, 0, 5}, {5, 0, 1}, {5, 1, 6},
                                              {6, 1, 2}, {6, 2, 7}, {7, 2, 3}};

void expect_grid_triangles(const LoadedMesh& m) {
  ASSERT_EQ(m.mesh.positions.size(), 8u);
  EXPECT_EQ(m.mesh.triangles, kGridTriangles);
  double area = 0.0;
  for (std::size_t t = 0; t < m.mesh.triangles.size(); ++t) {
    const Triangle& tri = m.mesh.triangles[t];
    const Vec3 n = (m.mesh.positions[tri[1]] - m.mesh.positions[tri[0]])
                       .cross(m.mesh.positions[tri[2]] - m.mesh.positions[tri[0]]);
    EXPECT_GT(n.z(), 0.0) << "triangle " << t << " faces -z";
    area += 0.5 * n.norm();
  }
  EXPECT_DOUBLE_EQ(area, 3.0);
}

TEST(MeshIoPly, AsciiTristripsWithRestartsAndAlternatingOrientation) {
  std::string body;
  for (const auto& strip : kGridStrips) {
    body += std::to_string(strip.size());
    for (int v : strip) body.append(1, ' ').append(std::to_string(v));
    body += "\n";
  }
  const std::string ply =
      "ply\nformat ascii 1.0\nelement vertex 8\nproperty float x\nproperty float y\n"
      "property float z\nelement tristrips 3\nproperty list int int vertex_indices\n"
      "end_header\n" +
      grid_vertices_ascii() + body;
  expect_grid_triangles(read_text(ply, "strips.ply"));
  // An index past the vertices is refused, naming the strip.
  std::string bad = ply;
  bad.replace(bad.rfind("3 3 7"), 5, "3 3 9");
  const std::string msg = expect_invalid(bad, "badstrip.ply");
  EXPECT_NE(msg.find("tristrip 2"), std::string::npos) << msg;
  EXPECT_NE(msg.find("out of range"), std::string::npos) << msg;
}

TEST(MeshIoPly, BinaryTristripsSignedAndUnsignedRestart) {
  for (const bool unsigned_indices : {false, true}) {
    SCOPED_TRACE(unsigned_indices ? "uint indices (-1 stored as 4294967295)" : "int indices");
    std::string ply = std::string("ply\nformat binary_little_endian 1.0\nelement vertex 8\n") +
                      "property float x\nproperty float y\nproperty float z\n" +
                      "element tristrips 3\nproperty list uchar " +
                      (unsigned_indices ? "uint" : "int") + " vertex_indices\nend_header\n";
    for (int row = 0; row < 2; ++row)
      for (int x = 0; x < 4; ++x)
        for (const float c : {static_cast<float>(x), static_cast<float>(row), 0.0f})
          put<float>(ply, c);
    for (const auto& strip : kGridStrips) {
      put<std::uint8_t>(ply, static_cast<std::uint8_t>(strip.size()));
      for (int v : strip) {
        if (unsigned_indices) {
          put<std::uint32_t>(ply, static_cast<std::uint32_t>(v));
        } else {
          put<std::int32_t>(ply, v);
        }
      }
    }
    expect_grid_triangles(read_text(ply, "strips.ply"));
  }
}

// --- STL ---------------------------------------------------------------------------------------

TEST(MeshIoStl, BinaryWeldsByExactPositionEvenWithASolidHeader) {
  const std::vector<std::array<Vec3, 3>> tris = {
      {Vec3(0, 0, 0), Vec3(1, 0, 0), Vec3(0, 1, 0)},
      {Vec3(1, 0, 0), Vec3(1, 1, 0), Vec3(0, 1, 0)},
      {Vec3(-0.0, 0, 0), Vec3(0, 1, 0), Vec3(0, 0, 1)}};  // -0 welds with +0
  for (bool solid : {false, true}) {
    SCOPED_TRACE(solid ? "header starts with solid" : "plain header");
    const auto m = read_mesh_from_memory(binary_stl(tris, solid), "part.stl");
    EXPECT_EQ(m.format, MeshFormat::Stl);
    EXPECT_EQ(m.mesh.positions.size(), 5u);
    const std::vector<Triangle> expected = {{0, 1, 2}, {1, 3, 2}, {0, 2, 4}};
    EXPECT_EQ(m.mesh.triangles, expected);
  }
}

TEST(MeshIoStl, AsciiWithSeveralSolids) {
  const std::string facet =
      "  facet normal 0 0 1\n    outer loop\n      vertex 0 0 0\n      vertex 1 0 0\n"
      "      vertex 0 1 0\n    endloop\n  endfacet\n"
      "  FACET NORMAL nan nan nan\n    OUTER LOOP\n      VERTEX 1 0 0\n      VERTEX 1 1 0\n"
      "      VERTEX 0 1 0\n    ENDLOOP\n  ENDFACET\n";
  const auto m = read_text(
      "solid one\n" + facet + "endsolid one\r\nsolid two\n" + facet + "endsolid\n", "two.stl");
  EXPECT_EQ(m.mesh.positions.size(), 4u);
  EXPECT_EQ(m.mesh.triangles.size(), 4u);
  EXPECT_EQ(m.polygons, 4u);
}

TEST(MeshIoStl, RejectsTruncatedAndMalformedFiles) {
  const std::vector<std::array<Vec3, 3>> tris = {{Vec3(0, 0, 0), Vec3(1, 0, 0), Vec3(0, 1, 0)}};
  const std::string good = binary_stl(tris, false);
  expect_invalid(good.substr(0, good.size() - 1), "short.stl");
  expect_invalid(good.substr(0, 50), "header.stl");
  std::string huge = good;
  const std::uint32_t n = 0xffffffffu;
  std::memcpy(huge.data() + 80, &n, 4);
  expect_invalid(huge, "huge.stl");
  std::string nan = good;
  const float q = std::numeric_limits<float>::quiet_NaN();
  std::memcpy(nan.data() + 84 + 12, &q, 4);
  expect_invalid(nan, "nan.stl");
  expect_invalid(
      "solid x\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\n"
      "endloop\nendfacet\nendsolid\n",
      "two_vertices.stl");
  expect_invalid("solid x\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\n", "cut.stl");
  expect_invalid(
      "solid x\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\n"
      "vertex 0 1 inf\nendloop\nendfacet\nendsolid\n",
      "inf.stl");
  expect_invalid("solid x\nbanana\n", "word.stl");
}

// --- Errors common to all readers ----------------------------------------------------------------

TEST(MeshIoErrors, MalformedOffInputs) {
  EXPECT_NE(
      expect_invalid("OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 3\n", "range.off").find("line 6"),
      std::string::npos);
  expect_invalid("OFF\n3 1 0\n0 0 0\n1 0 0\n0 nan 0\n3 0 1 2\n", "nan.off");
  expect_invalid("OFF\n3 1 0\n0 0 0\n1 0 0\n0 -inf 0\n3 0 1 2\n", "inf.off");
  expect_invalid("OFF\n3 1 0\n0 0 0\n1 0 0\n0 1e400 0\n3 0 1 2\n", "overflow.off");
  expect_invalid("OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n2 0 1\n", "two.off");
  expect_invalid("OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n4 0 1 2\n", "missing_index.off");
  expect_invalid("OFF\n3 1 0\n0 0 0\n1 0 0\n0 1\n3 0 1 2\n", "two_coords.off");
  expect_invalid("OFF\n3 1 0\n0 0 0\n1 0 0\n", "truncated.off");
  expect_invalid("OFF\n-3 1 0\n0 0 0\n", "negative.off");
  expect_invalid("OFF\n3 -1 0\n0 0 0\n1 0 0\n0 1 0\n", "negative_faces.off");
  expect_invalid("OFF\nthree 1 0\n", "word.off");
  expect_invalid("OFF\n99999999999999999999999 1 0\n", "overflow_count.off");
  expect_invalid("4OFF\n1 0 0\n0 0 0 0\n", "fourd.off");
  expect_invalid("OFF BINARY\n", "binary.off");
  expect_invalid("OFF\n", "header_only.off");
  expect_invalid("", "empty.off");
}

TEST(MeshIoErrors, AbsurdHeaderCountsFailFastWithoutAllocating) {
  const auto t0 = std::chrono::steady_clock::now();
  const std::string msg = expect_invalid("OFF 1000000000 1000000000 0\n", "huge.off");
  EXPECT_NE(msg.find("1000000000"), std::string::npos) << msg;
  expect_invalid("OFF\n1000000000 1000000000 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n", "huge2.off");
  EXPECT_LT(std::chrono::steady_clock::now() - t0, kNoBulkWorkLimit);
}

TEST(MeshIoErrors, GarbageBytesAreRejectedWhateverTheExtension) {
  std::mt19937 rng(12345);
  std::uniform_int_distribution<int> byte(0, 255);
  for (int trial = 0; trial < 20; ++trial) {
    std::string garbage(100 + 37 * trial, '\0');
    for (char& c : garbage) c = static_cast<char>(byte(rng));
    for (const char* name : {"g.off", "g.obj", "g.ply", "g.stl", "g.bin", "g"}) {
      SCOPED_TRACE(std::string(name) + " trial " + std::to_string(trial));
      expect_invalid(garbage, name);
    }
  }
  // Valid magic followed by garbage.
  std::string ply =
      "ply\nformat binary_little_endian 1.0\nelement vertex 10\n"
      "property float x\nproperty float y\nproperty float z\nelement face 10\n"
      "property list uchar int vertex_indices\nend_header\n";
  for (int i = 0; i < 200; ++i) ply += static_cast<char>(byte(rng));
  expect_invalid(ply, "magic.ply");
  expect_invalid("OFF\n3 1 0\n\x01\x02\x03\n", "magic.off");
}

TEST(MeshIoErrors, MissingFilesAndDirectoriesAreInputMissing) {
  const fs::path missing = fs::temp_directory_path() / "bluenoise_no_such_file_4711.off";
  try {
    (void)read_mesh(missing);
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ErrorCode::InputMissing);
    EXPECT_EQ(std::string(e.what()),
              "cannot open '" + missing.string() + "': No such file or directory");
  }
  try {
    (void)read_mesh(fs::temp_directory_path());
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ErrorCode::InputMissing) << e.what();
  }
}

TEST(MeshIoErrors, SharedInvalidOffNamesTheFile) {
  BLUENOISE_REQUIRE_SHARED_MESHES();
  const fs::path path = testing::shared_mesh("bad_invalid.off");
  try {
    (void)read_mesh(path);
    FAIL() << "bad_invalid.off was accepted";
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ErrorCode::InvalidInput);
    EXPECT_NE(std::string(e.what()).find("bad_invalid.off"), std::string::npos) << e.what();
  }
}

// --- Shared meshes -------------------------------------------------------------------------------

TEST(MeshIoShared, DocumentedCountsAndFormats) {
  BLUENOISE_REQUIRE_SHARED_MESHES();
  struct Case {
    const char* file;
    std::size_t vertices;
    std::size_t triangles;
    std::size_t polygons;
    std::size_t triangulated;  // polygons with more than three corners
    MeshFormat format;
  };
  const Case cases[] = {
      {"fandisk.obj", 6475, 12946, 12946, 0, MeshFormat::Obj},
      {"socket.off", 836, 1696, 1696, 0, MeshFormat::Off},  // header "OFF 836 1696 0"
      {"rocker-arm.obj", 10044, 20088, 20088, 0, MeshFormat::Obj},
      {"fandisk_quads.off", 766, 1528, 764, 764, MeshFormat::Off},
      {"sphereWithHole.stl", 146, 285, 285, 0, MeshFormat::Stl},  // ASCII STL, welded
      {"cube_with_fold.ply", 26, 48, 48, 0, MeshFormat::Ply},     // binary PLY
      {"chamfer-cube.off", 24, 8 + 2 * 18, 26, 18, MeshFormat::Off},
      {"armadillo.obj", 43243, 86482, 86482, 0, MeshFormat::Obj},
      {"beetle.obj", 1148, 2053, 2053, 0, MeshFormat::Obj},
      {"bad_nm_edges_simple.off", 12, 8, 8, 0, MeshFormat::Off},  // NOFF
      {"bad_points_only.ply", 4, 0, 0, 0, MeshFormat::Ply},
      {"bad_degenerated.obj", 7, 24, 24, 0, MeshFormat::Obj},
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(c.file);
    const LoadedMesh m = read_mesh(testing::shared_mesh(c.file));
    EXPECT_EQ(m.mesh.positions.size(), c.vertices);
    EXPECT_EQ(m.mesh.triangles.size(), c.triangles);
    EXPECT_EQ(m.polygons, c.polygons);
    EXPECT_EQ(m.triangulated_polygons, c.triangulated);
    EXPECT_EQ(m.format, c.format);
    EXPECT_EQ(m.file_bytes, fs::file_size(testing::shared_mesh(c.file)));
  }
}

TEST(MeshIoShared, EveryFileReadsOrFailsWithInvalidInput) {
  BLUENOISE_REQUIRE_SHARED_MESHES();
  std::size_t files = 0, read_ok = 0, with_faces = 0;
  std::vector<std::string> refused;
  for (const auto& entry : fs::directory_iterator(testing::shared_mesh_dir())) {
    const std::string ext = entry.path().extension().string();
    if (ext != ".off" && ext != ".obj" && ext != ".ply" && ext != ".stl") continue;
    SCOPED_TRACE(entry.path().filename().string());
    ++files;
    try {
      const LoadedMesh m = read_mesh(entry.path());
      for (const Triangle& t : m.mesh.triangles)
        for (Index v : t) ASSERT_LT(v, m.mesh.positions.size());
      for (const Vec3& p : m.mesh.positions) ASSERT_TRUE(p.allFinite());
      ++read_ok;
      if (!m.mesh.triangles.empty()) ++with_faces;
    } catch (const Error& e) {
      EXPECT_EQ(e.code(), ErrorCode::InvalidInput) << e.what();
      refused.push_back(entry.path().filename().string());
    }
  }
  // Floors, so that a walk over an empty folder or a reader refusing everything cannot pass:
  // ../shared/meshes/SOURCES.md lists 23 mesh files, of which only bad_invalid.off cannot be
  // parsed and only bad_points_only.ply has no faces.
  EXPECT_GE(files, 23u);
  EXPECT_EQ(refused, std::vector<std::string>{"bad_invalid.off"});
  EXPECT_EQ(read_ok, files - 1);
  EXPECT_EQ(with_faces, files - 2);
}

// --- Writers
// ---------------------------------------------------------------------------------------

SampleSet three_samples() {
  SampleSet s;
  s.positions = {{0, 0, 0}, {1.5, -2, 0.25}, {0.1, 0.2, 0.3}};
  s.normals = {{0, 0, 1}, {1, 0, 0}, {0, -1, 0}};
  s.classes = {VertexClass::Corner, VertexClass::Sharp, VertexClass::Smooth};
  s.radii = {0.5, 0.125, 1.0 / 3.0};
  return s;
}

std::string samples_header(const char* format, std::size_t n) {
  return "ply\nformat " + std::string(format) +
         " 1.0\ncomment generated by bluenoise\nelement vertex " + std::to_string(n) +
         "\nproperty float x\nproperty float y\nproperty float z\nproperty float nx\n"
         "property float ny\nproperty float nz\nproperty uchar class\nproperty float radius\n"
         "end_header\n";
}

TEST(MeshIoWrite, SamplesBinaryPlyHeaderAndSizeAreExact) {
  const SampleSet s = three_samples();
  const std::string bytes = samples_ply_bytes(s, PlyEncoding::BinaryLittleEndian);
  const std::string header = samples_header("binary_little_endian", 3);
  ASSERT_EQ(bytes.substr(0, header.size()), header);
  ASSERT_EQ(bytes.size(), header.size() + 3 * 29);  // 6 floats + 1 uchar + 1 float per sample
  EXPECT_EQ(bytes, samples_ply_bytes(s, PlyEncoding::BinaryLittleEndian));  // deterministic
  // Second sample, decoded by hand.
  const char* rec = bytes.data() + header.size() + 29;
  auto f32 = [](const char* p) {
    std::uint32_t bits = 0;
    for (int i = 0; i < 4; ++i) bits |= std::uint32_t{static_cast<unsigned char>(p[i])} << (8 * i);
    return std::bit_cast<float>(bits);
  };
  EXPECT_EQ(f32(rec + 0), 1.5f);
  EXPECT_EQ(f32(rec + 4), -2.0f);
  EXPECT_EQ(f32(rec + 8), 0.25f);
  EXPECT_EQ(f32(rec + 12), 1.0f);
  EXPECT_EQ(rec[24], 1);  // Sharp
  EXPECT_EQ(f32(rec + 25), 0.125f);
  // Our own reader sees the positions.
  const auto back = read_mesh_from_memory(bytes, "samples.ply");
  ASSERT_EQ(back.mesh.positions.size(), 3u);
  EXPECT_EQ(back.mesh.positions[1], Vec3(1.5, -2, 0.25));
}

TEST(MeshIoWrite, SamplesAsciiPlyRoundTripsFloats) {
  const SampleSet s = three_samples();
  const std::string bytes = samples_ply_bytes(s, PlyEncoding::Ascii);
  const std::string header = samples_header("ascii", 3);
  ASSERT_EQ(bytes.substr(0, header.size()), header);
  std::istringstream body(bytes.substr(header.size()));
  for (std::size_t i = 0; i < 3; ++i) {
    float x, y, z, nx, ny, nz, r;
    int cls;
    ASSERT_TRUE(body >> x >> y >> z >> nx >> ny >> nz >> cls >> r);
    EXPECT_EQ(x, static_cast<float>(s.positions[i].x()));
    EXPECT_EQ(y, static_cast<float>(s.positions[i].y()));
    EXPECT_EQ(z, static_cast<float>(s.positions[i].z()));
    EXPECT_EQ(nz, static_cast<float>(s.normals[i].z()));
    EXPECT_EQ(cls, static_cast<int>(s.classes[i]));
    EXPECT_EQ(r, static_cast<float>(s.radii[i]));
  }
  std::string rest;
  EXPECT_FALSE(body >> rest);
  EXPECT_EQ(samples_ply_bytes(SampleSet{}, PlyEncoding::Ascii), samples_header("ascii", 0));
}

TEST(MeshIoWrite, WriteSamplesPlyWritesTheSameBytes) {
  TempDir dir;
  const SampleSet s = three_samples();
  for (PlyEncoding e : {PlyEncoding::BinaryLittleEndian, PlyEncoding::Ascii}) {
    write_samples_ply(dir / "s.ply", s, e);
    EXPECT_EQ(slurp(dir / "s.ply"), samples_ply_bytes(s, e));
  }
}

TEST(MeshIoWrite, MeshRoundTripsInEveryFormat) {
  TempDir dir;
  const TriangleMesh mesh = octahedron();
  const std::vector<std::pair<std::string, PlyEncoding>> outputs = {
      {"m.ply", PlyEncoding::BinaryLittleEndian},
      {"m_ascii.ply", PlyEncoding::Ascii},
      {"m.obj", PlyEncoding::BinaryLittleEndian},
      {"m.off", PlyEncoding::BinaryLittleEndian}};
  for (const auto& [file, encoding] : outputs) {
    SCOPED_TRACE(file);
    write_mesh(dir / file, mesh, nullptr, encoding);
    const LoadedMesh back = read_mesh(dir / file);
    expect_same_mesh(back.mesh, mesh);
  }
  // Doubles survive OBJ and OFF exactly (shortest round-trip text).
  TriangleMesh precise = mesh;
  precise.positions[0] = Vec3(0.1, 1.0 / 3.0, -1e-300);
  precise.positions[1] = Vec3(123456789.123456789, -0.0, 2.5e17);
  for (const char* file : {"p.obj", "p.off"}) {
    write_mesh(dir / file, precise);
    expect_same_mesh(read_mesh(dir / file).mesh, precise);
  }
}

TEST(MeshIoWrite, MeshPlyWithSampleAttributes) {
  TempDir dir;
  const TriangleMesh mesh = octahedron();
  SampleSet s;
  s.positions = mesh.positions;
  s.normals.assign(mesh.positions.size(), Vec3(0, 0, 1));
  s.classes.assign(mesh.positions.size(), VertexClass::Smooth);
  s.radii.assign(mesh.positions.size(), 0.25);
  write_mesh(dir / "remesh.ply", mesh, &s);
  const std::string bytes = slurp(dir / "remesh.ply");
  const std::string header =
      "ply\nformat binary_little_endian 1.0\ncomment generated by bluenoise\nelement vertex 6\n"
      "property float x\nproperty float y\nproperty float z\nproperty float nx\nproperty float ny\n"
      "property float nz\nproperty uchar class\nproperty float radius\nelement face 8\n"
      "property list uchar int vertex_indices\nend_header\n";
  ASSERT_EQ(bytes.substr(0, header.size()), header);
  EXPECT_EQ(bytes.size(), header.size() + 6 * 29 + 8 * 13);
  expect_same_mesh(read_mesh(dir / "remesh.ply").mesh, mesh);

  SampleSet wrong = s;
  wrong.positions.pop_back();
  EXPECT_THROW(write_mesh(dir / "bad.ply", mesh, &wrong), Error);
}

TEST(MeshIoWrite, WriteErrorsHaveTheirCodes) {
  TempDir dir;
  const TriangleMesh mesh = octahedron();
  try {
    write_mesh(dir / "m.stl", mesh);
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ErrorCode::CannotCreateOutput);
    EXPECT_NE(std::string(e.what()).find("unsupported"), std::string::npos) << e.what();
  }
  const fs::path nowhere = dir / "no_such_dir" / "m.ply";
  try {
    write_mesh(nowhere, mesh);
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ErrorCode::CannotCreateOutput);
    EXPECT_NE(std::string(e.what()).find(nowhere.string()), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("No such file or directory"), std::string::npos);
  }
  if (fs::exists("/dev/full")) {  // every write fails with ENOSPC: a retryable error
    try {
      write_samples_ply("/dev/full", three_samples());
      FAIL() << "no error";
    } catch (const Error& e) {
      EXPECT_EQ(e.code(), ErrorCode::Temporary) << e.what();
    }
    EXPECT_TRUE(fs::exists("/dev/full"));
  }
}

// A job's input may be a hard link to a file its submitter must not read: the reader's messages
// name the file, the line and what was expected, and quote nothing of the content.
TEST(MeshIoErrors, MessagesQuoteNothingFromTheFile) {
  const std::string ply_head =
      "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\n"
      "property float y\nproperty float z\nelement face 1\n"
      "property list uchar int vertex_indices\nend_header\n";
  const std::vector<std::pair<std::string, std::string>> inputs = {
      {"root:x:0:0:SECRET:/root:/bin/bash\nline two\n", "passwd.off"},
      {"OFF\nSECRET 1 0\n", "count.off"},
      {"OFF\n3 1 0\n0 0 0\n1 0 SECRET\n0 1 0\n3 0 1 2\n", "coordinate.off"},
      {"OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 SECRET\n", "index.off"},
      {"v 0 0 0\nv 1 0 SECRET\nv 0 1 0\nf 1 2 3\n", "coordinate.obj"},
      {"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 SECRET\n", "index.obj"},
      {"ply\nformat SECRET 1.0\nend_header\n", "format.ply"},
      {"ply\nformat ascii 1.0\nSECRET x\nend_header\n", "keyword.ply"},
      {"ply\nformat ascii 1.0\nelement vertex 1\nproperty SECRET x\nend_header\n1\n", "type.ply"},
      {ply_head + "0 0 0\n1 0 0\n0 1 SECRET\n3 0 1 2\n", "body.ply"},
      {"solid x\nSECRET\nendsolid x\n", "record.stl"},
      {"solid x\nfacet normal 0 0 1\nouter loop\nvertex 0 0 SECRET\n", "vertex.stl"},
  };
  for (const auto& [bytes, name] : inputs) {
    const std::string message = expect_invalid(bytes, name);
    EXPECT_EQ(message.find("SECRET"), std::string::npos) << message;
    EXPECT_EQ(message.find("root:x"), std::string::npos) << message;
  }
}

}  // namespace
}  // namespace bluenoise
