# pw::io throughput benchmark (not run by ctest): io_bench [--points N] [--json]
add_executable(io_bench ${CMAKE_CURRENT_LIST_DIR}/io_bench.cpp)
target_link_libraries(io_bench PRIVATE pw::io pw::warnings)
target_compile_definitions(io_bench PRIVATE PW_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
set_target_properties(io_bench PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bench)
