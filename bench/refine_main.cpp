// SPDX-License-Identifier: MIT
// bluenoise-refine IN OUT K: reads and repairs IN, applies K uniform 1-to-4 midpoint subdivisions
// and writes OUT (format by extension; PLY is binary). Used to make large benchmark inputs
// (for example armadillo x4, x16 faces). Prints one JSON line with the sizes and times.
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <iostream>
#include <string>

#include "bench_main.h"
#include "bluenoise/errors.h"
#include "bluenoise/mesh_io.h"
#include "bluenoise/mesh_repair.h"
#include "bluenoise/subdivision.h"

namespace {

int run(int argc, char** argv) {
  if (argc != 4) {
    std::cerr << "usage: bluenoise-refine IN OUT K   (K >= 0 uniform 1-to-4 midpoint splits)\n";
    return 64;
  }
  const std::string in = argv[1];
  const std::string out = argv[2];
  char* end = nullptr;
  const long k = std::strtol(argv[3], &end, 10);
  if (end == argv[3] || *end != '\0' || k < 0 || k > 12) {
    std::cerr << "bluenoise-refine: K must be an integer in [0, 12], got '" << argv[3] << "'\n";
    return 64;
  }

  using Clock = std::chrono::steady_clock;
  const auto ms = [](auto d) { return std::chrono::duration<double, std::milli>(d).count(); };
  const auto t0 = Clock::now();
  const bluenoise::LoadedMesh loaded = bluenoise::read_mesh(in);
  const bluenoise::RepairResult repaired = bluenoise::repair_mesh(loaded.mesh, in);
  const auto t1 = Clock::now();

  bluenoise::SubdivisionOptions options;
  options.mode = bluenoise::SubdivisionMode::Uniform;
  options.levels = static_cast<int>(k);
  options.max_vertices = 400'000'000;
  const bluenoise::SubdividedMesh sub = bluenoise::subdivide_midpoint(repaired.mesh, options);
  const auto t2 = Clock::now();

  bluenoise::write_mesh(out, sub.mesh);
  const auto t3 = Clock::now();

  std::printf(
      "{\"input\":\"%s\",\"output\":\"%s\",\"levels\":%ld,\"input_vertices\":%zu,"
      "\"input_triangles\":%zu,\"output_vertices\":%zu,\"output_triangles\":%zu,"
      "\"load_repair_ms\":%.1f,\"subdivide_ms\":%.1f,\"write_ms\":%.1f}\n",
      in.c_str(), out.c_str(), k, repaired.mesh.positions.size(), repaired.mesh.triangles.size(),
      sub.mesh.positions.size(), sub.mesh.triangles.size(), ms(t1 - t0), ms(t2 - t1), ms(t3 - t2));
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  return bluenoise::bench::guarded_main("bluenoise-refine", run, argc, argv);
}
