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
add_library(bluenoise_memory_fs STATIC memory_file_system.cpp)
target_link_libraries(bluenoise_memory_fs PUBLIC bluenoise::service PRIVATE bluenoise_flags)
target_include_directories(bluenoise_memory_fs INTERFACE ${CMAKE_CURRENT_SOURCE_DIR})

# One GoogleTest executable per module. Every name must have its .cpp and every test_*.cpp must
# be listed: a missing or forgotten file stops the configure instead of silently dropping tests.
set(BLUENOISE_TESTS
  test_mesh_io
  test_mesh_repair
  test_shapes
  test_subdivision
  test_classification
  test_geodesic
  test_sampling
  test_count
  test_poisson_guarantee
  test_shared_meshes
  test_cli
  test_analysis
  test_job
  test_config
  test_file_system
  test_scheduler
  test_service
  test_run_one
  test_crash_recovery
  test_reliability
  test_faults
  test_triangulation
  test_spectrum
  test_sha256
  test_determinism
  test_remesh_topology
  test_eigen_api
)
# Tests with their own link line, defined below.
set(BLUENOISE_EXTRA_TESTS test_openmesh test_huge_pages)
file(GLOB bluenoise_test_sources RELATIVE ${CMAKE_CURRENT_SOURCE_DIR} CONFIGURE_DEPENDS
     ${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp)
list(REMOVE_ITEM bluenoise_test_sources test_support.cpp)
foreach(file IN LISTS bluenoise_test_sources)
  string(REGEX REPLACE "\\.cpp$" "" name "${file}")
  if(NOT name IN_LIST BLUENOISE_TESTS AND NOT name IN_LIST BLUENOISE_EXTRA_TESTS)
    message(FATAL_ERROR "tests/${file} is not listed in tests/CMakeLists.txt")
  endif()
endforeach()
foreach(name IN LISTS BLUENOISE_TESTS)
  add_executable(${name} ${name}.cpp)
  target_link_libraries(${name} PRIVATE bluenoise::core bluenoise::analysis bluenoise::service
                        bluenoise_test_support bluenoise_memory_fs GTest::gtest_main bluenoise_flags)
  add_dependencies(${name} bluenoise)
  gtest_discover_tests(${name} TEST_PREFIX "${name}." DISCOVERY_TIMEOUT 60)
endforeach()

# The executables' operator new (service/cli/huge_page_new.cpp), on its own.
add_executable(test_huge_pages test_huge_pages.cpp)
target_link_libraries(test_huge_pages PRIVATE bluenoise_huge_page_new GTest::gtest_main bluenoise_flags)
gtest_discover_tests(test_huge_pages TEST_PREFIX "test_huge_pages." DISCOVERY_TIMEOUT 60)

add_executable(test_openmesh test_openmesh.cpp)
target_link_libraries(test_openmesh PRIVATE bluenoise::openmesh GTest::gtest_main bluenoise_flags)
# OpenMesh's property containers trip GCC 12's -Wmaybe-uninitialized (a false positive inside
# std::vector::push_back(T()), seen with -O2 -fsanitize=address): not our code, not an error.
target_compile_options(test_openmesh PRIVATE $<$<CXX_COMPILER_ID:GNU>:-Wno-maybe-uninitialized>)
gtest_discover_tests(test_openmesh TEST_PREFIX "test_openmesh." DISCOVERY_TIMEOUT 60)

# A project outside this build, configured against `cmake --install` of it (tests/consumer/).
# Not under sanitizers: the installed libraries would need the sanitizer runtime in the consumer.
if(NOT BLUENOISE_SANITIZE)
  add_test(NAME consumer_find_package
           COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/consumer/build_and_run.sh ${PROJECT_BINARY_DIR}
                   ${CMAKE_CURRENT_BINARY_DIR}/consumer-work)
  set_tests_properties(consumer_find_package PROPERTIES TIMEOUT 300)
endif()

# With BLUENOISE_REQUIRE_MESHES set, a test that needs the shared meshes fails when they are
# absent (tests/test_support.h); scripts/test.sh sets it for CI.
add_test(NAME meshes_required_fail_when_absent
         COMMAND test_mesh_io --gtest_filter=MeshIoShared.DocumentedCountsAndFormats)
set_tests_properties(meshes_required_fail_when_absent PROPERTIES WILL_FAIL TRUE ENVIRONMENT
                     "BLUENOISE_MESHES=${CMAKE_CURRENT_BINARY_DIR}/no-such-folder;BLUENOISE_REQUIRE_MESHES=1")

# libFuzzer targets (built with clang by scripts/fuzz.sh) and their corpus replayed as tests.
add_subdirectory(fuzz)
