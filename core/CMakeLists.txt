# SPDX-License-Identifier: MIT
add_library(bluenoise_core
  src/mesh.cpp
  src/detail/mesh_tables.cpp
  src/io/file_bytes.cpp
  src/io/mesh_builder.cpp
  src/io/ply_format.cpp
  src/io/read_mesh.cpp
  src/io/read_obj.cpp
  src/io/read_off.cpp
  src/io/read_ply.cpp
  src/io/read_stl.cpp
  src/io/write_mesh.cpp
  src/io/write_obj.cpp
  src/io/write_off.cpp
  src/io/write_ply.cpp
  src/mesh_repair.cpp
  src/shapes.cpp
  src/shapes_prism.cpp
  src/subdivision.cpp
  src/mesh_topology.cpp
  src/classification/classify.cpp
  src/classification/cluster_spread.cpp
  src/classification/normal_filter.cpp
  src/classification/tensor_field.cpp
  src/classification/tensor_voting.cpp
  src/classification/vote_geometry.cpp
  src/geodesic.cpp
  src/radius.cpp
  src/sampling.cpp
  src/pipeline.cpp
  src/triangle_tree.cpp
  src/remesh/add_vertices.cpp
  src/remesh/dual.cpp
  src/remesh/flips.cpp
  src/remesh/hausdorff.cpp
  src/remesh/labelling.cpp
  src/remesh/relax.cpp
  src/remesh/repair.cpp
  src/remesh/snap.cpp
  src/remesh/triangulate.cpp
  src/remesh/verify.cpp
)
add_library(bluenoise::core ALIAS bluenoise_core)
target_include_directories(bluenoise_core PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
                           $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
# bluenoise_flags (warnings, sanitizers) is for this build only, not for consumers of the package.
# OpenMesh: the halfedge mesh of the remesh's edge flips (src/remesh/flips.cpp).
target_link_libraries(bluenoise_core PUBLIC Eigen3::Eigen
                      PRIVATE TBB::tbb OpenMeshCore $<BUILD_INTERFACE:bluenoise_flags>)
set_target_properties(bluenoise_core PROPERTIES EXPORT_NAME core)
# OpenMesh's property containers trip GCC 12's -Wmaybe-uninitialized (a false positive inside
# std::vector::push_back(T()), seen with -O2 -fsanitize=address): not our code, not an error.
set(openmesh_warning_exception $<$<CXX_COMPILER_ID:GNU>:-Wno-maybe-uninitialized>)
set_source_files_properties(src/remesh/flips.cpp PROPERTIES COMPILE_OPTIONS
                            "${openmesh_warning_exception}")

# libigl-style entry point: Eigen V/F matrices in, sample matrices out (bluenoise/eigen_api.h).
target_sources(bluenoise_core PRIVATE src/eigen_api.cpp)

# Measurements of sample sets and remeshes (bluenoise/analysis.h, spectrum.h, svg_plot.h) in
# their own target: the sampler does not need them. point_cloud.cpp reads point sets with core's
# private PLY parser (src/io/ply_format.h).
add_library(bluenoise_analysis analysis/src/analysis.cpp analysis/src/point_cloud.cpp
                               analysis/src/spectrum.cpp analysis/src/svg_plot.cpp)
add_library(bluenoise::analysis ALIAS bluenoise_analysis)
target_include_directories(bluenoise_analysis
                           PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/analysis/include>
                                  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>
                           PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_link_libraries(bluenoise_analysis PUBLIC bluenoise_core
                      PRIVATE TBB::tbb $<BUILD_INTERFACE:bluenoise_flags>)
set_target_properties(bluenoise_analysis PROPERTIES EXPORT_NAME analysis)

# OpenMesh adapter in its own target, so that only its users need OpenMesh's headers
# (bluenoise/openmesh.h).
add_library(bluenoise_openmesh src/openmesh_adapter.cpp)
add_library(bluenoise::openmesh ALIAS bluenoise_openmesh)
target_link_libraries(bluenoise_openmesh PUBLIC bluenoise_core OpenMeshCore
                      PRIVATE $<BUILD_INTERFACE:bluenoise_flags>)
target_compile_options(bluenoise_openmesh PRIVATE ${openmesh_warning_exception})
set_target_properties(bluenoise_openmesh PROPERTIES EXPORT_NAME openmesh)

# `cmake --install`: headers, the libraries and a relocatable package (docs/library.md):
# find_package(bluenoise) gives bluenoise::core and bluenoise::analysis (which link OpenMesh's
# library) and bluenoise::openmesh.
install(TARGETS bluenoise_core bluenoise_analysis EXPORT bluenoiseTargets)
install(TARGETS bluenoise_openmesh EXPORT bluenoiseOpenMeshTargets)
install(DIRECTORY include/bluenoise analysis/include/bluenoise TYPE INCLUDE FILES_MATCHING
        PATTERN "*.h")
set(bluenoise_cmake_dir ${CMAKE_INSTALL_LIBDIR}/cmake/bluenoise)
install(EXPORT bluenoiseTargets NAMESPACE bluenoise:: DESTINATION ${bluenoise_cmake_dir})
install(EXPORT bluenoiseOpenMeshTargets NAMESPACE bluenoise:: DESTINATION ${bluenoise_cmake_dir})
configure_package_config_file(cmake/bluenoiseConfig.cmake.in
                              ${CMAKE_CURRENT_BINARY_DIR}/bluenoiseConfig.cmake
                              INSTALL_DESTINATION ${bluenoise_cmake_dir})
# 0.x: minor versions may break the API, so only the same major.minor is compatible.
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/bluenoiseConfigVersion.cmake
                                 COMPATIBILITY SameMinorVersion)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/bluenoiseConfig.cmake
        ${CMAKE_CURRENT_BINARY_DIR}/bluenoiseConfigVersion.cmake DESTINATION ${bluenoise_cmake_dir})
