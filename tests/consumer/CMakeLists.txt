# SPDX-License-Identifier: MIT
# A project outside bluenoise that uses its installed package (docs/library.md); built and run
# against `cmake --install` by tests/consumer/build_and_run.sh (ctest consumer_find_package).
cmake_minimum_required(VERSION 3.25)
project(bluenoise_consumer LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)

find_package(bluenoise 0.1 REQUIRED COMPONENTS analysis openmesh)

add_executable(sample_mesh sample_mesh.cpp)
# bluenoise::analysis: the exported measurement target links and brings its headers.
target_link_libraries(sample_mesh PRIVATE bluenoise::core bluenoise::analysis)

add_executable(sample_openmesh sample_openmesh.cpp)
target_link_libraries(sample_openmesh PRIVATE bluenoise::openmesh)
