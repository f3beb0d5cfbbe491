// SPDX-License-Identifier: MIT
// Helpers shared by the tests: where the shared meshes are.
#pragma once

#include <filesystem>
#include <string>

namespace bluenoise::testing {

/// ../shared/meshes (or $BLUENOISE_MESHES). Empty path when the folder is absent.
std::filesystem::path shared_mesh_dir();
/// Path of one shared mesh; calls GTEST_SKIP-worthy failure text via `why` when missing.
std::filesystem::path shared_mesh(const std::string& file);
/// The `bluenoise` executable under test ($BLUENOISE_BIN, else the one this build made).
std::filesystem::path bluenoise_binary();

}  // namespace bluenoise::testing

/// Skips the current test with a clear message when ../shared/meshes is absent.
#define BLUENOISE_REQUIRE_SHARED_MESHES()                                                  \
  do {                                                                                     \
    if (::bluenoise::testing::shared_mesh_dir().empty())                                   \
      GTEST_SKIP() << "shared meshes folder absent (expected ../shared/meshes beside the " \
                      "source tree or $BLUENOISE_MESHES): test needs the real meshes";     \
  } while (0)
