// SPDX-License-Identifier: MIT
// What a caller asks of one sampling run, whoever it is (`bluenoise sample` arguments or a job
// file), and the one mapping from that request to the core's PipelineOptions. The checks on the
// requested outputs live here too, so that every front end refuses the same requests, before
// any work; each front end words the refusal in its own terms (flags or job fields).
#pragma once

#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>

#include "bluenoise/pipeline.h"

namespace bluenoise::service {

struct SamplingRequest {
  std::size_t target_samples = 0;
  std::uint64_t seed = 0;
  bool exact = false;    ///< exactly target_samples samples
  bool features = true;  ///< false: no classification, constant radius
  Geodesic geodesic = Geodesic::Fmm;
  ConflictMetric conflict = ConflictMetric::Chord;
  bool paper_classifier = false;          ///< the paper's classification thresholds
  std::optional<int> subdivision_levels;  ///< nullopt: "auto"
  double alpha = 0.0;                     ///< 0: the calibrated default for the feature mode
  std::string samples_out;                ///< where the samples go
  std::string mesh_out;                   ///< the remesh of the samples ("" when not asked for)
  int mesh_relax = 0;                     ///< relaxation passes of the remesh
  bool mesh_quality = false;              ///< RemeshMode::Quality (else Exact)
};

/// What is wrong with the outputs a request asks for, checked in this order.
enum class OutputProblem {
  None,
  MeshFormat,        ///< mesh_out does not end in .ply, .obj or .off
  MeshIsSamples,     ///< mesh_out names the same path as samples_out
  RelaxWithoutMesh,  ///< mesh_relax > 0 without mesh_out
  ModeWithoutMesh,   ///< mesh_quality without mesh_out
};
[[nodiscard]] OutputProblem output_problem(const SamplingRequest& request);

/// The pipeline options for `request`. `cancel` is the one token of the run (options.hooks.cancel):
/// the pipeline hands it on to every stage (subdivision, classification, geodesics,
/// triangulation).
[[nodiscard]] PipelineOptions pipeline_options(const SamplingRequest& request,
                                               CancelFlag cancel = {});

}  // namespace bluenoise::service
