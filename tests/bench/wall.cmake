# Display-wall benchmarks. wall_micro_bench: message codec and tile-frustum costs (Google
# Benchmark). tests/bench/wall_bench.sh: the wall itself under mpirun with 1, 2 and 4 ranks
# (frame time against the slowest tile, client-to-frame latency); writes JSON and a Markdown table.
find_package(benchmark REQUIRED)
add_executable(wall_micro_bench ${CMAKE_CURRENT_LIST_DIR}/wall_micro_bench.cpp)
target_link_libraries(wall_micro_bench PRIVATE pw::wall pw::net benchmark::benchmark pw::warnings)
set_target_properties(wall_micro_bench PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/tests/bench)
