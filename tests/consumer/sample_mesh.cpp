// SPDX-License-Identifier: MIT
// sample_mesh INPUT N SEED OUT.ply: what `bluenoise sample INPUT -n N --seed SEED -o OUT.ply`
// does, through the installed library (find_package(bluenoise), bluenoise::core).
#include <bluenoise/errors.h>
#include <bluenoise/mesh_io.h>
#include <bluenoise/pipeline.h>

#include <cstdio>
#include <string>

int main(int argc, char** argv) {
  if (argc != 5) {
    std::fprintf(stderr, "usage: sample_mesh INPUT N SEED OUT.ply\n");
    return 64;
  }
  try {
    bluenoise::PipelineOptions options;
    options.sampling.target_samples = std::stoul(argv[2]);
    options.sampling.seed = std::stoull(argv[3]);
    const bluenoise::PipelineResult result = bluenoise::sample_file(argv[1], options);
    bluenoise::write_samples_ply(argv[4], result.samples);
    std::printf("%zu samples (%zu corner, %zu sharp, %zu smooth)\n", result.samples.size(),
                result.report.sample_classes[0], result.report.sample_classes[1],
                result.report.sample_classes[2]);
    return 0;
  } catch (const bluenoise::Error& e) {
    std::fprintf(stderr, "%s\n", e.what());
    return e.exit_code();
  }
}
