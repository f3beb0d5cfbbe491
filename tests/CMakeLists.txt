# SPDX-License-Identifier: MIT
find_package(GTest REQUIRED)
include(GoogleTest)

add_library(bluenoise_test_support STATIC test_support.cpp service_harness.cpp)
target_include_directories(bluenoise_test_support PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_definitions(bluenoise_test_support PRIVATE BLUENOISE_MESH_DIR="${BLUENOISE_MESH_DIR}"
                           BLUENOISE_BIN_DEFAULT="$<TARGET_FILE:bluenoise>"
                           BLUENOISE_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
target_link_libraries(bluenoise_test_support PUBLIC GTest::gtest nlohmann_json::nlohmann_json bluenoise_flags)

# In-memory FileSystem for the scheduler tests (service/include/bluenoise/service/file_system.h).
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/memory_file_system.cpp)
  add_library(bluenoise_memory_fs STATIC memory_file_system.cpp)
  target_link_libraries(bluenoise_memory_fs PUBLIC bluenoise::service PRIVATE bluenoise_flags)
else()
  add_library(bluenoise_memory_fs INTERFACE)
endif()
target_include_directories(bluenoise_memory_fs INTERFACE ${CMAKE_CURRENT_SOURCE_DIR})

# One GoogleTest executable per module.
set(BLUENOISE_TESTS
  test_mesh_io
  test_mesh_repair
  test_shapes
  test_subdivision
  test_classification
  test_geodesic
  test_sampling
  test_poisson_guarantee
  test_pipeline
  test_shared_meshes
  test_cli
  test_analysis
  test_job
  test_config
  test_file_system
  test_spool
  test_scheduler
  test_service
  test_run_one
  test_crash_recovery
  test_reliability
  test_faults
  test_triangulation
  test_spectrum
)
foreach(name IN LISTS BLUENOISE_TESTS)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${name}.cpp)
    add_executable(${name} ${name}.cpp)
    target_link_libraries(${name} PRIVATE bluenoise::core bluenoise::service bluenoise_test_support
                          bluenoise_memory_fs GTest::gtest_main bluenoise_flags)
    add_dependencies(${name} bluenoise)
    gtest_discover_tests(${name} TEST_PREFIX "${name}." DISCOVERY_TIMEOUT 60)
  endif()
endforeach()

# libFuzzer targets (built with clang by scripts/fuzz.sh) and their corpus replayed as tests.
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/fuzz/CMakeLists.txt)
  add_subdirectory(fuzz)
endif()
