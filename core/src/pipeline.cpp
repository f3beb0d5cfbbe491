// SPDX-License-Identifier: MIT
#include "bluenoise/pipeline.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <string>

#include "bluenoise/errors.h"
#include "bluenoise/mesh_topology.h"
#include "bluenoise/radius.h"
#include "bluenoise/stopwatch.h"

namespace bluenoise {
namespace {

/// Records a finished stage: reports it and gives a raised cancel flag its chance.
void finish_stage(const PipelineOptions& options, std::string_view stage, double ms) {
  if (options.hooks.on_stage) options.hooks.on_stage(stage, ms);
  options.hooks.cancel.check();
}

PipelineResult run_pipeline(const TriangleMesh& mesh, const PipelineOptions& requested);

/// Frees a vector's memory now (clear() keeps the capacity).
template <class T>
void release(std::vector<T>& v) {
  std::vector<T>().swap(v);
}

/// The remesh's vertex properties: the samples, then the vertices the triangulation added (at
/// their M_sub vertex, with the remesh's normal there, their vertex class and radius 0, which
/// marks them as not samples), with the positions and normals of vertices the relaxation moved.
SampleSet remesh_vertex_set(const SampleSet& samples, const TriangulationResult& remesh,
                            const TriangleMesh& sub, const Classification& classification) {
  SampleSet v = samples;
  const std::vector<Vec3> normals = vertex_normals(remesh.mesh);
  for (const Index a : remesh.added_vertices) {
    v.positions.push_back(sub.positions[a]);
    v.normals.push_back(Vec3::Zero());
    v.classes.push_back(classification.classes[a]);
    v.radii.push_back(0.0);
  }
  for (std::size_t i = 0; i < v.size(); ++i)
    if (i >= samples.size() || remesh.mesh.positions[i] != v.positions[i]) {
      v.positions[i] = remesh.mesh.positions[i];
      v.normals[i] = normals[i];
    }
  return v;
}

}  // namespace

PipelineResult sample_mesh(const TriangleMesh& mesh, const PipelineOptions& options) {
  try {
    return run_pipeline(mesh, options);
  } catch (const TriangulationError& failure) {
    // No search: the triangulation's message already names the count it estimates.
    throw Error(ErrorCode::Usage, failure.what());
  }
}

namespace {

/// What sample_to_count() returns: the samples and the first pass's count.
struct CountedSampling : SamplingResult {
  std::size_t first_pass_samples = 0;
};

/// Approximate mode with the default alpha: alpha is chosen so that the radius field's expected
/// count is N (radius.h), and while the pass lands further than kCountTolerance from N it is
/// redone at a corrected alpha (at most kCountCorrections times), keeping the pass closest to N.
/// An explicit alpha, and exact mode, sample once at the given (or calibrated) alpha.
/// `sampling.alpha` returns the alpha of the pass kept.
/// classification.eigenvalues is freed once the radius field is computed from them, before the
/// sampler allocates its search (12 B per M_sub vertex at the sampling stage's memory peak).
CountedSampling sample_to_count(const TriangleMesh& sub, const VertexAdjacency& adjacency,
                                Classification& classification, double area, bool explicit_alpha,
                                SamplingOptions& sampling) {
  const bool normalise = !explicit_alpha && sampling.count == CountMode::Approximate;
  const auto target = static_cast<double>(sampling.target_samples);
  std::vector<double> unit_radii = vertex_radii(classification, 1.0, sampling.c);
  release(classification.eigenvalues);
  Sampler sampler(sub, adjacency, classification, std::move(unit_radii), sampling);
  CountModel model;
  if (normalise) {
    const double r_min = minimum_radius(area, sampling.target_samples, 1.0);
    model = count_model(sub, adjacency, classification, sampler.radii(r_min), sampler.order());
    sampling.alpha = alpha_for_count(model, target);
  }
  CountedSampling result;
  static_cast<SamplingResult&>(result) = sampler.sample(sampling);
  result.first_pass_samples = result.samples.size();
  // Corrections: the count behaves like alpha^-p; p from the model for the first correction,
  // from the last two passes after that (a secant step), each step at most a factor 2 in alpha.
  // The pass closest to N is kept.
  auto miss = [&](std::size_t count) {
    return std::abs(static_cast<double>(count) / target - 1.0);
  };
  double best_alpha = sampling.alpha, previous_alpha = 0.0;
  std::size_t previous_count = 0, trials = result.trials, passes = result.passes;
  std::size_t count = result.samples.size();
  for (int correction = 0; normalise && correction < kCountCorrections; ++correction) {
    if (miss(count) <= kCountTolerance) break;
    double p = model.exponent(sampling.alpha);
    if (previous_count > 0 && previous_count != count && previous_alpha != sampling.alpha)
      p = std::clamp(std::log(static_cast<double>(previous_count) / static_cast<double>(count)) /
                         std::log(sampling.alpha / previous_alpha),
                     0.5, 3.0);
    previous_alpha = sampling.alpha;
    previous_count = count;
    sampling.alpha *= std::clamp(std::pow(static_cast<double>(count) / target, 1.0 / p), 0.5, 2.0);
    SamplingResult next = sampler.sample(sampling);
    trials += next.trials;
    passes += next.passes;
    count = next.samples.size();
    if (miss(count) < miss(result.samples.size())) {
      static_cast<SamplingResult&>(result) = std::move(next);
      best_alpha = sampling.alpha;
    }
  }
  result.trials = trials;
  result.passes = passes;
  sampling.alpha = best_alpha;
  return result;
}

/// s with the stages' own hook fields unset (PipelineSettings).
PipelineSettings without_hooks(PipelineSettings s) {
  s.sampling.cancel = {};
  s.classification.cancel = {};
  s.triangulation.cancel = {};
  s.triangulation.on_progress = {};
  return s;
}

/// The options with the defaults filled in: alpha for the feature mode, and R_min at that alpha,
/// which sets the voting scale (classification.h); and the hooks handed on to the stages' own
/// fields, the one place they are.
PipelineOptions resolved(const PipelineOptions& requested, double area) {
  PipelineOptions options{without_hooks(requested), requested.hooks};
  if (!(options.sampling.alpha > 0.0))
    options.sampling.alpha =
        options.features == FeatureMode::Uniform ? kDefaultUniformAlpha : kDefaultAlpha;
  if (options.triangulate && options.remesh_mode == RemeshMode::Quality) {
    options.sampling.c[static_cast<std::size_t>(VertexClass::Sharp)] = 0.0;
    options.triangulation.snap_to_features = true;
    if (options.triangulation.relax_iterations == 0)
      options.triangulation.relax_iterations = kQualityRelaxIterations;
  }
  if (!(options.classification.r_min > 0.0))
    options.classification.r_min =
        minimum_radius(area, options.sampling.target_samples, options.sampling.alpha);
  options.sampling.cancel = options.hooks.cancel;
  options.classification.cancel = options.hooks.cancel;
  options.triangulation.cancel = options.hooks.cancel;
  options.triangulation.on_progress = options.hooks.on_progress;
  return options;
}

/// What the subdivide stage builds, decided before anything is built.
struct MeshPlan {
  SubdivisionOptions sub_options;
  double h_sub = 0.0;  ///< auto: M_sub's target longest edge; uniform: 0
  double sigma = 0.0;  ///< classification's sigma; 0 with FeatureMode::Uniform
  /// M_sub is finer than the vote mesh: the vote mesh is built first and refined into M_sub,
  /// so the tensors are integrated once at the vote resolution and interpolated to the new
  /// vertices, and classification costs O(|M_sub|) however large N is.
  bool vote_first = false;
};

MeshPlan plan_meshes(const PipelineOptions& options, double area, double bbox_diagonal) {
  MeshPlan plan;
  plan.sub_options = {.mode = options.subdivision,
                      .levels = options.subdivision_levels,
                      .max_vertices = options.max_subdivided_vertices,
                      .cancel = options.hooks.cancel};
  if (options.subdivision == SubdivisionMode::Auto) {
    const double r_min =
        minimum_radius(area, options.sampling.target_samples, options.sampling.alpha);
    plan.sub_options.max_edge_length = options.auto_edge_fraction * r_min;
    plan.h_sub = plan.sub_options.max_edge_length;
  }
  const bool classify = options.features == FeatureMode::Classify;
  plan.sigma = classify ? resolve_sigma(options.classification, bbox_diagonal) : 0;
  plan.vote_first =
      classify && options.subdivision == SubdivisionMode::Auto &&
      plan.sub_options.max_edge_length < vote_edge_length(options.classification, plan.sigma);
  return plan;
}

/// The vote mesh (renumbered along a Z curve: see run_pipeline) when the plan has one.
std::optional<VoteMesh> vote_mesh_of(const TriangleMesh& mesh, const MeshPlan& plan,
                                     const PipelineOptions& options) {
  if (!plan.vote_first) return std::nullopt;
  return build_vote_mesh(mesh, plan.sigma, options.classification, options.max_subdivided_vertices,
                         true);
}

/// M_sub: `mesh` refined, or the vote mesh refined when there is one.
SubdividedMesh sub_mesh_of(const TriangleMesh& mesh, const std::optional<VoteMesh>& vote,
                           MeshPlan plan) {
  plan.sub_options.source_from_bisection = vote && vote->refined.from_bisection;
  return subdivide_midpoint(vote ? vote->refined.mesh : mesh, plan.sub_options);
}

SamplingMeshes build_meshes(const TriangleMesh& mesh, const PipelineOptions& options, double area,
                            double bbox_diagonal) {
  const MeshPlan plan = plan_meshes(options, area, bbox_diagonal);
  SamplingMeshes out;
  out.h_sub = plan.h_sub;
  out.sigma = plan.sigma;
  out.vote = vote_mesh_of(mesh, plan, options);
  out.sub = sub_mesh_of(mesh, out.vote, plan);
  return out;
}

/// The sampling stage's figures in the report.
void record_sampling(const CountedSampling& sampled, SamplingReport& report) {
  report.first_pass_samples = sampled.first_pass_samples;
  report.r_min = sampled.r_min;
  report.sample_classes = sampled.counts;
  report.samples = sampled.samples.size();
  report.trials = sampled.trials;
  report.passes = sampled.passes;
  report.inserted = sampled.inserted;
  report.radius_scale = sampled.radius_scale;
}

/// The remesh of the samples on M_sub, measured against the input; into result and its report.
void remesh_stage(const TriangleMesh& input, const TriangleMesh& sub,
                  const VertexAdjacency& adjacency, const Classification& classification,
                  const CountedSampling& sampled, const PipelineOptions& options, Stopwatch& clock,
                  PipelineResult& result) {
  SamplingReport& report = result.report;
  TriangulationOptions tri_options = options.triangulation;
  tri_options.relax_surface = &input;  // M_sub's surface, with fewer triangles
  if (!(tri_options.max_boundary_gap > 0.0)) tri_options.max_boundary_gap = 4.0 * sampled.r_min;
  TriangulationResult remesh =
      triangulate_samples(sub, adjacency, sampled.vertices, classification, tri_options);
  report.timings.triangulate = clock.lap();
  finish_stage(options, "triangulate", report.timings.triangulate);
  report.remesh = measure_remesh(input, remesh.mesh, options.remesh_measure);
  report.remesh_measure_ms = clock.lap();
  report.triangulation = remesh.stats;
  result.remesh_vertices = remesh_vertex_set(sampled.samples, remesh, sub, classification);
  result.remesh = std::move(remesh.mesh);
}

PipelineResult run_pipeline(const TriangleMesh& mesh, const PipelineOptions& requested) {
  const double area = surface_area(mesh);
  PipelineOptions options = resolved(requested, area);
  PipelineResult result;
  SamplingReport& report = result.report;
  report.options = without_hooks(options);
  report.area = area;
  report.bbox_diagonal = bounding_box(mesh.positions).diagonal();
  if (!(report.area > 0.0))
    throw Error(ErrorCode::InvalidInput, "the mesh has zero area: nothing to sample");

  // The vote mesh's tensors are integrated before M_sub exists, and M_sub is built once the
  // vote mesh's adjacency and face data are gone, so the two stages' arrays are never alive
  // together (docs/performance.md). Each stage's time is the sum of its parts.
  Stopwatch clock;
  const MeshPlan plan = plan_meshes(options, report.area, report.bbox_diagonal);
  std::optional<VoteMesh> vote = vote_mesh_of(mesh, plan, options);
  report.timings.subdivide = clock.lap();
  VoteTensors vote_field;
  std::size_t vote_vertices = 0;
  if (vote) {
    const VertexAdjacency vote_adjacency(vote->refined.mesh);
    vote_vertices = vote->refined.mesh.positions.size();
    vote_field = vote_tensors(vote->refined.mesh, vote_adjacency, vote_vertices, plan.sigma,
                              options.classification, vote->interpolated);
  }
  report.timings.classify = clock.lap();
  SubdividedMesh sub = sub_mesh_of(mesh, vote, plan);
  vote.reset();  // its tensors are all classification needs from it
  const bool classify = options.features == FeatureMode::Classify;
  const double sigma = plan.sigma;
  report.h_sub = plan.h_sub;
  report.subdivided_vertices = sub.mesh.positions.size();
  report.subdivided_triangles = sub.mesh.triangles.size();
  report.subdivided_longest_edge = sub.longest_edge;
  report.timings.subdivide += clock.lap();
  finish_stage(options, "subdivide", report.timings.subdivide);

  // Vote-first: M_sub's new vertices read the vote tensors as the mean of their parents'.
  TensorField tensors;
  if (vote_vertices > 0)
    tensors = extend_to_midpoints(std::move(vote_field), vote_vertices, sub.parents);
  release(sub.parents);  // nothing after the tensor field reads them
  // M_sub renumbered along a Z curve: subdivision appends midpoints in split order, scattered
  // over the surface, and every later stage searches neighbourhoods of it.
  permute(tensors, reorder_along_z_curve(sub.mesh, report.h_sub));
  const VertexAdjacency adjacency(sub.mesh);
  Classification classification;
  if (!classify) {
    classification = uniform_classification(sub.mesh.positions.size());
  } else if (vote_vertices > 0) {
    // Moved in: classification frees each field once read; the classes and eigenvalues are
    // all sampling needs.
    classification =
        classify_vertices(sub.mesh, adjacency, std::move(tensors), sigma, options.classification);
    classification.vote_vertices = vote_vertices;
  } else {
    classification = classify_vertices(sub.mesh, adjacency, options.classification);
  }
  report.sigma = classification.sigma;
  report.vote_vertices = classification.vote_vertices;
  report.vertex_classes = classification.counts;
  report.timings.classify += clock.lap();
  finish_stage(options, "classify", report.timings.classify);

  CountedSampling sampled = sample_to_count(sub.mesh, adjacency, classification, report.area,
                                            requested.sampling.alpha > 0.0, options.sampling);
  report.options.sampling.alpha = options.sampling.alpha;
  report.timings.sample = clock.lap();
  if (options.hooks.on_stage) options.hooks.on_stage("sample", report.timings.sample);
  record_sampling(sampled, report);
  if (options.triangulate)
    remesh_stage(mesh, sub.mesh, adjacency, classification, sampled, options, clock, result);
  result.samples = std::move(sampled.samples);
  return result;
}

}  // namespace

SamplingMeshes build_sampling_meshes(const TriangleMesh& mesh, const PipelineOptions& options) {
  const double area = surface_area(mesh);
  return build_meshes(mesh, resolved(options, area), area, bounding_box(mesh.positions).diagonal());
}

PipelineResult sample_loaded(const LoadedMesh& loaded, const std::string& name, double load_ms,
                             const PipelineOptions& options) {
  finish_stage(options, "load", load_ms);
  Stopwatch clock;
  RepairResult repaired = repair_mesh(loaded.mesh, name, options.repair);
  const double repair_ms = clock.lap();
  finish_stage(options, "repair", repair_ms);

  PipelineResult result = sample_mesh(repaired.mesh, options);
  SamplingReport& report = result.report;
  report.input = name;
  report.format = to_string(loaded.format);
  report.file_bytes = loaded.file_bytes;
  report.input_vertices = loaded.mesh.positions.size();
  report.input_triangles = loaded.mesh.triangles.size();
  report.input_polygons = loaded.polygons;
  report.triangulated_polygons = loaded.triangulated_polygons;
  report.repair = repaired.report;
  report.timings.load = load_ms;
  report.timings.repair = repair_ms;
  return result;
}

PipelineResult sample_file(const std::filesystem::path& input, const PipelineOptions& options) {
  Stopwatch clock;
  const LoadedMesh loaded = read_mesh(input);
  const double load_ms = clock.lap();
  return sample_loaded(loaded, input.string(), load_ms, options);
}

const char* to_string(Geodesic g) { return g == Geodesic::Dijkstra ? "dijkstra" : "fmm"; }
const char* to_string(CountMode c) { return c == CountMode::Exact ? "exact" : "approximate"; }
const char* to_string(FeatureMode f) { return f == FeatureMode::Classify ? "classify" : "uniform"; }
const char* to_string(RemeshMode m) { return m == RemeshMode::Quality ? "quality" : "exact"; }
const char* to_string(VertexClass c) {
  switch (c) {
    case VertexClass::Corner:
      return "corner";
    case VertexClass::Sharp:
      return "sharp";
    case VertexClass::Smooth:
      return "smooth";
  }
  return "smooth";
}
const char* to_string(MeshFormat f) {
  switch (f) {
    case MeshFormat::Off:
      return "off";
    case MeshFormat::Obj:
      return "obj";
    case MeshFormat::Ply:
      return "ply";
    case MeshFormat::Stl:
      return "stl";
  }
  return "off";
}

}  // namespace bluenoise
