// SPDX-License-Identifier: MIT
#include "bluenoise/service/pipeline_options.h"

#include <filesystem>

#include "bluenoise/mesh_io.h"

namespace bluenoise::service {

OutputProblem output_problem(const SamplingRequest& request) {
  if (request.mesh_out.empty()) {
    if (request.mesh_relax > 0) return OutputProblem::RelaxWithoutMesh;
    return request.mesh_quality ? OutputProblem::ModeWithoutMesh : OutputProblem::None;
  }
  if (!output_mesh_format(request.mesh_out)) return OutputProblem::MeshFormat;
  if (std::filesystem::path(request.mesh_out) == std::filesystem::path(request.samples_out))
    return OutputProblem::MeshIsSamples;
  return OutputProblem::None;
}

PipelineOptions pipeline_options(const SamplingRequest& request, CancelFlag cancel) {
  PipelineOptions options;
  options.sampling.target_samples = request.target_samples;
  options.sampling.seed = request.seed;
  options.sampling.count = request.exact ? CountMode::Exact : CountMode::Approximate;
  options.sampling.geodesic = request.geodesic;
  options.sampling.conflict = request.conflict;
  options.sampling.alpha = request.alpha;
  options.hooks.cancel = cancel;
  options.features = request.features ? FeatureMode::Classify : FeatureMode::Uniform;
  if (request.paper_classifier) options.classification = paper_classification();
  if (request.subdivision_levels) {
    options.subdivision = SubdivisionMode::Uniform;
    options.subdivision_levels = *request.subdivision_levels;
  } else {
    options.subdivision = SubdivisionMode::Auto;
  }
  options.triangulate = !request.mesh_out.empty();
  options.triangulation.relax_iterations = request.mesh_relax;
  options.remesh_mode = request.mesh_quality ? RemeshMode::Quality : RemeshMode::Exact;
  return options;
}

}  // namespace bluenoise::service
