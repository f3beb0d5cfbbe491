# SPDX-License-Identifier: MIT
# Standalone project for the peer benchmark tools (NOT part of the main build).
# Needs Debian's libopen3d-dev (0.16.1), which installs an Open3D CMake config in
# /usr/lib/x86_64-linux-gnu/cmake/Open3D (and an Open3D.pc).  run_peers.sh
# installs it; build with:
#   cmake -S bench/peers -B /tmp/bluenoise-peers-build && cmake --build /tmp/bluenoise-peers-build -j2
cmake_minimum_required(VERSION 3.25)
project(bluenoise_peers LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

# Debian's Open3DConfigVersion.cmake only accepts an exact version request, so ask
# for any version and check the one found.
find_package(Open3D REQUIRED)
if(Open3D_VERSION VERSION_LESS 0.16 OR Open3D_VERSION VERSION_GREATER_EQUAL 0.17)
  message(WARNING "open3d_poisson was written against Open3D 0.16, found ${Open3D_VERSION}")
endif()
message(STATUS "Open3D ${Open3D_VERSION} from ${Open3D_CONFIG}")
# Only used to report omp_get_max_threads(); libOpen3D itself links libgomp.
find_package(OpenMP REQUIRED COMPONENTS CXX)

add_executable(open3d_poisson open3d_poisson.cpp)
target_link_libraries(open3d_poisson PRIVATE Open3D::Open3D OpenMP::OpenMP_CXX)
target_compile_options(open3d_poisson PRIVATE -Wall -Wextra)
