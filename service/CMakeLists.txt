# SPDX-License-Identifier: MIT
set(BLUENOISE_SERVICE_SOURCES
  src/failure.cpp
  src/strict_json.cpp
  src/pipeline_options.cpp
  src/job.cpp
  src/config.cpp
  src/file_system.cpp
  src/posix_file_ops.cpp
  src/posix_file_system.cpp
  src/clock.cpp
  src/sha256.cpp
  src/crash_point.cpp
  src/event_log.cpp
  src/spool.cpp
  src/job_runner.cpp
  src/process_resources.cpp
  src/scheduler.cpp
  src/scheduler_claim.cpp
  src/status_writer.cpp
  src/serve_loop.cpp
  src/server.cpp
  src/run_one.cpp
)
add_library(bluenoise_service ${BLUENOISE_SERVICE_SOURCES})
add_library(bluenoise::service ALIAS bluenoise_service)
target_include_directories(bluenoise_service PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
# spdlog is PUBLIC: event_log.h includes it.
target_link_libraries(bluenoise_service
  PUBLIC bluenoise::core nlohmann_json::nlohmann_json spdlog::spdlog
  PRIVATE bluenoise::report_json TBB::tbb fmt::fmt bluenoise_flags)
target_compile_definitions(bluenoise_service PRIVATE BLUENOISE_VERSION="${PROJECT_VERSION}"
                           $<$<BOOL:${BLUENOISE_CRASH_POINTS}>:BLUENOISE_CRASH_POINTS>)

# The command line (the `bluenoise` executable) and the report JSON it shares with the service.
add_subdirectory(cli)
