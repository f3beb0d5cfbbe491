// SPDX-License-Identifier: MIT
// Helpers shared by the tests: where the shared meshes are.
#pragma once

#include <filesystem>
#include <map>
#include <string>
#include <vector>

namespace bluenoise::testing {

// Sanitizer builds run the code several times slower (ASan about 2-4x, TSan 5-15x): tests of
// the service scale their time limits by kSlowdown, and size their floods down under TSan.
#if defined(__SANITIZE_THREAD__)
inline constexpr bool kSanitized = true;
inline constexpr bool kThreadSanitizer = true;
inline constexpr double kSlowdown = 10.0;
#elif defined(__SANITIZE_ADDRESS__)
inline constexpr bool kSanitized = true;
inline constexpr bool kThreadSanitizer = false;
inline constexpr double kSlowdown = 4.0;
#else
inline constexpr bool kSanitized = false;
inline constexpr bool kThreadSanitizer = false;
inline constexpr double kSlowdown = 1.0;
#endif

/// ../shared/meshes (or $BLUENOISE_MESHES). Empty path when the folder is absent.
std::filesystem::path shared_mesh_dir();
/// Path of one shared mesh; calls GTEST_SKIP-worthy failure text via `why` when missing.
std::filesystem::path shared_mesh(const std::string& file);
/// True when $BLUENOISE_REQUIRE_MESHES is set and not "0" (scripts/test.sh sets it, so CI fails
/// instead of skipping when the shared meshes are absent).
bool shared_meshes_required();
/// The `bluenoise` executable under test ($BLUENOISE_BIN, else the one this build made).
std::filesystem::path bluenoise_binary();
/// The project's source directory (config/, tests/ and the rest), fixed at configure time.
std::filesystem::path source_dir();

/// Validates `files` against the JSON Schema `schema` with tests/validate_json_schema.py, in one
/// python3 run. Returns each file's verdict line ("VALID", "INVALID: why", "NOTJSON: why"),
/// keyed by the file's path. Throws std::runtime_error when python3 or python3-jsonschema is
/// missing (with how to install it) or the validator fails otherwise.
std::map<std::string, std::string> validate_json_schema(
    const std::filesystem::path& schema, const std::vector<std::filesystem::path>& files);

}  // namespace bluenoise::testing

/// Skips the current test with a clear message when ../shared/meshes is absent; fails it
/// instead when the meshes are required (shared_meshes_required()).
#define BLUENOISE_REQUIRE_SHARED_MESHES()                                                     \
  do {                                                                                        \
    if (::bluenoise::testing::shared_mesh_dir().empty()) {                                    \
      if (::bluenoise::testing::shared_meshes_required())                                     \
        GTEST_FAIL() << "shared meshes folder absent (expected ../shared/meshes beside "      \
                        "the source tree or $BLUENOISE_MESHES) and BLUENOISE_REQUIRE_MESHES " \
                        "is set";                                                             \
      GTEST_SKIP() << "shared meshes folder absent (expected ../shared/meshes beside the "    \
                      "source tree or $BLUENOISE_MESHES): test needs the real meshes";        \
    }                                                                                         \
  } while (0)
