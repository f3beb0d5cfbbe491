# SPDX-License-Identifier: MIT
# Standalone project (NOT part of the main build): cgal_remesh, CGAL 5.5's isotropic remeshing
# with protected sharp edges, for bench/run_triangulation.sh. Needs Debian's libcgal-dev
# (header-only CGAL 5.5 + GMP/MPFR), which run_triangulation.sh installs with apt-get.
#   cmake -S bench/peers/cgal -B /tmp/bluenoise-cgal-build && cmake --build /tmp/bluenoise-cgal-build -j2
cmake_minimum_required(VERSION 3.25)
project(bluenoise_cgal_peer LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

find_package(CGAL 5.5 REQUIRED)
message(STATUS "CGAL ${CGAL_VERSION}")

add_executable(cgal_remesh cgal_remesh.cpp)
target_link_libraries(cgal_remesh PRIVATE CGAL::CGAL)
target_compile_options(cgal_remesh PRIVATE -Wall -Wextra)
