# SPDX-License-Identifier: MIT
cmake_minimum_required(VERSION 3.25)
project(bluenoise VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(BLUENOISE_WERROR "Treat warnings as errors" OFF)
set(BLUENOISE_SANITIZE "" CACHE STRING "Sanitizers, e.g. address,undefined or thread")
option(BLUENOISE_BUILD_TESTS "Build the GoogleTest suite" ON)
option(BLUENOISE_BUILD_BENCH "Build the benchmark programs in bench/" ON)
# The test-only crash switch (service/include/bluenoise/service/crash_point.h): with the tests
# only, so shipped builds cannot be made to crash by an environment variable.
option(BLUENOISE_CRASH_POINTS "Build the BLUENOISE_CRASH_AT crash points into the service"
       ${BLUENOISE_BUILD_TESTS})

find_package(TBB REQUIRED)
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(OpenMesh REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(spdlog REQUIRED)
find_package(CLI11 REQUIRED)
find_package(fmt REQUIRED)
include(GNUInstallDirs)
include(CMakePackageConfigHelpers)

# Project-wide warning/sanitizer flags go through one interface target, not global state.
add_library(bluenoise_flags INTERFACE)
target_compile_options(bluenoise_flags INTERFACE -Wall -Wextra -Wpedantic -Wshadow -Wconversion
                       -Wno-sign-conversion $<$<BOOL:${BLUENOISE_WERROR}>:-Werror>)
if(BLUENOISE_SANITIZE)
  target_compile_options(bluenoise_flags INTERFACE -fsanitize=${BLUENOISE_SANITIZE} -fno-omit-frame-pointer
                         -fno-sanitize-recover=all)
  target_link_options(bluenoise_flags INTERFACE -fsanitize=${BLUENOISE_SANITIZE})
endif()

# Where the shared test meshes live (overridable by the BLUENOISE_MESHES environment variable).
set(BLUENOISE_MESH_DIR "${CMAKE_CURRENT_SOURCE_DIR}/../shared/meshes" CACHE PATH "Shared test meshes")

add_subdirectory(core)
add_subdirectory(service)

if(BLUENOISE_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(BLUENOISE_BUILD_BENCH)
  add_subdirectory(bench)
endif()
