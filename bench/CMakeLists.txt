# SPDX-License-Identifier: MIT
# Benchmark programs (outside ctest). Peers (Open3D, MeshLab) are built by bench/peers scripts.

add_executable(bluenoise-quality quality_main.cpp)
target_link_libraries(bluenoise-quality PRIVATE bluenoise::core nlohmann_json::nlohmann_json
                      CLI11::CLI11 bluenoise_flags)
