// SPDX-License-Identifier: MIT
// The report JSON (`bluenoise sample --report`, README "Command line"): the one place a
// SamplingReport becomes JSON.
#pragma once

#include <nlohmann/json.hpp>

#include "bluenoise/analysis.h"
#include "bluenoise/pipeline.h"

namespace bluenoise {

/// Includes "remesh" and "triangulation" when the report has them (SamplingReport::remesh).
[[nodiscard]] nlohmann::json report_to_json(const SamplingReport& report);

/// The remesh figures (V/E/F, boundary loops, Euler characteristic and genus of
/// input and output, the checks, triangle quality, smallest angles, Hausdorff distance).
/// Non-finite numbers become null. Used by the report and by `bluenoise analyze --mesh`.
[[nodiscard]] nlohmann::json remesh_quality_to_json(const RemeshQuality& quality);

/// What the triangulation had to do (TriangulationStats), for the report and bench.
[[nodiscard]] nlohmann::json triangulation_stats_to_json(const TriangulationStats& stats);

/// The point-set measures of analysis.h (spacing, rho, coverage, features, corners), for
/// `bluenoise analyze --json` and bench/bluenoise-quality. Non-finite numbers become null;
/// the radius figures are null when the point set has no radii.
[[nodiscard]] nlohmann::json quality_report_to_json(const QualityReport& report);

/// x, or null when it is not finite (JSON has no NaN or infinity).
[[nodiscard]] nlohmann::json json_number(double x);

}  // namespace bluenoise
