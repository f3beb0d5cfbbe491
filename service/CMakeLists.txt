# SPDX-License-Identifier: MIT
add_library(bluenoise_service
  src/report_json.cpp
  src/commands.cpp
)
add_library(bluenoise::service ALIAS bluenoise_service)
target_include_directories(bluenoise_service PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(bluenoise_service
  PUBLIC bluenoise::core nlohmann_json::nlohmann_json
  PRIVATE TBB::tbb spdlog::spdlog CLI11::CLI11 bluenoise_flags)
target_compile_definitions(bluenoise_service PRIVATE BLUENOISE_VERSION="${PROJECT_VERSION}")

add_executable(bluenoise src/main.cpp)
target_link_libraries(bluenoise PRIVATE bluenoise::service bluenoise_flags)
