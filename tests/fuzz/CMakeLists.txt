# SPDX-License-Identifier: MIT
# Fuzz targets (tests/fuzz/README.md). Every build replays the committed corpus through each
# target as a ctest (fuzz_replay.job, fuzz_replay.mesh). With BLUENOISE_FUZZ=ON and clang
# (scripts/fuzz.sh) the targets are also built as libFuzzer binaries fuzz_job and fuzz_mesh;
# the rest of the project is then built with
# -DBLUENOISE_SANITIZE=address,undefined,fuzzer-no-link.
option(BLUENOISE_FUZZ "Build the libFuzzer binaries (clang only)" OFF)

set(BLUENOISE_FUZZ_TARGETS job mesh)
# fuzz_mesh needs the core only (nlohmann for fuzz_check.h): it builds before the service does.
set(BLUENOISE_FUZZ_LIBS_job bluenoise::core bluenoise::service)
set(BLUENOISE_FUZZ_LIBS_mesh bluenoise::core nlohmann_json::nlohmann_json)

foreach(target IN LISTS BLUENOISE_FUZZ_TARGETS)
  add_executable(fuzz_replay_${target} replay_main.cpp fuzz_${target}.cpp)
  target_link_libraries(fuzz_replay_${target} PRIVATE ${BLUENOISE_FUZZ_LIBS_${target}}
                        bluenoise_flags)
  add_test(NAME fuzz_replay.${target}
           COMMAND fuzz_replay_${target} --corpus ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${target})
  set_tests_properties(fuzz_replay.${target} PROPERTIES TIMEOUT 120)

  if(BLUENOISE_FUZZ)
    if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
      message(FATAL_ERROR "BLUENOISE_FUZZ needs clang (libFuzzer): use CXX=clang++")
    endif()
    add_executable(fuzz_${target} fuzz_${target}.cpp)
    target_link_libraries(fuzz_${target} PRIVATE ${BLUENOISE_FUZZ_LIBS_${target}}
                          bluenoise_flags)
    target_compile_options(fuzz_${target} PRIVATE -fsanitize=fuzzer,address,undefined)
    target_link_options(fuzz_${target} PRIVATE -fsanitize=fuzzer,address,undefined)
  endif()
endforeach()
