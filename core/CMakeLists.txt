# SPDX-License-Identifier: MIT
add_library(bluenoise_core
  src/mesh.cpp
  src/mesh_io.cpp
  src/mesh_repair.cpp
  src/shapes.cpp
  src/subdivision.cpp
  src/mesh_topology.cpp
  src/classification.cpp
  src/geodesic.cpp
  src/radius.cpp
  src/sampling.cpp
  src/pipeline.cpp
  src/analysis.cpp
  src/ply_format.cpp
  src/triangle_tree.cpp
  src/triangulation.cpp
  src/spectrum.cpp
  src/svg_plot.cpp
)
add_library(bluenoise::core ALIAS bluenoise_core)
target_include_directories(bluenoise_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(bluenoise_core PUBLIC Eigen3::Eigen PRIVATE TBB::tbb bluenoise_flags)
