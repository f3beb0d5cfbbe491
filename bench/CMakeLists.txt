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

# bluenoise-remesh-halfedge MESH... [-n N]...: the remesh's flips (OpenMesh's halfedge mesh)
# against the same flips on a directed-edge hash map, on the inputs the pipeline passes them; see
# bench/results/openmesh_remesh.md. --wrap routes the library's calls to flip_edges through the
# program (to capture them); the symbol is flip_edges' mangled name (a changed signature fails
# the link).
set(flip_edges_symbol
    _ZN9bluenoise6remesh10flip_edgesERNS_12TriangleMeshESt13unordered_setImSt4hashImESt8equal_toImESaImEEdRKNS_10CancelFlagE)
add_executable(bluenoise-remesh-halfedge remesh_halfedge_main.cpp)
target_include_directories(bluenoise-remesh-halfedge PRIVATE ${PROJECT_SOURCE_DIR}/core/src/remesh)
target_link_libraries(bluenoise-remesh-halfedge PRIVATE bluenoise::core OpenMeshCore TBB::tbb
                      CLI11::CLI11 bluenoise_flags)
target_link_options(bluenoise-remesh-halfedge PRIVATE "LINKER:--wrap=${flip_edges_symbol}")
target_compile_definitions(bluenoise-remesh-halfedge
                           PRIVATE BLUENOISE_FLIP_EDGES_SYMBOL="${flip_edges_symbol}")
# As for bluenoise::openmesh: OpenMesh's property containers trip GCC's -Wmaybe-uninitialized.
target_compile_options(bluenoise-remesh-halfedge PRIVATE
                       $<$<CXX_COMPILER_ID:GNU>:-Wno-maybe-uninitialized>)

# Every benchmark program allocates as the `bluenoise` executable does (transparent huge pages
# for large blocks, service/cli/huge_page_new.cpp), so in-process figures match the CLI's.
foreach(program bluenoise-quality bluenoise-subdivision-curve bluenoise-refine bluenoise-direct
                bluenoise-remesh bluenoise-floor bluenoise-classification bluenoise-remesh-halfedge)
  target_link_libraries(${program} PRIVATE bluenoise_huge_page_new)
endforeach()
