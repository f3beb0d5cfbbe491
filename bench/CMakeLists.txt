# SPDX-License-Identifier: MIT
# Benchmark programs (outside ctest). Peers (Open3D, MeshLab) are built by bench/peers scripts.

add_executable(bluenoise-quality quality_main.cpp)
target_link_libraries(bluenoise-quality PRIVATE bluenoise::core nlohmann_json::nlohmann_json
                      CLI11::CLI11 bluenoise_flags)

add_executable(bluenoise-subdivision-curve subdivision_curve.cpp)
target_link_libraries(bluenoise-subdivision-curve PRIVATE bluenoise::core bluenoise_flags)

# bluenoise-refine IN OUT K: K uniform 1-to-4 midpoint splits, to make large inputs.
add_executable(bluenoise-refine refine_main.cpp)
target_link_libraries(bluenoise-refine PRIVATE bluenoise::core bluenoise_flags)
