// SPDX-License-Identifier: MIT
// What the fuzz targets share: how a broken contract is reported. An abort is what libFuzzer
// (and replay_main) recognise as a crash, so every finding ends in one, after a line that says
// which rule broke.
#pragma once

#include <cstddef>
#include <cstdio>
#include <cstdlib>
#include <nlohmann/json.hpp>
#include <string>
#include <string_view>

namespace bluenoise::fuzz {

[[noreturn]] inline void finding(const std::string& what) {
  std::fprintf(stderr, "FUZZ FINDING: %s\n", what.c_str());
  std::fflush(stderr);
  std::abort();
}

/// How many inputs the target accepted and rejected: replay_main insists on both, so that the
/// committed corpus exercises the checks on accepted inputs as well as the error paths.
struct Tally {
  std::size_t accepted = 0;
  std::size_t rejected = 0;
};
inline Tally& tally() {
  static Tally t;
  return t;
}
inline void note(bool accepted) { ++(accepted ? tally().accepted : tally().rejected); }

inline void require(bool condition, const std::string& what) {
  if (!condition) finding(what);
}

/// Messages end up in result JSON and JSON logs, so they must be valid UTF-8 (nlohmann's strict
/// dump throws on anything else). BLUENOISE_FUZZ_IGNORE_UTF8=1 skips this check, to hunt for
/// other bugs while a known UTF-8 finding (findings/README.md) is not fixed yet.
inline bool valid_utf8(std::string_view text) {
  static const bool ignored = std::getenv("BLUENOISE_FUZZ_IGNORE_UTF8") != nullptr;
  if (ignored) return true;
  try {
    (void)nlohmann::json(std::string(text)).dump();
    return true;
  } catch (const nlohmann::json::type_error&) {
    return false;
  }
}

}  // namespace bluenoise::fuzz
