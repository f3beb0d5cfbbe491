// SPDX-License-Identifier: MIT
// The report JSON of SPEC 3: the one place a SamplingReport becomes JSON.
#pragma once

#include <nlohmann/json.hpp>

#include "bluenoise/pipeline.h"

namespace bluenoise {

[[nodiscard]] nlohmann::json report_to_json(const SamplingReport& report);

}  // namespace bluenoise
