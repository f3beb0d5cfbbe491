// SPDX-License-Identifier: MIT
// The `bluenoise` command line as a user runs it: bytes, determinism and exit codes.
#include <gtest/gtest.h>

#include <fstream>
#include <nlohmann/json.hpp>

#include "bluenoise/analysis.h"
#include "bluenoise/mesh_io.h"
#include "bluenoise/pipeline.h"
#include "cli_runner.h"
#include "test_support.h"

namespace bluenoise::testing {
namespace {

class Cli : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fresh_temp_dir("cli");
    bracket_ = dir_ / "bracket.ply";
    ASSERT_EQ(run_bluenoise("generate bracket -o " + quoted(bracket_)).exit_code, 0);
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }
  std::string sample(const std::string& extra, const std::string& out_name) {
    const auto out = dir_ / out_name;
    const auto r =
        run_bluenoise("sample " + quoted(bracket_) + " -n 400 -o " + quoted(out) + " " + extra);
    EXPECT_EQ(r.exit_code, 0) << r.stderr_text;
    return read_file(out);
  }
  std::filesystem::path dir_, bracket_;
};

TEST_F(Cli, SameSeedGivesIdenticalBytesWhateverTheThreadCount) {
  const std::string a = sample("--seed 7 --threads 1", "a.ply");
  const std::string b = sample("--seed 7 --threads 2", "b.ply");
  const std::string c = sample("--seed 7", "c.ply");
  const std::string d = sample("--seed 8", "d.ply");
  ASSERT_FALSE(a.empty());
  EXPECT_EQ(a, b);
  EXPECT_EQ(a, c);
  EXPECT_NE(a, d);
}

TEST_F(Cli, SamplesPlyHasTheSpecifiedLayout) {
  const std::string ply = sample("--ascii", "ascii.ply");
  EXPECT_EQ(ply.rfind("ply\nformat ascii 1.0\n", 0), 0u);
  for (const char* line : {"property float x\n", "property float nx\n", "property uchar class\n",
                           "property float radius\n", "end_header\n"})
    EXPECT_NE(ply.find(line), std::string::npos) << line;
}

TEST_F(Cli, ReportJsonCarriesParametersCountsAndTimings) {
  const auto report = dir_ / "report.json";
  sample("--exact --report " + quoted(report), "exact.ply");
  const auto j = nlohmann::json::parse(read_file(report));
  EXPECT_EQ(j["samples"]["count"], 400);
  EXPECT_EQ(j["parameters"]["count"], "exact");
  EXPECT_EQ(j["parameters"]["geodesic"], "fmm");
  EXPECT_GT(j["subdivided"]["vertices"].get<int>(), j["input"]["vertices"].get<int>());
  for (const char* stage : {"load", "repair", "subdivide", "classify", "sample", "write"})
    EXPECT_GE(j["timings_ms"][stage].get<double>(), 0.0) << stage;
  EXPECT_GT(j["peak_rss_bytes"].get<double>(), 0.0);
  const auto& classes = j["samples"]["classes"];
  EXPECT_EQ(
      classes["corner"].get<int>() + classes["sharp"].get<int>() + classes["smooth"].get<int>(),
      400);
}

