# What accuracy costs in time in the acquisition pipeline: MLS support
# radius and degree, ICP iterations and subsampling, number of photos, on the simulated office.
# Not run by ctest; tests/bench/acquisition_bench.sh runs it and writes docs/benchmarks.md.
# Run: build/tests/bench/acquisition_bench [--step DEG] [--reps N] --out DIR
add_executable(acquisition_bench ${CMAKE_CURRENT_LIST_DIR}/acquisition_bench.cpp)
target_link_libraries(acquisition_bench PRIVATE pw::prep_registration pw::prep_acquisition
                      nlohmann_json::nlohmann_json CLI11::CLI11 pw::warnings)
target_compile_definitions(acquisition_bench PRIVATE PW_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
set_target_properties(acquisition_bench PROPERTIES
                      RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/tests/bench)
