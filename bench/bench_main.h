// SPDX-License-Identifier: MIT
// The main() of the bench programs: runs `run` and turns an exception into a message on stderr
// and an exit code (bluenoise::Error's documented code, 70 for anything else).
#pragma once

#include <exception>
#include <iostream>

#include "bluenoise/errors.h"

namespace bluenoise::bench {

inline int guarded_main(const char* program, int (*run)(int, char**), int argc, char** argv) {
  try {
    return run(argc, argv);
  } catch (const Error& e) {
    std::cerr << program << ": " << e.what() << '\n';
    return e.exit_code();
  } catch (const std::exception& e) {
    std::cerr << program << ": internal error: " << e.what() << '\n';
    return 70;
  }
}

}  // namespace bluenoise::bench