// The remesh (paper step 4, README "--mesh-out") through the command line: the remesh is written
// next to the samples, vertex i is sample i, it is closed with the input's genus, and the report
// describes it.
TEST_F(Cli, MeshOutWritesTheTriangulationOfTheSamplesAndTheReportDescribesIt) {
  const auto remesh = dir_ / "remesh.ply";
  const auto report = dir_ / "report.json";
  const std::string samples_bytes =
      sample("--seed 3 --mesh-out " + quoted(remesh) + " --report " + quoted(report), "s.ply");
  ASSERT_FALSE(samples_bytes.empty());
  const LoadedMesh out = read_mesh(remesh);
  const PointCloud samples = read_point_cloud_ply(dir_ / "s.ply");
  ASSERT_EQ(out.mesh.positions.size(), samples.positions.size());
  for (std::size_t i = 0; i < samples.positions.size(); ++i)
    ASSERT_LT((out.mesh.positions[i] - samples.positions[i]).norm(), 1e-5) << "vertex " << i;
  const TopologyStats input = topology_stats(read_mesh(bracket_).mesh);
  const TopologyStats t = topology_stats(out.mesh);
  EXPECT_EQ(t.boundary_loops, 0u);
  EXPECT_EQ(t.nonmanifold_edges, 0u);
  EXPECT_EQ(t.genus, input.genus);
  const std::string ply = read_file(remesh);
  for (const char* line : {"element face", "property uchar class", "property float radius"})
    EXPECT_NE(ply.find(line), std::string::npos) << line;

  const auto j = nlohmann::json::parse(read_file(report));
  ASSERT_TRUE(j["remesh"].is_object()) << j.dump(2);
  EXPECT_EQ(j["remesh"]["output"]["genus"], input.genus);
  EXPECT_EQ(j["remesh"]["input"]["genus"], input.genus);
  EXPECT_EQ(j["remesh"]["output"]["triangles"], out.mesh.triangles.size());
  EXPECT_EQ(j["remesh"]["meets_guarantees"], true);
  for (const char* key : {"quality_min", "quality_mean", "angle_min_deg", "angle_mean_deg",
                          "angle_below_30_percent", "hausdorff_percent"})
    EXPECT_TRUE(j["remesh"][key].is_number()) << key;
  EXPECT_GT(j["timings_ms"]["triangulate"].get<double>(), 0.0);
  EXPECT_TRUE(j["triangulation"].is_object());

  // The same samples as without --mesh-out: triangulating does not change the sampling.
  EXPECT_EQ(samples_bytes, sample("--seed 3", "plain.ply"));
  // OBJ and OFF by extension.
  for (const char* name : {"remesh.obj", "remesh.off"}) {
    sample("--seed 3 --mesh-out " + quoted(dir_ / name), "again.ply");
    EXPECT_EQ(read_mesh(dir_ / name).mesh.triangles.size(), out.mesh.triangles.size()) << name;
  }
}

TEST_F(Cli, RelaxMovesSmoothRemeshVerticesKeepsTheSamplesAndIsReported) {
  const auto plain = dir_ / "plain.json", relaxed = dir_ / "relaxed.json";
  const std::string samples_bytes = sample(
      "--seed 3 --mesh-out " + quoted(dir_ / "a.ply") + " --report " + quoted(plain), "sa.ply");
  EXPECT_EQ(samples_bytes, sample("--seed 3 --mesh-out " + quoted(dir_ / "b.ply") +
                                      " --relax 5 --report " + quoted(relaxed),
                                  "sb.ply"))
      << "--relax must not change the samples";
  const auto p = nlohmann::json::parse(read_file(plain));
  const auto r = nlohmann::json::parse(read_file(relaxed));
  EXPECT_EQ(p["triangulation"]["relax_iterations"], 0);
  EXPECT_EQ(p["triangulation"]["relaxed_vertices"], 0);
  EXPECT_EQ(r["triangulation"]["relax_iterations"], 5);
  EXPECT_GT(r["triangulation"]["relaxed_vertices"].get<int>(), 100);
  EXPECT_EQ(r["remesh"]["meets_guarantees"], true);
  EXPECT_GT(r["remesh"]["quality_mean"].get<double>(), p["remesh"]["quality_mean"].get<double>());
  const LoadedMesh a = read_mesh(dir_ / "a.ply"), b = read_mesh(dir_ / "b.ply");
  ASSERT_EQ(a.mesh.positions.size(), b.mesh.positions.size());
  EXPECT_NE(a.mesh.positions, b.mesh.positions);
}

TEST_F(Cli, RemeshQualityIsReportedAndRelaxesByDefault) {
  const auto report = dir_ / "quality.json";
  sample("--seed 3 --mesh-out " + quoted(dir_ / "q.ply") + " --remesh quality --report " +
             quoted(report),
         "sq.ply");
  const auto q = nlohmann::json::parse(read_file(report));
  EXPECT_EQ(q["triangulation"]["mode"], "quality");
  EXPECT_EQ(q["triangulation"]["relax_iterations"], kQualityRelaxIterations);
  EXPECT_EQ(q["remesh"]["meets_guarantees"], true);
  EXPECT_GT(q["triangulation"]["relaxed_vertices"].get<int>(), 100);
}

