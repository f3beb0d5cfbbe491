// SPDX-License-Identifier: MIT
// The real meshes of ../shared/meshes: every file samples or fails cleanly; the paper's three
// meshes meet the count targets.
#include <gtest/gtest.h>

#include <algorithm>
#include <set>

#include "bluenoise/pipeline.h"
#include "cli_runner.h"
#include "test_support.h"

namespace bluenoise::testing {
namespace {

std::vector<std::filesystem::path> mesh_files() {
  std::vector<std::filesystem::path> files;
  for (const auto& entry : std::filesystem::directory_iterator(shared_mesh_dir())) {
    static const std::set<std::string> kMeshExtensions = {".off", ".obj", ".ply", ".stl"};
    if (entry.is_regular_file() && kMeshExtensions.count(entry.path().extension().string()))
      files.push_back(entry.path());
  }
  std::sort(files.begin(), files.end());
  return files;
}

/// Number of vertices declared in a PLY header (0 when there is none).
std::size_t ply_vertex_count(const std::string& bytes) {
  const auto at = bytes.find("element vertex ");
  return at == std::string::npos ? 0 : std::stoul(bytes.substr(at + 15));
}

TEST(SharedMeshes, EveryFileSamplesOrFailsWithAClearMessage) {
  BLUENOISE_REQUIRE_SHARED_MESHES();
  const auto dir = fresh_temp_dir("walk");
  const auto files = mesh_files();
  ASSERT_GE(files.size(), 20u);
  std::size_t succeeded = 0;
  for (const auto& file : files) {
    const auto out = dir / (file.stem().string() + ".ply");
    const auto r = run_bluenoise("sample " + quoted(file) + " -n 500 -o " + quoted(out), 300);
    SCOPED_TRACE(file.filename().string() + ": exit " + std::to_string(r.exit_code) + "\n" +
                 r.stderr_text);
    if (r.exit_code == 0) {
      ++succeeded;
      const std::string ply = read_file(out);
      EXPECT_GT(ply_vertex_count(ply), 0u) << "empty output";
    } else {
      EXPECT_TRUE(r.exit_code == 65 || r.exit_code == 66) << "not a clean failure";
      EXPECT_NE(r.stderr_text.find(file.filename().string()), std::string::npos)
          << "the message must name the file";
      EXPECT_FALSE(std::filesystem::exists(out)) << "a failed run must not leave an output";
    }
  }
  // Only the files that hold nothing to sample may fail.
  EXPECT_GE(succeeded + 3, files.size());
  std::filesystem::remove_all(dir);
}

struct PaperMesh {
  const char* file;
};
const PaperMesh kPaperMeshes[] = {{"fandisk.obj"}, {"rocker-arm.obj"}, {"socket.off"}};

TEST(SharedMeshes, ApproximateCountWithinFifteenPercentOnThePaperMeshes) {
  BLUENOISE_REQUIRE_SHARED_MESHES();
  for (const auto& mesh : kPaperMeshes) {
    PipelineOptions options;
    options.sampling.target_samples = 1000;
    const auto r = sample_file(shared_mesh(mesh.file), options);
    EXPECT_GE(r.samples.size(), 850u) << mesh.file;
    EXPECT_LE(r.samples.size(), 1150u) << mesh.file;
    // Every corner vertex of M_sub is a sample (corners are thrown first).
    EXPECT_EQ(r.report.sample_classes[0], r.report.vertex_classes[0]) << mesh.file;
  }
}

TEST(SharedMeshes, ExactCountOnThePaperMeshes) {
  BLUENOISE_REQUIRE_SHARED_MESHES();
  for (const auto& mesh : kPaperMeshes) {
    for (std::size_t n : {100u, 1000u, 10000u}) {
      PipelineOptions options;
      options.sampling.target_samples = n;
      options.sampling.count = CountMode::Exact;
      const auto r = sample_file(shared_mesh(mesh.file), options);
      EXPECT_EQ(r.samples.size(), n) << mesh.file;
    }
  }
}

}  // namespace
}  // namespace bluenoise::testing
