// SPDX-License-Identifier: MIT
// `bluenoise analyze INPUT SAMPLES.ply [--mesh REMESH] [--plots DIR] [--json OUT]`: blue-noise
// statistics, the surface DDA spectrum and SVG plots of a sample set.
#pragma once

#include <CLI/CLI.hpp>
#include <memory>

namespace bluenoise {

/// The parsed arguments of `analyze`; opaque to the rest of the command line.
struct AnalyzeArgs;

/// Registers the `analyze` subcommand on `app`; `args` receives its arguments.
CLI::App* add_analyze_command(CLI::App& app, std::shared_ptr<AnalyzeArgs>& args);

/// Runs `analyze`; returns the exit code (sysexits, errors.h). Throws bluenoise::Error like the
/// other commands (the caller maps it to an exit code).
int run_analyze(const AnalyzeArgs& args);

}  // namespace bluenoise
