// SPDX-License-Identifier: MIT
// What this process has used so far (getrusage(2)): for the reports of the CLI and the service,
// which own the process. Not in the core library, which may run inside someone else's.
#pragma once

#include <cstddef>

namespace bluenoise {

/// Peak resident set size of this process so far, in bytes.
[[nodiscard]] std::size_t peak_rss_bytes();

}  // namespace bluenoise
