// SPDX-License-Identifier: MIT
// The report JSON of SPEC 3: the one place a SamplingReport becomes JSON.
#pragma once

#include <nlohmann/json.hpp>

#include "bluenoise/pipeline.h"

namespace bluenoise {

/// Includes "remesh" and "triangulation" when the report has them (SamplingReport::remesh).
[[nodiscard]] nlohmann::json report_to_json(const SamplingReport& report);

/// The remesh figures of issue 3 (V/E/F, boundary loops, Euler characteristic and genus of
/// input and output, the checks, triangle quality, smallest angles, Hausdorff distance).
/// Non-finite numbers become null. Used by the report and by `bluenoise analyze --mesh`.
[[nodiscard]] nlohmann::json remesh_quality_to_json(const RemeshQuality& quality);

}  // namespace bluenoise
