// SPDX-License-Identifier: MIT
// bluenoise-quality MESH POINTS.ply [--target N] [--geodesic fmm|dijkstra]: prints one JSON line
// with the quality measures of a point set on a mesh (ours or a peer tool's).
#include <CLI/CLI.hpp>
#include <chrono>
#include <cstdio>
#include <iostream>
#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>

#include "bench_main.h"
#include "bluenoise/analysis.h"
#include "bluenoise/errors.h"
#include "bluenoise/mesh_io.h"
#include "bluenoise/mesh_repair.h"
#include "bluenoise/service/report_json.h"  // quality_report_to_json: nulls for infinities

namespace {

int run(int argc, char** argv) {
  CLI::App app{"Quality measures of a point set on a mesh (one JSON line on stdout)",
               "bluenoise-quality"};
  std::string mesh_path, points_path;
  std::optional<std::size_t> target;
  bluenoise::QualityOptions options;
  bool ignore_radii = false;
  const std::map<std::string, bluenoise::Geodesic> geodesics{
      {"fmm", bluenoise::Geodesic::Fmm}, {"dijkstra", bluenoise::Geodesic::Dijkstra}};
  app.add_option("MESH", mesh_path, "input mesh (OFF, OBJ, PLY, STL); it is repaired first")
      ->required();
  app.add_option("POINTS", points_path, "point set as PLY (x, y, z; class and radius optional)")
      ->required();
  app.add_option("--target", target, "target count N: adds count_error = (count - N) / N")
      ->check(CLI::PositiveNumber);
  app.add_option("--geodesic", options.geodesic, "geodesic distance on M_ref")
      ->transform(CLI::CheckedTransformer(geodesics, CLI::ignore_case));
  app.add_option("--feature-angle", options.feature_angle_deg,
                 "dihedral angle (degrees) above which an edge is a crease")
      ->check(CLI::Range(0.0, 180.0));
  app.add_option("--edge-fraction", options.geodesic_edge_fraction,
                 "longest M_ref edge, as a fraction of the spacing")
      ->check(CLI::Range(1e-3, 1.0));
  app.add_option("--radius-tolerance", options.radius_tolerance,
                 "pairs closer than (1 - this) * max(R(s), R(t)) are violations")
      ->check(CLI::Range(0.0, 0.5));
  app.add_flag("--ignore-radii", ignore_radii, "do not use the PLY's radius property");
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int code = app.exit(e);
    return code == 0 ? 0 : 64;
  }

  using Clock = std::chrono::steady_clock;
  const auto t0 = Clock::now();
  const bluenoise::LoadedMesh loaded = bluenoise::read_mesh(mesh_path);
  const bluenoise::RepairResult repaired = bluenoise::repair_mesh(loaded.mesh, mesh_path);
  const bluenoise::PointCloud cloud = bluenoise::read_point_cloud_ply(points_path);
  const auto t1 = Clock::now();
  const std::vector<double>* radii = cloud.radii && !ignore_radii ? &*cloud.radii : nullptr;
  const bluenoise::QualityReport report =
      bluenoise::analyze_samples(repaired.mesh, cloud.positions, radii, options);
  const auto t2 = Clock::now();

  nlohmann::json out = {
      {"mesh", mesh_path},
      {"points", points_path},
      {"geodesic", options.geodesic == bluenoise::Geodesic::Fmm ? "fmm" : "dijkstra"},
      {"feature_angle_deg", options.feature_angle_deg},
      {"geodesic_edge_fraction", options.geodesic_edge_fraction},
      {"radius_tolerance", options.radius_tolerance},
      {"mesh_vertices", repaired.mesh.positions.size()},
      {"mesh_triangles", repaired.mesh.triangles.size()}};
  out.update(bluenoise::quality_report_to_json(report));
  if (target) {
    out["target"] = *target;
    out["count_error"] = (static_cast<double>(report.count) - static_cast<double>(*target)) /
                         static_cast<double>(*target);
  }
  const auto ms = [](auto d) { return std::chrono::duration<double, std::milli>(d).count(); };
  out["load_ms"] = ms(t1 - t0);
  out["analysis_ms"] = ms(t2 - t1);
  std::cout << out.dump() << '\n';
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  return bluenoise::bench::guarded_main("bluenoise-quality", run, argc, argv);
}
