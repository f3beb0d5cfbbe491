// SPDX-License-Identifier: MIT
// The `bluenoise` command line: parses arguments and dispatches to the subcommands.
#pragma once

namespace bluenoise {

/// Runs the command line; returns the process exit code (sysexits.h, docs/design.md §4). Never
/// throws.
int run_command_line(int argc, char** argv);

}  // namespace bluenoise
