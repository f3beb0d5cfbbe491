// SPDX-License-Identifier: MIT
// SHA-256 (FIPS 180-4) of a byte string, as 64 lowercase hex digits: the result JSON names each
// output with its digest so a reader can check it is complete.
#pragma once

#include <string>
#include <string_view>

namespace bluenoise::service {

[[nodiscard]] std::string sha256_hex(std::string_view bytes);

}  // namespace bluenoise::service