TEST_F(Cli, MeshOutErrorsAreUsageErrorsAndWriteNothing) {
  const auto out = dir_ / "x.ply";
  auto r = run_bluenoise("sample " + quoted(bracket_) + " -n 400 -o " + quoted(out) +
                         " --mesh-out " + quoted(dir_ / "remesh.stl"));
  EXPECT_EQ(r.exit_code, 64) << r.stderr_text;
  EXPECT_NE(r.stderr_text.find("remesh.stl"), std::string::npos) << r.stderr_text;
  r = run_bluenoise("sample " + quoted(bracket_) + " -n 400 -o " + quoted(out) + " --mesh-out " +
                    quoted(out));
  EXPECT_EQ(r.exit_code, 64) << r.stderr_text;
  EXPECT_FALSE(std::filesystem::exists(out));
  // Far too few samples for a genus-2 part: the remesh adds vertices where cells cannot close
  // (docs/remesh.md) and keeps the genus.
  r = run_bluenoise("sample " + quoted(bracket_) + " -n 4 -o " + quoted(out) + " --mesh-out " +
                    quoted(dir_ / "few.ply"));
  EXPECT_EQ(r.exit_code, 0) << r.stderr_text;
  const TopologyStats few = topology_stats(read_mesh(dir_ / "few.ply").mesh);
  EXPECT_EQ(few.genus, topology_stats(read_mesh(bracket_).mesh).genus);
  EXPECT_EQ(few.nonmanifold_edges, 0u);
  std::filesystem::remove(out);
  // --relax shapes the remesh: without --mesh-out it is a usage error, and so is K > 100.
  r = run_bluenoise("sample " + quoted(bracket_) + " -n 400 -o " + quoted(out) + " --relax 5");
  EXPECT_EQ(r.exit_code, 64) << r.stderr_text;
  EXPECT_NE(r.stderr_text.find("--mesh-out"), std::string::npos) << r.stderr_text;
  r = run_bluenoise("sample " + quoted(bracket_) + " -n 400 -o " + quoted(out) + " --mesh-out " +
                    quoted(dir_ / "remesh.ply") + " --relax 101");
  EXPECT_EQ(r.exit_code, 64) << r.stderr_text;
  r = run_bluenoise("sample " + quoted(bracket_) + " -n 400 -o " + quoted(out) +
                    " --remesh quality");
  EXPECT_EQ(r.exit_code, 64) << r.stderr_text;
  EXPECT_NE(r.stderr_text.find("--mesh-out"), std::string::npos) << r.stderr_text;
  EXPECT_FALSE(std::filesystem::exists(out));
}

TEST_F(Cli, ExitCodesFollowSysexits) {
  const auto out = quoted(dir_ / "x.ply");
  auto r = run_bluenoise("sample " + quoted(dir_ / "missing.off") + " -n 10 -o " + out);
  EXPECT_EQ(r.exit_code, 66);
  EXPECT_NE(r.stderr_text.find("missing.off"), std::string::npos) << r.stderr_text;

  const auto garbage = dir_ / "garbage.off";
  std::ofstream(garbage) << "OFF\n3 1 0\n0 0 0\n1 zero 0\n";
  r = run_bluenoise("sample " + quoted(garbage) + " -n 10 -o " + out);
  EXPECT_EQ(r.exit_code, 65);
  EXPECT_NE(r.stderr_text.find("garbage.off"), std::string::npos) << r.stderr_text;

  EXPECT_EQ(run_bluenoise("sample " + quoted(bracket_) + " -n 0 -o " + out).exit_code, 64);
  EXPECT_EQ(
      run_bluenoise("sample " + quoted(bracket_) + " -n 10 -o " + out + " --geodesic x").exit_code,
      64);
  EXPECT_EQ(run_bluenoise("sample " + quoted(bracket_) + " -n 10 -o " + out + " --bogus").exit_code,
            64);
  EXPECT_EQ(run_bluenoise("frobnicate").exit_code, 64);
  EXPECT_EQ(run_bluenoise("sample --help").exit_code, 0);
  r = run_bluenoise("sample " + quoted(bracket_) + " -n 10 -o " +
                    quoted(dir_ / "no" / "such" / "dir" / "x.ply"));
  EXPECT_EQ(r.exit_code, 73) << r.stderr_text;
}

}  // namespace
}  // namespace bluenoise::testing
