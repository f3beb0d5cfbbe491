# SPDX-License-Identifier: MIT
# Benchmark programs (outside ctest). Peers (Open3D, MeshLab) are built by bench/peers scripts.

add_executable(bluenoise-quality quality_main.cpp)
target_link_libraries(bluenoise-quality PRIVATE bluenoise::core bluenoise::analysis bluenoise::report_json
                      nlohmann_json::nlohmann_json CLI11::CLI11 bluenoise_flags)

add_executable(bluenoise-subdivision-curve subdivision_curve.cpp)
target_link_libraries(bluenoise-subdivision-curve PRIVATE bluenoise::core bluenoise::analysis
                      bluenoise_flags)

# bluenoise-refine IN OUT K: K uniform 1-to-4 midpoint splits, to make large inputs.
add_executable(bluenoise-refine refine_main.cpp)
target_link_libraries(bluenoise-refine PRIVATE bluenoise::core bluenoise_flags)

# bluenoise-direct JOBS_DIR --input-root IN --output-root OUT: the service's jobs through the
# library directly (sample_file + samples_ply_bytes + write), timed per job; see
# run_service_overhead.sh.
add_executable(bluenoise-direct direct_main.cpp)
target_link_libraries(bluenoise-direct PRIVATE bluenoise::core TBB::tbb nlohmann_json::nlohmann_json
                      bluenoise_flags)

# bluenoise-remesh sample INPUT -n N [-o OUT] | measure INPUT REMESH: the triangulation
# timed against the sampling, and the remesh measures of any remesh (CGAL's); see
# run_triangulation.sh.
add_executable(bluenoise-remesh remesh_main.cpp)
target_link_libraries(bluenoise-remesh PRIVATE bluenoise::core bluenoise::service bluenoise::report_json TBB::tbb nlohmann_json::nlohmann_json
                      CLI11::CLI11 bluenoise_flags)

# bluenoise-floor INPUT -n N: one full Dijkstra sweep over M_sub (binary heap vs bucket queue),
# the unit of bench/run_stage_times.sh; see docs/performance.md.
add_executable(bluenoise-floor floor_main.cpp)
target_link_libraries(bluenoise-floor PRIVATE bluenoise::core TBB::tbb bluenoise_flags)

# bluenoise-classification INPUT N...: class shares, crease precision/recall, count error per N
# (scale-aware classification, docs/classification.md); see run_classification.sh.
add_executable(bluenoise-classification classification_main.cpp)
target_link_libraries(bluenoise-classification PRIVATE bluenoise::core TBB::tbb CLI11::CLI11
                      bluenoise_flags)

# Every benchmark program allocates as the `bluenoise` executable does (transparent huge pages
# for large blocks, service/cli/huge_page_new.cpp), so in-process figures match the CLI's.
foreach(program bluenoise-quality bluenoise-subdivision-curve bluenoise-refine bluenoise-direct
                bluenoise-remesh bluenoise-floor bluenoise-classification)
  target_link_libraries(${program} PRIVATE bluenoise_huge_page_new)
endforeach()
