// SPDX-License-Identifier: MIT
#include "bluenoise/service/report_json.h"

#include <cmath>

namespace bluenoise {
namespace {

nlohmann::json class_counts(const std::array<std::size_t, 3>& counts) {
  return {{"corner", counts[0]}, {"sharp", counts[1]}, {"smooth", counts[2]}};
}

nlohmann::json topology_json(const TopologyStats& t) {
  return {{"vertices", t.vertices},     {"edges", t.edges},
          {"triangles", t.faces},       {"boundary_loops", t.boundary_loops},
          {"components", t.components}, {"nonmanifold_edges", t.nonmanifold_edges},
          {"genus", t.genus},           {"euler_characteristic", t.euler_characteristic}};
}

}  // namespace

nlohmann::json json_number(double x) {
  return std::isfinite(x) ? nlohmann::json(x) : nlohmann::json();
}

nlohmann::json triangulation_stats_to_json(const TriangulationStats& s) {
  return {{"refinements", s.refinements},
          {"flap_splits", s.flap_splits},
          {"merged_duplicates", s.merged_duplicates},
          {"pillows_removed", s.pillows_removed},
          {"crease_cuts", s.crease_cuts},
          {"edges_unzipped", s.edges_unzipped},
          {"orphans_inserted", s.orphans_inserted},
          {"added_vertices", s.added_vertices},
          {"boundary_vertices_added", s.boundary_vertices_added},
          {"insertion_rounds", s.insertion_rounds},
          {"flips", s.flips},
          {"feature_edges", s.feature_edges},
          {"snapped_samples", s.snapped_samples},
          {"relaxed_vertices", s.relaxed_vertices},
          {"relax_rejected", s.relax_rejected},
          {"relax_dropped", s.relax_dropped}};
}

nlohmann::json remesh_quality_to_json(const RemeshQuality& q) {
  return {{"input", topology_json(q.input)},
          {"output", topology_json(q.output)},
          {"nonmanifold_vertices", q.nonmanifold_vertices},
          {"inconsistent_edges", q.inconsistent_edges},
          {"duplicate_triangles", q.duplicate_triangles},
          {"degenerate_triangles", q.degenerate_triangles},
          {"orientation_agreement", json_number(q.orientation_agreement)},
          {"quality_min", json_number(q.quality_min)},
          {"quality_mean", json_number(q.quality_mean)},
          {"angle_min_deg", json_number(q.angle_min_deg)},
          {"angle_mean_deg", json_number(q.angle_mean_deg)},
          {"angle_below_30_percent", json_number(q.angle_below_30_percent)},
          {"hausdorff_percent", json_number(q.hausdorff_percent)},
          {"hausdorff_to_input_percent", json_number(q.hausdorff_to_input_percent)},
          {"hausdorff_to_remesh_percent", json_number(q.hausdorff_to_remesh_percent)},
          {"mean_distance_percent", json_number(q.mean_distance_percent)},
          {"hausdorff_points", q.hausdorff_points},
          {"meets_guarantees", q.meets_guarantees()}};
}

// Long by design: one JSON literal, laid out as the report is (config/result.schema.json).
nlohmann::json report_to_json(const SamplingReport& r) {
  const PipelineSettings& o = r.options;
  const RepairReport& rep = r.repair;
  nlohmann::json subdivision =
      o.subdivision == SubdivisionMode::Auto
          ? nlohmann::json{{"mode", "auto"},
                           {"edge_fraction", o.auto_edge_fraction},
                           {"h_sub", r.h_sub}}
          : nlohmann::json{{"mode", "uniform"}, {"levels", o.subdivision_levels}};
  nlohmann::json report = {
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
        {"conflict", o.sampling.conflict == ConflictMetric::Chord ? "chord" : "search"},
        {"subdivision", subdivision},
        {"alpha", o.sampling.alpha},
        {"c",
         {{"corner", o.sampling.c[0]}, {"sharp", o.sampling.c[1]}, {"smooth", o.sampling.c[2]}}},
        {"r_min", r.r_min},
        {"sigma", r.sigma},
        {"classifier", o.classification.classifier == Classifier::Paper ? "paper" : "scale-aware"},
        {"sharp_threshold", o.classification.sharp_threshold},
        {"corner_threshold", o.classification.corner_threshold},
        {"ring_fraction", o.classification.ring_fraction}}},
      {"vertex_classes", class_counts(r.vertex_classes)},
      {"samples", {{"count", r.samples}, {"classes", class_counts(r.sample_classes)}}},
      {"dart_throwing",
       {{"trials", r.trials},
        {"passes", r.passes},
        {"first_pass_samples", r.first_pass_samples},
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
  if (r.remesh) {
    report["remesh"] = remesh_quality_to_json(*r.remesh);
    report["remesh"]["measure_ms"] = r.remesh_measure_ms;
  }
  if (r.triangulation) {
    report["triangulation"] = triangulation_stats_to_json(*r.triangulation);
    report["triangulation"]["relax_iterations"] = o.triangulation.relax_iterations;
    report["triangulation"]["mode"] = to_string(o.remesh_mode);
  }
  return report;
}

nlohmann::json quality_report_to_json(const QualityReport& r) {
  return {
      {"count", r.count},
      {"area", json_number(r.area)},
      {"bbox_diagonal", json_number(r.bbox_diagonal)},
      {"spacing", json_number(r.spacing)},
      {"d_min_euclidean", json_number(r.d_min_euclidean)},
      {"rho_euclidean", json_number(r.rho_euclidean)},
      {"mean_nn_euclidean", json_number(r.mean_nn_euclidean)},
      {"d_min_geodesic", json_number(r.d_min_geodesic)},
      {"rho_geodesic", json_number(r.rho_geodesic)},
      {"mean_nn_geodesic", json_number(r.mean_nn_geodesic)},
      {"isolated_points", r.isolated_points},
      {"coverage", json_number(r.coverage)},
      {"radius_ratio_min",
       r.radius_ratio_min ? json_number(*r.radius_ratio_min) : nlohmann::json()},
      {"radius_violations",
       r.radius_ratio_min ? nlohmann::json(r.radius_violations) : nlohmann::json()},
      {"feature_edges", r.feature_edges},
      {"crease_chains", r.crease_chains},
      {"crease_length", json_number(r.crease_length)},
      {"crease_points", r.crease_points},
      {"corners", r.corners},
      {"corners_hit", r.corners_hit},
      {"feature_gap_max", json_number(r.feature_gap_max)},
      {"feature_gap_mean", json_number(r.feature_gap_mean)},
      {"reference_vertices", r.reference_vertices},
      {"reference_edge", json_number(r.reference_edge)},
      {"snap_max", json_number(r.snap_max)},
      {"snap_mean", json_number(r.snap_mean)},
  };
}

}  // namespace bluenoise
