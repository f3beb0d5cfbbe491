// SPDX-License-Identifier: MIT
// The remesh written by `bluenoise sample --mesh-out` has the topology of its input, counted
// here without the library: a small OFF parser of the written file, V - E + F, boundary loops
// and connected components, genus = (2C - b - chi) / 2. The truths are the known genus of the
// generated shapes (cube 0, torus 1, plate with k holes k: README "Command line") and of the
// shared meshes as ../shared/meshes/SOURCES.md states it; several seeds each.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdint>
#include <map>
#include <numeric>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include "cli_runner.h"
#include "test_support.h"

namespace bluenoise::testing {
namespace {

struct Counts {
  long vertices = 0;  // referenced vertices
  long edges = 0;
  long faces = 0;
  long boundary_loops = 0;
  long components = 0;
  long overfull_edges = 0;  // edges with more than two faces: the formula below is then void
  [[nodiscard]] long euler() const { return vertices - edges + faces; }
  [[nodiscard]] long genus() const { return (2 * components - boundary_loops - euler()) / 2; }
};

struct UnionFind {
  std::vector<std::size_t> parent;
  explicit UnionFind(std::size_t n) : parent(n) { std::iota(parent.begin(), parent.end(), 0); }
  std::size_t find(std::size_t x) {
    while (parent[x] != x) x = parent[x] = parent[parent[x]];
    return x;
  }
  void join(std::size_t a, std::size_t b) { parent[find(a)] = find(b); }
};

/// Counts of an ASCII OFF file of triangles ("OFF", "V F E", V lines "x y z", F lines "3 a b c").
Counts off_counts(const std::string& text) {
  std::istringstream in(text);
  std::string magic;
  long nv = 0, nf = 0, ne = 0;
  in >> magic >> nv >> nf >> ne;
  EXPECT_EQ(magic, "OFF");
  EXPECT_GT(nf, 0);
  for (long i = 0; i < nv; ++i) {
    double x = 0, y = 0, z = 0;
    in >> x >> y >> z;
  }
  std::vector<std::array<long, 3>> faces(static_cast<std::size_t>(nf));
  for (auto& f : faces) {
    int corners = 0;
    in >> corners >> f[0] >> f[1] >> f[2];
    EXPECT_EQ(corners, 3);
    for (long v : f) EXPECT_TRUE(v >= 0 && v < nv) << v;
  }
  EXPECT_FALSE(in.fail()) << "truncated OFF";
  Counts c;
  c.faces = nf;
  std::map<std::pair<long, long>, int> edge_faces;
  std::vector<bool> referenced(static_cast<std::size_t>(nv), false);
  UnionFind faces_joined(static_cast<std::size_t>(nv));
  for (const auto& f : faces) {
    for (int k = 0; k < 3; ++k) {
      const long a = f[k], b = f[(k + 1) % 3];
      ++edge_faces[{std::min(a, b), std::max(a, b)}];
      referenced[static_cast<std::size_t>(a)] = true;
      faces_joined.join(static_cast<std::size_t>(a), static_cast<std::size_t>(b));
    }
  }
  c.vertices = std::count(referenced.begin(), referenced.end(), true);
  c.edges = static_cast<long>(edge_faces.size());
  UnionFind boundary(static_cast<std::size_t>(nv));
  std::vector<bool> on_boundary(static_cast<std::size_t>(nv), false);
  for (const auto& [edge, count] : edge_faces) {
    if (count > 2) ++c.overfull_edges;
    if (count != 1) continue;
    boundary.join(static_cast<std::size_t>(edge.first), static_cast<std::size_t>(edge.second));
    on_boundary[static_cast<std::size_t>(edge.first)] = true;
    on_boundary[static_cast<std::size_t>(edge.second)] = true;
  }
  for (std::size_t v = 0; v < referenced.size(); ++v) {
    if (referenced[v] && faces_joined.find(v) == v) ++c.components;
    if (on_boundary[v] && boundary.find(v) == v) ++c.boundary_loops;
  }
  return c;
}

struct Expected {
  long genus, boundary_loops, components;
};

void expect_remesh_topology(const std::filesystem::path& input, const Expected& want,
                            const std::filesystem::path& dir, int samples, int seed) {
  SCOPED_TRACE(input.filename().string() + " seed " + std::to_string(seed));
  const auto remesh =
      dir / ("remesh-" + input.stem().string() + "-" + std::to_string(seed) + ".off");
  const auto r = run_bluenoise("sample " + quoted(input) + " -n " + std::to_string(samples) +
                               " --seed " + std::to_string(seed) + " -o " +
                               quoted(dir / "samples.ply") + " --mesh-out " + quoted(remesh));
  ASSERT_EQ(r.exit_code, 0) << r.stderr_text;
  const Counts c = off_counts(read_file(remesh));
  EXPECT_EQ(c.overfull_edges, 0);
  EXPECT_GT(c.vertices, samples / 2);
  EXPECT_EQ(c.components, want.components);
  EXPECT_EQ(c.boundary_loops, want.boundary_loops);
  EXPECT_EQ(c.genus(), want.genus)
      << "V " << c.vertices << " E " << c.edges << " F " << c.faces << " chi " << c.euler();
}

class RemeshTopology : public ::testing::Test {
 protected:
  void SetUp() override { dir_ = fresh_temp_dir("remesh-topology"); }
  void TearDown() override { std::filesystem::remove_all(dir_); }
  std::filesystem::path generated(const std::string& shape) {
    const auto path = dir_ / (shape + ".off");
    EXPECT_EQ(run_bluenoise("generate " + shape + " -o " + quoted(path)).exit_code, 0);
    return path;
  }
  std::filesystem::path dir_;
};

TEST_F(RemeshTopology, TheCounterAgreesWithTheGeneratedInputsThemselves) {
  // The parser and the formula, checked on the inputs before they judge the remeshes.
  EXPECT_EQ(off_counts(read_file(generated("cube"))).genus(), 0);
  EXPECT_EQ(off_counts(read_file(generated("torus"))).genus(), 1);
  EXPECT_EQ(off_counts(read_file(generated("plate5"))).genus(), 5);
  // A lone triangle: a disk (chi 1, one boundary loop, genus 0).
  const Counts tri = off_counts("OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n");
  EXPECT_EQ(tri.euler(), 1);
  EXPECT_EQ(tri.boundary_loops, 1);
  EXPECT_EQ(tri.genus(), 0);
  // Two triangles sharing only a vertex: still one component.
  const Counts bow =
      off_counts("OFF\n5 2 0\n0 0 0\n1 0 0\n0 1 0\n-1 0 0\n0 -1 0\n3 0 1 2\n3 0 3 4\n");
  EXPECT_EQ(bow.components, 1);
  EXPECT_EQ(bow.edges, 6);
}

TEST_F(RemeshTopology, GeneratedShapesKeepTheirGenusOnSeveralSeeds) {
  const std::pair<const char*, long> shapes[] = {
      {"cube", 0}, {"torus", 1}, {"plate2", 2}, {"plate5", 5}};
  for (const auto& [shape, genus] : shapes) {
    const auto input = generated(shape);
    for (const int seed : {1, 2, 3}) expect_remesh_topology(input, {genus, 0, 1}, dir_, 1200, seed);
  }
}

TEST_F(RemeshTopology, SharedMeshesKeepTheGenusSourcesMdStates) {
  BLUENOISE_REQUIRE_SHARED_MESHES();
  struct Case {
    const char* file;
    Expected want;  // genus, boundary loops, components (../shared/meshes/SOURCES.md)
  };
  const Case cases[] = {
      {"fandisk.obj", {0, 0, 1}},   {"rocker-arm.obj", {1, 0, 1}}, {"socket.off", {7, 0, 1}},
      {"eight.off", {2, 0, 1}},     {"3holes.off", {3, 0, 1}},     {"bunny.off", {0, 0, 1}},
      {"camelhead.off", {0, 1, 1}},
  };
  for (const Case& c : cases)
    for (const int seed : {1, 2})
      expect_remesh_topology(shared_mesh(c.file), c.want, dir_, 1200, seed);
}

}  // namespace
}  // namespace bluenoise::testing
