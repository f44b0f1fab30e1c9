# Sea of Images benchmark (not run by ctest): tests/bench/soi_bench.sh writes docs/benchmarks-soi.md.
add_executable(soi_bench ${CMAKE_CURRENT_LIST_DIR}/soi_bench.cpp)
target_include_directories(soi_bench PRIVATE ${PROJECT_SOURCE_DIR}/tests/unit/soi)
target_link_libraries(soi_bench PRIVATE pw::soi pw::warnings)
set_target_properties(soi_bench PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bench)
# Prefetch benchmark (not run by ctest): tests/bench/soi_prefetch_bench.sh writes
# docs/benchmarks-soi-prefetch.md.
add_executable(soi_prefetch_bench ${CMAKE_CURRENT_LIST_DIR}/soi_prefetch_bench.cpp)
target_link_libraries(soi_prefetch_bench PRIVATE pw::soi nlohmann_json::nlohmann_json pw::warnings)
set_target_properties(soi_prefetch_bench PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bench)
