# Mesh colouring: PUR/PRR, colour error and time per 640x480 view of vertices only, adaptive
# K = 1 and 2, and uniform R at equal point counts. Not run by ctest;
# tests/bench/mesh_color_bench.sh runs it and writes docs/benchmarks-mesh-color.md.
add_executable(mesh_color_bench ${CMAKE_CURRENT_LIST_DIR}/mesh_color_bench.cpp)
target_link_libraries(mesh_color_bench PRIVATE pw::prep_mesh_color pw::prep_acquisition
                      CLI11::CLI11 nlohmann_json::nlohmann_json pw::warnings)
set_target_properties(mesh_color_bench PROPERTIES
                      RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/tests/bench)
