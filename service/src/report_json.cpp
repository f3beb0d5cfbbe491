// SPDX-License-Identifier: MIT
#include "bluenoise/service/report_json.h"

namespace bluenoise {
namespace {

nlohmann::json class_counts(const std::array<std::size_t, 3>& counts) {
  return {{"corner", counts[0]}, {"sharp", counts[1]}, {"smooth", counts[2]}};
}

}  // namespace

nlohmann::json report_to_json(const SamplingReport& r) {
  const PipelineOptions& o = r.options;
  const RepairReport& rep = r.repair;
  nlohmann::json subdivision =
      o.subdivision == SubdivisionMode::Auto
          ? nlohmann::json{{"mode", "auto"},
                           {"edge_fraction", o.auto_edge_fraction},
                           {"h_sub", r.h_sub}}
          : nlohmann::json{{"mode", "uniform"}, {"levels", o.subdivision_levels}};
  return {
      {"input",
       {{"file", r.input},
        {"format", r.format},
        {"bytes", r.file_bytes},
        {"vertices", r.input_vertices},
        {"triangles", r.input_triangles},
        {"polygons", r.input_polygons},
        {"triangulated_polygons", r.triangulated_polygons},
        {"area", r.area},
        {"bbox_diagonal", r.bbox_diagonal}}},
      {"repairs",
       {{"welded_vertices", rep.welded_vertices},
        {"degenerate_triangles", rep.degenerate_triangles},
        {"duplicate_triangles", rep.duplicate_triangles},
        {"nonmanifold_edge_triangles", rep.nonmanifold_edge_triangles},
        {"nonmanifold_vertices_split", rep.nonmanifold_vertices_split},
        {"flipped_triangles", rep.flipped_triangles},
        {"unreferenced_vertices", rep.unreferenced_vertices},
        {"components", rep.components},
        {"output_vertices", rep.output_vertices},
        {"output_triangles", rep.output_triangles}}},
      {"subdivided",
       {{"vertices", r.subdivided_vertices},
        {"triangles", r.subdivided_triangles},
        {"longest_edge", r.subdivided_longest_edge},
        {"vote_mesh_vertices", r.vote_vertices}}},
      {"parameters",
       {{"target_samples", o.sampling.target_samples},
        {"seed", o.sampling.seed},
        {"count", to_string(o.sampling.count)},
        {"features", to_string(o.features)},
        {"geodesic", to_string(o.sampling.geodesic)},
        {"subdivision", subdivision},
        {"alpha", o.sampling.alpha},
        {"c",
         {{"corner", o.sampling.c[0]}, {"sharp", o.sampling.c[1]}, {"smooth", o.sampling.c[2]}}},
        {"r_min", r.r_min},
        {"sigma", r.sigma},
        {"sharp_threshold", o.classification.sharp_threshold},
        {"corner_threshold", o.classification.corner_threshold},
        {"ring_fraction", o.classification.ring_fraction}}},
      {"vertex_classes", class_counts(r.vertex_classes)},
      {"samples", {{"count", r.samples}, {"classes", class_counts(r.sample_classes)}}},
      {"dart_throwing",
       {{"trials", r.trials},
        {"passes", r.passes},
        {"exact_inserted", r.inserted},
        {"radius_scale", r.radius_scale}}},
      {"timings_ms",
       {{"load", r.timings.load},
        {"repair", r.timings.repair},
        {"subdivide", r.timings.subdivide},
        {"classify", r.timings.classify},
        {"sample", r.timings.sample},
        {"triangulate", r.timings.triangulate},
        {"write", r.timings.write},
        {"total", r.timings.total()}}},
      {"peak_rss_bytes", r.peak_rss_bytes},
  };
}

}  // namespace bluenoise
