# SPDX-License-Identifier: MIT
# The `bluenoise` command line, apart from the service library: the subcommands (sample,
# generate, analyze; serve, run-one and healthcheck call into bluenoise_service) and the
# executable.

# A run's report as JSON (it embeds the analysis measures, hence bluenoise::analysis): small on
# its own, so that whoever only prints reports (the service's results, bench tools) needs neither
# the service nor the command line.
add_library(bluenoise_report_json report_json.cpp)
add_library(bluenoise::report_json ALIAS bluenoise_report_json)
target_include_directories(bluenoise_report_json PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(bluenoise_report_json
  PUBLIC bluenoise::core bluenoise::analysis nlohmann_json::nlohmann_json PRIVATE bluenoise_flags)

# CLI11 and spdlog are PUBLIC: analyze_command.h includes them.
add_library(bluenoise_cli commands.cpp analyze_command.cpp)
add_library(bluenoise::cli ALIAS bluenoise_cli)
target_include_directories(bluenoise_cli PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(bluenoise_cli
  PUBLIC bluenoise::service bluenoise::report_json CLI11::CLI11 spdlog::spdlog
  PRIVATE TBB::tbb fmt::fmt bluenoise_flags)
target_compile_definitions(bluenoise_cli PRIVATE BLUENOISE_VERSION="${PROJECT_VERSION}")

# Large allocations on transparent huge pages (huge_page_new.cpp): linked into executables only,
# never into a library.
add_library(bluenoise_huge_page_new OBJECT huge_page_new.cpp)
target_link_libraries(bluenoise_huge_page_new PRIVATE bluenoise_flags)

add_executable(bluenoise main.cpp)
target_link_libraries(bluenoise PRIVATE bluenoise::cli bluenoise_huge_page_new bluenoise_flags)
# The executable stays at BUILD/service/bluenoise, where the scripts, the Dockerfile and the
# docs expect it.
set_target_properties(bluenoise PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/service)
install(TARGETS bluenoise)
