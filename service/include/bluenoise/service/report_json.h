// SPDX-License-Identifier: MIT
// The report JSON of SPEC 3: the one place a SamplingReport becomes JSON.
#pragma once

#include "bluenoise/pipeline.h"

#include <nlohmann/json.hpp>

namespace bluenoise {

[[nodiscard]] nlohmann::json report_to_json(const SamplingReport& report);

}  // namespace bluenoise
