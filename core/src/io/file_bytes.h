// SPDX-License-Identifier: MIT
// Internal: whole-file reads and writes with raw POSIX calls, every call checked.
#pragma once

#include <filesystem>
#include <string>
#include <string_view>

namespace bluenoise::detail {

/// The bytes of the regular file at `path`. Throws Error(InputMissing) when it cannot be opened
/// or is not a regular file (a FIFO does not block), Error(Io) on read errors and
/// Error(InvalidInput) when it does not fit in memory.
[[nodiscard]] std::string read_whole_file(const std::filesystem::path& path);

/// Writes `bytes` to `path`, checking every write and the close. A partial file is removed.
/// Throws Error(CannotCreateOutput), Error(Io), or Error(Temporary) when the disk is full.
void write_whole_file(const std::filesystem::path& path, std::string_view bytes);

}  // namespace bluenoise::detail
