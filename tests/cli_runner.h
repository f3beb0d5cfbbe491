// SPDX-License-Identifier: MIT
// Runs the `bluenoise` executable under test and captures its exit code and stderr.
#pragma once

#include <filesystem>
#include <string>

namespace bluenoise::testing {

struct CommandResult {
  int exit_code = -1;  ///< the process's exit status; 128 + signal when killed by a signal
  std::string stderr_text;
};

/// Runs `bluenoise ARGS` (ARGS already shell-quoted) with a time limit in seconds.
CommandResult run_bluenoise(const std::string& args, int timeout_s = 300);
/// Quotes a path for the shell.
std::string quoted(const std::filesystem::path& p);
std::string read_file(const std::filesystem::path& p);
/// A fresh empty directory under the system temp dir.
std::filesystem::path fresh_temp_dir(const std::string& name);

}  // namespace bluenoise::testing
