// SPDX-License-Identifier: MIT
// The quality-vs-cost curve behind `subdivision = auto`: for each h_sub / R_min fraction, the
// M_sub size, the stage times (ms and in full Dijkstra sweeps over the same M_sub), and the
// sample quality (relative radius, smallest d / max(R), corners, crease gap). One CSV row per
// (mesh, fraction); bench/run_subdivision_curve.sh turns it into
// bench/results/subdivision_curve.md.
// Usage: bluenoise-subdivision-curve MESHES_DIR [N] [runs] [fractions, comma-separated]
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <sstream>
#include <string>
#include <vector>

#include "bluenoise/analysis.h"
#include "bluenoise/geodesic.h"
#include "bluenoise/mesh_io.h"
#include "bluenoise/mesh_repair.h"
#include "bluenoise/mesh_topology.h"
#include "bluenoise/pipeline.h"
#include "bluenoise/shapes.h"
#include "bluenoise/subdivision.h"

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

double ms_since(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start)
      .count();
}

/// Floor and region costs on the M_sub of these options: one full Dijkstra sweep (binary heap),
/// and the mean time of one conflict region of radius 2 R_min (surface ball, Dijkstra, FMM).
struct Floor {
  double sweep_ms = 0, ball_us = 0, dijkstra_us = 0, fmm_us = 0;
};

Floor measure_floor(const TriangleMesh& input, const PipelineOptions& options, double r_min) {
  const TriangleMesh sub =
      subdivide_midpoint(input, {.mode = SubdivisionMode::Auto,
                                 .max_edge_length = options.auto_edge_fraction * r_min})
          .mesh;
  const VertexAdjacency adjacency(sub);
  Floor floor;
  std::vector<double> sweeps;
  GeodesicSearch dijkstra(sub, adjacency, Geodesic::Dijkstra);
  GeodesicSearch fmm(sub, adjacency, Geodesic::Fmm);
  for (int k = 0; k < 3; ++k) {
    std::vector<double> field(sub.positions.size(), GeodesicSearch::kInfinity);
    const Index source[] = {0};
    const auto start = std::chrono::steady_clock::now();
    dijkstra.relax_field(source, field);
    sweeps.push_back(ms_since(start));
  }
  floor.sweep_ms = median(sweeps);
  const std::size_t probes = 400;
  const std::size_t step = std::max<std::size_t>(1, sub.positions.size() / probes);
  auto per_region = [&](auto&& region) {
    const auto start = std::chrono::steady_clock::now();
    std::size_t count = 0;
    for (std::size_t v = 0; v < sub.positions.size(); v += step, ++count)
      region(static_cast<Index>(v));
    return 1000.0 * ms_since(start) / static_cast<double>(count);
  };
  const double radius = 2.0 * r_min;
  floor.ball_us = per_region([&](Index v) { dijkstra.ball(v, radius); });
  floor.dijkstra_us = per_region([&](Index v) { dijkstra.grow(v, radius); });
  floor.fmm_us = per_region([&](Index v) { fmm.grow(v, radius); });
  return floor;
}

std::vector<double> parse_fractions(const std::string& text) {
  std::vector<double> out;
  std::stringstream in(text);
  for (std::string item; std::getline(in, item, ',');) out.push_back(std::stod(item));
  return out;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2) {
    std::fprintf(stderr, "usage: %s MESHES_DIR [N] [runs] [fractions]\n", argv[0]);
    return 64;
  }
  const std::filesystem::path dir = argv[1];
  const std::size_t n = argc > 2 ? std::stoul(argv[2]) : 1000;
  const int runs = argc > 3 ? std::stoi(argv[3]) : 3;
  const std::vector<double> fractions =
      parse_fractions(argc > 4 ? argv[4] : "0.35,0.5,0.7,1.0,1.4,2.0");
  std::vector<Case> cases;
  cases.push_back({"icosphere (uniform)", make_icosphere(3), FeatureMode::Uniform});
  for (const char* file : {"fandisk.obj", "socket.off"})
    cases.push_back(
        {file, repair_mesh(read_mesh(dir / file).mesh, file).mesh, FeatureMode::Classify});

  std::printf(
      "mesh,n,fraction,msub_vertices,vertices_per_sample,subdivide_ms,classify_ms,sample_ms,"
      "sweep_ms,sample_sweeps,ball_us,dijkstra_us,fmm_us,count_per_n,rho_geodesic,"
      "rho_euclidean,radius_ratio_min,radius_violations,corners_hit,corners,feature_gap_max\n");
  for (const Case& c : cases) {
    for (double fraction : fractions) {
      std::vector<double> sub_ms, cls_ms, smp_ms, counts, rho_geo, rho_euc, ratio, gap;
      std::size_t violations = 0, hit = ~std::size_t{0};
      std::size_t corners = 0, vertices = 0;
      PipelineOptions options;
      for (int run = 0; run < runs; ++run) {
        options = {};
        options.sampling.target_samples = n;
        options.sampling.seed = static_cast<std::uint64_t>(run);
        options.features = c.features;
        options.auto_edge_fraction = fraction;
        const PipelineResult r = sample_mesh(c.mesh, options);
        sub_ms.push_back(r.report.timings.subdivide);
        cls_ms.push_back(r.report.timings.classify);
        smp_ms.push_back(r.report.timings.sample);
        counts.push_back(double(r.samples.size()) / double(n));
        vertices = r.report.subdivided_vertices;
        const QualityReport q = analyze_samples(c.mesh, r.samples.positions, &r.samples.radii, {});
        rho_geo.push_back(q.rho_geodesic);
        rho_euc.push_back(q.rho_euclidean);
        ratio.push_back(q.radius_ratio_min.value_or(0.0));
        gap.push_back(q.feature_gap_max);
        violations += q.radius_violations;
        hit = std::min(hit, q.corners_hit);
        corners = q.corners;
      }
      const double alpha =
          c.features == FeatureMode::Uniform ? kDefaultUniformAlpha : kDefaultAlpha;
      const double r_min = minimum_radius(surface_area(c.mesh), n, alpha);
      const Floor floor = measure_floor(c.mesh, options, r_min);
      std::printf(
          "%s,%zu,%.2f,%zu,%.1f,%.1f,%.1f,%.1f,%.2f,%.1f,%.1f,%.1f,%.1f,%.3f,%.4f,%.4f,%.4f,%zu,"
          "%zu,%zu,%.2f\n",
          c.name.c_str(), n, fraction, vertices, double(vertices) / double(n), median(sub_ms),
          median(cls_ms), median(smp_ms), floor.sweep_ms, median(smp_ms) / floor.sweep_ms,
          floor.ball_us, floor.dijkstra_us, floor.fmm_us, median(counts), median(rho_geo),
          median(rho_euc), *std::min_element(ratio.begin(), ratio.end()), violations, hit, corners,
          *std::max_element(gap.begin(), gap.end()));
      std::fflush(stdout);
    }
  }
  return 0;
}
