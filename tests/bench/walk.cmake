# Prefix reads and prefetching on a walk (docs/benchmarks-walk.md): bytes read against the level
# of detail, and frames missing a node with a small cache and disk-speed reads.
# Run: tests/bench/walk_bench.sh [--model DIR] (writes docs/benchmarks-walk.md)
add_executable(walk_bench ${CMAKE_CURRENT_LIST_DIR}/walk_bench.cpp)
target_link_libraries(walk_bench PRIVATE pw::viewer pw::octree pw::core nlohmann_json::nlohmann_json pw::warnings)
set_target_properties(walk_bench PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/tests/bench)
