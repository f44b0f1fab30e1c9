# LAZ decoding benchmark (not run by ctest): tests/bench/laz_bench.sh writes docs/benchmarks-laz.md.
add_executable(laz_bench ${CMAKE_CURRENT_LIST_DIR}/laz_bench.cpp)
target_link_libraries(laz_bench PRIVATE pw::io pw::warnings)
set_target_properties(laz_bench PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bench)
