// SPDX-License-Identifier: MIT
// The whole sampler: load -> repair -> subdivide -> classify -> sample, with a report of what
// was done and how long each stage took. Used by `bluenoise sample` and by the service.
#pragma once

#include <array>
#include <cstddef>
#include <filesystem>
#include <functional>
#include <optional>
#include <string>
#include <string_view>

#include "bluenoise/classification.h"
#include "bluenoise/mesh.h"
#include "bluenoise/mesh_io.h"
#include "bluenoise/mesh_repair.h"
#include "bluenoise/sampling.h"
#include "bluenoise/subdivision.h"
#include "bluenoise/triangulation.h"

namespace bluenoise {

/// h_sub = kAutoEdgeFraction * R_min for `subdivision = auto`; chosen from the measured
/// quality-vs-cost curve in bench/results/subdivision_curve.md (bench/run_subdivision_curve.sh).
/// With the chord conflict test (docs/sampling.md) the metric is exact on smooth parts at any
/// density, yet coarser M_sub still loses packing: vertex-restricted candidates leave holes, so
/// the count and rho fall (icosphere, --uniform, N = 1000: 61 vertices per sample rho 0.753,
/// count 0.99 N; 46: 0.743, 0.96 N; 15: 0.725, 0.92 N). 0.5 is the coarsest fraction that keeps
/// rho >= 0.75 there; corners and crease gaps hold at every fraction measured.
inline constexpr double kAutoEdgeFraction = 0.5;

/// What the remesh (`triangulate`) puts first (docs/remesh.md, "Modes").
enum class RemeshMode {
  Exact,    ///< every remesh vertex is a sample, at the sample (the paper's step 4)
  Quality,  ///< triangle quality first: creases sampled at the smooth spacing, feature samples
            ///< moved onto the crease line, kQualityRelaxIterations relaxation passes
};

/// Relaxation passes of RemeshMode::Quality when triangulation.relax_iterations is 0 (the gain
/// of relaxation stops after about 5: bench/results/triangulation.md).
inline constexpr int kQualityRelaxIterations = 5;

enum class FeatureMode {
  Classify,  ///< normal tensor voting, adaptive radius (the paper)
  Uniform,   ///< no classification: every vertex smooth, constant radius 2 R_min
};

/// What a run does: every setting, and nothing that points into the caller (SamplingReport keeps
/// a copy). The stages' own hook fields in it (sampling.cancel, classification.cancel,
/// triangulation.cancel and triangulation.on_progress) are left unset: a run sets them from
/// PipelineOptions::hooks, and the report's copy has them unset.
struct PipelineSettings {
  /// sampling.alpha <= 0 means the calibrated default for the feature mode (kDefaultAlpha or
  /// kDefaultUniformAlpha); the report gives the value used.
  SamplingOptions sampling{.alpha = 0.0};
  FeatureMode features = FeatureMode::Classify;
  SubdivisionMode subdivision = SubdivisionMode::Auto;
  int subdivision_levels = 1;  ///< for SubdivisionMode::Uniform
  double auto_edge_fraction = kAutoEdgeFraction;
  std::size_t max_subdivided_vertices = 40'000'000;
  ClassificationOptions classification;
  RepairOptions repair;
  /// Paper step 4: triangulate the samples on M_sub after sampling (PipelineResult::remesh,
  /// SamplingReport::remesh). When the samples are too few for the mesh's topology even with
  /// the vertices the triangulation adds, sample_mesh throws Error(Usage) saying why and
  /// naming an estimated count that works (see triangulation.h); it never samples again.
  bool triangulate = false;
  /// With triangulate. Quality also changes the samples: crease samples get the radius of
  /// flat smooth ones (sampling.c for the sharp class 0, so R = 2 R_min), about twice the
  /// paper's crease density, which made thin triangles along every crease.
  RemeshMode remesh_mode = RemeshMode::Exact;
  TriangulationOptions triangulation;
  RemeshMeasureOptions remesh_measure;
};

/// How a caller follows and stops a run: one cancel token and two callbacks, passed on by the
/// pipeline to every stage. Each may be empty.
struct PipelineHooks {
  /// Polled by every stage (subdivision, classification, geodesics, triangulation); a raised
  /// flag makes the run throw Cancelled.
  CancelFlag cancel{};
  /// Called after each stage with its name ("load", "repair", "subdivide", "classify",
  /// "sample", "triangulate") and wall time in ms; the service logs these as they happen.
  std::function<void(std::string_view stage, double ms)> on_stage;
  /// The remesh's progress lines (TriangulationOptions::on_progress).
  std::function<void(std::string_view line)> on_progress;
};

struct PipelineOptions : PipelineSettings {
  PipelineHooks hooks;
};

/// Wall-clock milliseconds per stage (docs/design.md §3); stages a run did not do stay 0.
struct StageTimings {
  double load = 0, repair = 0, subdivide = 0, classify = 0, sample = 0, triangulate = 0, write = 0;
  [[nodiscard]] double total() const {
    return load + repair + subdivide + classify + sample + triangulate + write;
  }
};

/// Everything the report JSON says (docs/design.md §3).
struct SamplingReport {
  std::string input;  ///< file name or shape name
  std::string format;
  std::size_t file_bytes = 0;
  std::size_t input_vertices = 0;
  std::size_t input_triangles = 0;
  std::size_t input_polygons = 0;
  std::size_t triangulated_polygons = 0;
  RepairReport repair;
  double area = 0.0;
  double bbox_diagonal = 0.0;
  // M_sub
  std::size_t subdivided_vertices = 0;
  std::size_t subdivided_triangles = 0;
  double subdivided_longest_edge = 0.0;
  double h_sub = 0.0;             ///< auto: target longest edge; uniform: 0
  std::size_t vote_vertices = 0;  ///< vertices of the mesh the normal tensors were integrated on
  // Parameters actually used (defaults resolved; no hooks)
  PipelineSettings options;
  double sigma = 0.0;
  double r_min = 0.0;
  // Outcome
  std::array<std::size_t, 3> vertex_classes{};  ///< M_sub vertices per class
  std::array<std::size_t, 3> sample_classes{};  ///< samples per class
  std::size_t samples = 0;
  std::size_t trials = 0;
  std::size_t passes = 0;
  /// Samples of the first dart-throwing pass; approximate mode with the default alpha redoes
  /// the pass once when this is further than kCountTolerance from N (radius.h).
  std::size_t first_pass_samples = 0;
  std::size_t inserted = 0;
  double radius_scale = 1.0;
  StageTimings timings;
  /// The process's peak resident set size: filled by the front ends (the CLI, the service's job
  /// runner), which own the process; 0 from sample_mesh() itself.
  std::size_t peak_rss_bytes = 0;
  /// With options.triangulate: the remesh measured against the repaired input. Its
  /// measurement time is `remesh_measure_ms` (not part of timings.triangulate).
  std::optional<RemeshQuality> remesh;
  std::optional<TriangulationStats> triangulation;
  double remesh_measure_ms = 0.0;
};

struct PipelineResult {
  SampleSet samples;
  SamplingReport report;
  /// With options.triangulate: the remesh; its vertex i < samples.size() is sample i, the
  /// rest are vertices it added (TriangulationResult::added_vertices).
  std::optional<TriangleMesh> remesh;
  /// With options.triangulate: the remesh's vertex properties, for
  /// write_mesh(path, *remesh, &remesh_vertices): the samples, except that a vertex moved by
  /// the relaxation (triangulation.relax_iterations) has its new position and the remesh's
  /// vertex normal there, followed by the added vertices (radius 0). Equal to `samples`
  /// without relaxation and added vertices.
  SampleSet remesh_vertices;
};

/// The meshes the pipeline samples on: M_sub and, when classification integrates its tensors on
/// a coarser mesh first (auto subdivision finer than kVoteEdgeFraction * sigma), that vote mesh,
/// which M_sub then refines. The vote mesh is renumbered along a Z curve (so, unlike a plain
/// SubdividedMesh, its first vertices are not the input's; M_sub's first vertices are the vote
/// mesh's). sample_mesh builds the same two meshes, but integrates the vote mesh's tensors
/// before it builds M_sub, renumbers M_sub the same way once its tensor field is set up, and
/// frees the vote mesh and M_sub's parents as soon as they are read (docs/performance.md).
struct SamplingMeshes {
  SubdividedMesh sub;
  std::optional<VoteMesh> vote;
  double h_sub = 0.0;  ///< auto: M_sub's target longest edge; uniform: 0
  double sigma = 0.0;  ///< classification's sigma; 0 with FeatureMode::Uniform
};

/// The subdivide stage of sample_mesh on its own (same options, same M_sub), for benchmarks
/// such as bench/floor_main.cpp.
[[nodiscard]] SamplingMeshes build_sampling_meshes(const TriangleMesh& mesh,
                                                   const PipelineOptions& options);

/// Samples an already repaired mesh (or a generated shape). Fills every report field except the
/// input/load/repair ones. Thread-safe; parallel stages use oneTBB in the caller's arena.
[[nodiscard]] PipelineResult sample_mesh(const TriangleMesh& mesh, const PipelineOptions& options);

/// Repairs and samples a mesh already read (read_mesh or read_mesh_from_memory); `load_ms` is
/// reported as the load time. Throws like sample_mesh, and Cancelled when
/// options.hooks.cancel is raised.
[[nodiscard]] PipelineResult sample_loaded(const LoadedMesh& loaded, const std::string& name,
                                           double load_ms, const PipelineOptions& options);

/// Reads, repairs and samples a mesh file. Throws bluenoise::Error (InputMissing,
/// InvalidInput, Usage, Io) with a message naming the file.
[[nodiscard]] PipelineResult sample_file(const std::filesystem::path& input,
                                         const PipelineOptions& options);

[[nodiscard]] const char* to_string(Geodesic g);
[[nodiscard]] const char* to_string(CountMode c);
[[nodiscard]] const char* to_string(FeatureMode f);
[[nodiscard]] const char* to_string(RemeshMode m);
[[nodiscard]] const char* to_string(VertexClass c);
[[nodiscard]] const char* to_string(MeshFormat f);

}  // namespace bluenoise
