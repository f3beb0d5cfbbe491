// SPDX-License-Identifier: MIT
// Internal: the four mesh readers, each parsing a whole file held in memory, and what format
// detection needs of them.
#pragma once

#include <string>
#include <string_view>

#include "bluenoise/mesh_io.h"

namespace bluenoise::detail {

/// Each reader throws Error(InvalidInput) naming `name`, the line or item and the reason.
[[nodiscard]] LoadedMesh read_off(std::string_view text, const std::string& name);
[[nodiscard]] LoadedMesh read_obj(std::string_view text, const std::string& name);
[[nodiscard]] LoadedMesh read_ply(std::string_view text, const std::string& name);
[[nodiscard]] LoadedMesh read_stl(std::string_view text, const std::string& name);

/// True when the size matches a binary STL's triangle count (84 + 50 n bytes).
[[nodiscard]] bool is_binary_stl_size(std::string_view bytes);
/// True when the first token is "solid" (any case): an ASCII STL, or a binary one's header.
[[nodiscard]] bool starts_with_solid(std::string_view bytes);

/// The extension of `name` with its dot, in lower case ("" when it has none).
[[nodiscard]] std::string lower_extension(const std::string& name);

}  // namespace bluenoise::detail
