// SPDX-License-Identifier: MIT
// bluenoise-remesh: one JSON line on stdout.
//   bluenoise-remesh sample INPUT -n N [-o REMESH.off] [--seed S] [--threads T]
//       samples + triangulates INPUT (sample_file with triangulate = true): stage times,
//       triangulation counts and the remesh measures.
//   bluenoise-remesh measure INPUT REMESH
//       measure_remesh(repaired INPUT, REMESH): the same measures for any remesh (CGAL's).
//   bluenoise-remesh repair INPUT OUT
//       writes the repaired INPUT (what the sampler sees), for the peer tools.
#include <oneapi/tbb/global_control.h>

#include <CLI/CLI.hpp>
#include <cmath>
#include <cstdio>
#include <exception>
#include <iostream>
#include <nlohmann/json.hpp>
#include <string>

#include "bluenoise/errors.h"
#include "bluenoise/mesh_io.h"
#include "bluenoise/mesh_repair.h"
#include "bluenoise/pipeline.h"
#include "bluenoise/triangulation.h"

namespace {

nlohmann::json topology(const bluenoise::TopologyStats& s) {
  return {{"V", s.vertices},
          {"E", s.edges},
          {"F", s.faces},
          {"boundary_loops", s.boundary_loops},
          {"components", s.components},
          {"euler", s.euler_characteristic},
          {"genus", s.genus},
          {"nonmanifold_edges", s.nonmanifold_edges}};
}

nlohmann::json to_json(const bluenoise::RemeshQuality& q) {
  return {{"input", topology(q.input)},
          {"output", topology(q.output)},
          {"meets_guarantees", q.meets_guarantees()},
          {"nonmanifold_vertices", q.nonmanifold_vertices},
          {"inconsistent_edges", q.inconsistent_edges},
          {"duplicate_triangles", q.duplicate_triangles},
          {"degenerate_triangles", q.degenerate_triangles},
          {"orientation_agreement", q.orientation_agreement},
          {"quality_min", q.quality_min},
          {"quality_mean", q.quality_mean},
          {"angle_min_deg", q.angle_min_deg},
          {"angle_mean_deg", q.angle_mean_deg},
          {"angle_below_30_percent", q.angle_below_30_percent},
          {"hausdorff_percent", q.hausdorff_percent},
          {"hausdorff_to_input_percent", q.hausdorff_to_input_percent},
          {"hausdorff_to_remesh_percent", q.hausdorff_to_remesh_percent},
          {"mean_distance_percent", q.mean_distance_percent},
          {"hausdorff_points", q.hausdorff_points}};
}

int run(int argc, char** argv) {
  CLI::App app{"Remesh (sample + triangulate) and remesh measures, one JSON line on stdout",
               "bluenoise-remesh"};
  app.require_subcommand(1);
  std::string input, remesh_path, out;
  std::size_t n = 1000;
  std::uint64_t seed = 0;
  int threads = 2;
  auto* sample = app.add_subcommand("sample", "sample and triangulate INPUT");
  sample->add_option("input", input)->required();
  sample->add_option("-n", n, "target sample count");
  sample->add_option("-o", out, "write the remesh (OFF/OBJ/PLY by extension)");
  sample->add_option("--seed", seed);
  sample->add_option("--threads", threads);
  double flip_dihedral = bluenoise::TriangulationOptions{}.max_flip_dihedral_deg;
  sample->add_option("--flip-dihedral", flip_dihedral,
                     "TriangulationOptions::max_flip_dihedral_deg");
  int relax = 0;
  sample->add_option("--relax", relax, "TriangulationOptions::relax_iterations");
  auto* measure = app.add_subcommand("measure", "measure REMESH against INPUT");
  measure->add_option("input", input)->required();
  measure->add_option("remesh", remesh_path)->required();
  auto* repair = app.add_subcommand("repair", "write the repaired INPUT (what the sampler sees)");
  repair->add_option("input", input)->required();
  repair->add_option("output", out)->required();
  CLI11_PARSE(app, argc, argv);
  tbb::global_control control(tbb::global_control::max_allowed_parallelism,
                              static_cast<std::size_t>(std::max(1, threads)));
  nlohmann::json j;
  if (*sample) {
    bluenoise::PipelineOptions options;
    options.sampling.target_samples = n;
    options.sampling.seed = seed;
    options.triangulate = true;
    options.triangulation.max_flip_dihedral_deg = flip_dihedral;
    options.triangulation.relax_iterations = relax;
    const auto r = bluenoise::sample_file(input, options);
    const auto& t = r.report.timings;
    j = to_json(*r.report.remesh);
    j["mode"] = "ours";
    j["samples"] = r.samples.size();
    j["subdivided_vertices"] = r.report.subdivided_vertices;
    j["ms"] = {{"subdivide", t.subdivide},
               {"classify", t.classify},
               {"sample", t.sample},
               {"triangulate", t.triangulate},
               {"measure", r.report.remesh_measure_ms}};
    const auto& s = *r.report.triangulation;
    j["triangulation"] = {{"refinements", s.refinements},
                          {"flap_splits", s.flap_splits},
                          {"merged_duplicates", s.merged_duplicates},
                          {"pillows_removed", s.pillows_removed},
                          {"orphans_inserted", s.orphans_inserted},
                          {"edges_unzipped", s.edges_unzipped},
                          {"crease_cuts", s.crease_cuts},
                          {"flips", s.flips},
                          {"feature_edges", s.feature_edges},
                          {"relaxed_vertices", s.relaxed_vertices},
                          {"relax_rejected", s.relax_rejected},
                          {"relax_dropped", s.relax_dropped}};
    if (!out.empty()) bluenoise::write_mesh(out, *r.remesh, &r.remesh_vertices);
  } else if (*repair) {
    const auto loaded = bluenoise::read_mesh(input);
    const auto repaired = bluenoise::repair_mesh(loaded.mesh, input, {});
    bluenoise::write_mesh(out, repaired.mesh);
    j = {{"mode", "repair"}, {"output", out}, {"vertices", repaired.mesh.positions.size()}};
  } else {
    const auto loaded = bluenoise::read_mesh(input);
    const auto repaired = bluenoise::repair_mesh(loaded.mesh, input, {});
    const auto other = bluenoise::read_mesh(remesh_path);
    j = to_json(bluenoise::measure_remesh(repaired.mesh, other.mesh));
    j["mode"] = "measure";
  }
  j["input_file"] = input;
  std::cout << j.dump() << '\n';
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  try {
    return run(argc, argv);
  } catch (const bluenoise::Error& e) {
    std::cerr << "bluenoise-remesh: " << e.what() << '\n';
    return e.exit_code();
  } catch (const std::exception& e) {
    std::cerr << "bluenoise-remesh: internal error: " << e.what() << '\n';
    return 70;
  }
}
