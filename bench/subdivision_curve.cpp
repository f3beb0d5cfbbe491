// SPDX-License-Identifier: MIT
// The quality-vs-cost curve behind `subdivision = auto`: for each h_sub / R_min fraction, the
// M_sub size, the stage times and the sample quality (relative radius, corners, feature gap).
// Usage: bluenoise-subdivision-curve MESHES_DIR [N] [runs]
#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <string>
#include <vector>

#include "bluenoise/analysis.h"
#include "bluenoise/mesh_io.h"
#include "bluenoise/mesh_repair.h"
#include "bluenoise/pipeline.h"
#include "bluenoise/shapes.h"

namespace {

using namespace bluenoise;

struct Case {
  std::string name;
  TriangleMesh mesh;
  FeatureMode features;
};

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2) {
    std::fprintf(stderr, "usage: %s MESHES_DIR [N] [runs]\n", argv[0]);
    return 64;
  }
  const std::filesystem::path dir = argv[1];
  const std::size_t n = argc > 2 ? std::stoul(argv[2]) : 1000;
  const int runs = argc > 3 ? std::stoi(argv[3]) : 3;
  std::vector<Case> cases;
  cases.push_back({"sphere (uniform)", make_icosphere(3), FeatureMode::Uniform});
  for (const char* file : {"fandisk.obj", "socket.off"})
    cases.push_back(
        {file, repair_mesh(read_mesh(dir / file).mesh, file).mesh, FeatureMode::Classify});

  std::printf(
      "| mesh | h_sub/R_min | M_sub V | V/N | subdivide ms | classify ms | sample ms | "
      "count/N | rho geodesic | rho euclidean | min d/max(R) | corners hit | "
      "max feature gap |\n|---|---|---|---|---|---|---|---|---|---|---|---|---|\n");
  for (const Case& c : cases) {
    for (double fraction : {0.25, 0.35, 0.5, 0.7, 1.0, 1.4, 2.0}) {
      std::vector<double> sub_ms, cls_ms, smp_ms;
      PipelineResult last;
      for (int run = 0; run < runs; ++run) {
        PipelineOptions options;
        options.sampling.target_samples = n;
        options.sampling.seed = static_cast<std::uint64_t>(run);
        options.features = c.features;
        options.auto_edge_fraction = fraction;
        last = sample_mesh(c.mesh, options);
        sub_ms.push_back(last.report.timings.subdivide);
        cls_ms.push_back(last.report.timings.classify);
        smp_ms.push_back(last.report.timings.sample);
      }
      const QualityReport q =
          analyze_samples(c.mesh, last.samples.positions, &last.samples.radii, {});
      std::printf(
          "| %s | %.2f | %zu | %.1f | %.1f | %.1f | %.1f | %.3f | %.3f | %.3f | %.3f | "
          "%zu/%zu | %.2f |\n",
          c.name.c_str(), fraction, last.report.subdivided_vertices,
          double(last.report.subdivided_vertices) / double(n), median(sub_ms), median(cls_ms),
          median(smp_ms), double(last.samples.size()) / double(n), q.rho_geodesic, q.rho_euclidean,
          q.radius_ratio_min.value_or(0.0), q.corners_hit, q.corners, q.feature_gap_max);
      std::fflush(stdout);
    }
  }
  return 0;
}
