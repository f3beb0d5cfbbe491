// SPDX-License-Identifier: MIT
// Same input, parameters and seed give byte-identical samples and remesh whatever --threads is
// (README "Command line"): 1, 2, 3 and 8 threads, more threads than this machine has cores, on
// a CAD part with sharp features (FANDISK) and a smooth scan (bunny), through the CLI.
#include <gtest/gtest.h>

#include <cstdio>
#include <string>
#include <vector>

#include "bluenoise/service/sha256.h"
#include "cli_runner.h"
#include "test_support.h"

namespace bluenoise::testing {
namespace {

struct Run {
  std::string samples, remesh;
};

Run sample_with_threads(const std::filesystem::path& input, const std::filesystem::path& dir,
                        int threads, int seed) {
  const std::string tag = std::to_string(threads) + "-" + std::to_string(seed);
  const auto samples = dir / ("samples-" + tag + ".ply");
  const auto remesh = dir / ("remesh-" + tag + ".ply");
  const auto r = run_bluenoise("sample " + quoted(input) + " -n 1500 --seed " +
                               std::to_string(seed) + " --threads " + std::to_string(threads) +
                               " -o " + quoted(samples) + " --mesh-out " + quoted(remesh));
  EXPECT_EQ(r.exit_code, 0) << input << " --threads " << threads << ": " << r.stderr_text;
  return {read_file(samples), read_file(remesh)};
}

void expect_thread_count_does_not_change_bytes(const std::string& mesh_file) {
  const auto input = shared_mesh(mesh_file);
  const auto dir = fresh_temp_dir("determinism-" + mesh_file);
  const Run reference = sample_with_threads(input, dir, 1, 5);
  // Floor: a header-only or empty file would make every comparison trivially equal.
  ASSERT_GT(reference.samples.size(), 1000u * 25u) << "1500 samples of 25 bytes each expected";
  ASSERT_GT(reference.remesh.size(), reference.samples.size());
  const std::string samples_sha = service::sha256_hex(reference.samples);
  const std::string remesh_sha = service::sha256_hex(reference.remesh);
  std::printf("[ determinism ] %s: samples %s, remesh %s\n", mesh_file.c_str(), samples_sha.c_str(),
              remesh_sha.c_str());
  for (const int threads : {2, 3, 8}) {
    SCOPED_TRACE("--threads " + std::to_string(threads));
    const Run run = sample_with_threads(input, dir, threads, 5);
    EXPECT_EQ(service::sha256_hex(run.samples), samples_sha);
    EXPECT_EQ(service::sha256_hex(run.remesh), remesh_sha);
  }
  // The seed does reach the output, so equal digests above are not equal by construction.
  const Run other_seed = sample_with_threads(input, dir, 3, 6);
  EXPECT_NE(service::sha256_hex(other_seed.samples), samples_sha);
  std::filesystem::remove_all(dir);
}

TEST(Determinism, CadPartFandiskSameBytesAt1_2_3_8Threads) {
  BLUENOISE_REQUIRE_SHARED_MESHES();
  expect_thread_count_does_not_change_bytes("fandisk.obj");
}

TEST(Determinism, ScanBunnySameBytesAt1_2_3_8Threads) {
  BLUENOISE_REQUIRE_SHARED_MESHES();
  expect_thread_count_does_not_change_bytes("bunny.off");
}

}  // namespace
}  // namespace bluenoise::testing
