// SPDX-License-Identifier: MIT
// bluenoise-remesh: one JSON line on stdout.
//   bluenoise-remesh sample INPUT -n N [-o REMESH.off] [--seed S] [--threads T] [--relax K]
//                   [--remesh exact|quality]
//       samples + triangulates INPUT (sample_file with triangulate = true): stage times,
//       triangulation counts and the remesh measures (the report's JSON, report_json.h).
//   bluenoise-remesh measure INPUT REMESH
//       measure_remesh(repaired INPUT, REMESH): the same measures for any remesh (CGAL's).
//   bluenoise-remesh repair INPUT OUT
//       writes the repaired INPUT (what the sampler sees), for the peer tools.
#include <oneapi/tbb/global_control.h>

#include <CLI/CLI.hpp>
#include <cmath>
#include <cstdio>
#include <iostream>
#include <nlohmann/json.hpp>
#include <string>
#include <string_view>

#include "bench_main.h"
#include "bluenoise/errors.h"
#include "bluenoise/mesh_io.h"
#include "bluenoise/mesh_repair.h"
#include "bluenoise/pipeline.h"
#include "bluenoise/service/report_json.h"
#include "bluenoise/triangulation.h"

namespace {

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
  std::string mode = "exact";
  sample->add_option("--remesh", mode, "PipelineOptions::remesh_mode")
      ->check(CLI::IsMember({"exact", "quality"}));
  bool add_vertices = bluenoise::TriangulationOptions{}.add_vertices;
  sample->add_option("--add-vertices", add_vertices, "TriangulationOptions::add_vertices (0/1)");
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
    options.triangulation.add_vertices = add_vertices;
    options.remesh_mode =
        mode == "quality" ? bluenoise::RemeshMode::Quality : bluenoise::RemeshMode::Exact;
    options.hooks.on_stage = [](std::string_view stage, double ms) {
      std::cerr << "bluenoise-remesh: " << stage << " " << ms << " ms\n" << std::flush;
    };
    const auto r = bluenoise::sample_file(input, options);
    const auto& t = r.report.timings;
    j = bluenoise::remesh_quality_to_json(*r.report.remesh);
    j["mode"] = "ours";
    j["samples"] = r.samples.size();
    j["input_triangles"] = r.report.input_triangles;
    j["subdivided_vertices"] = r.report.subdivided_vertices;
    j["ms"] = {{"subdivide", t.subdivide},
               {"classify", t.classify},
               {"sample", t.sample},
               {"triangulate", t.triangulate},
               {"measure", r.report.remesh_measure_ms}};
    j["triangulation"] = bluenoise::triangulation_stats_to_json(*r.report.triangulation);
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
    j = bluenoise::remesh_quality_to_json(bluenoise::measure_remesh(repaired.mesh, other.mesh));
    j["mode"] = "measure";
  }
  j["input_file"] = input;
  std::cout << j.dump() << '\n';
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  return bluenoise::bench::guarded_main("bluenoise-remesh", run, argc, argv);
}
